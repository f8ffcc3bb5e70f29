//! svdist's shared vocabulary: fisheye projection models, WoodScape calibration files, the
//! four-camera rig, randomised lens sets, the camera geometry tensor C_t and per-pixel rays.
//!
//! Conventions (docs/DESIGN.md): camera frame x right, y down, z forward; pixels (u, v) with the
//! origin at the centre of the top-left pixel; angles in radians, f64 throughout.

pub mod calibration;
pub mod camera;
pub mod error;
#[cfg(feature = "test-fixtures")]
pub mod fixtures;
pub mod fs;
pub mod lens_sets;
pub mod lens_space;
pub mod model;
pub mod models;
pub mod pose;
pub mod radial;
pub mod rays;
pub mod rig;
pub mod tensor;

pub use calibration::{Calibration, Extrinsic};
pub use camera::{Camera, FieldOfView, Intrinsics};
pub use error::{CalibrationError, CameraError};
pub use fs::write_atomic;
pub use lens_sets::{LensSet, Spread, sample_lens_sets};
pub use lens_space::{LensRegion, LensSpace, sample_region_lens_sets};
pub use model::{Affine, CameraModel};
pub use models::*;
pub use pose::Pose;
pub use rays::RayTable;
pub use rig::{CameraName, Mount, Mounts, Orientation, Rig, RigCamera};
pub use tensor::{CC_SCALE, CameraTensor, RAY_CHANNELS, ray_channels};
