//! The world that svdist renders: meshes, textured materials, WoodScape semantic classes,
//! instances with rigid motion over time, the ego vehicle and its body, and lighting; seeded
//! procedural parking lots and urban streets from TOML configs; glTF/OBJ import and glTF export.
//!
//! Frames: world z up with the ground at z = 0; instance and vehicle frames ISO 8855 (x forward,
//! y left, z up), metres. Poses are `svdist_camera::Pose` (child → parent, f64); vertex data is
//! f32.

pub mod assets;
pub mod class;
pub mod config;
pub mod ego;
pub mod error;
pub mod export;
pub mod generate;
mod hash;
pub mod import;
pub mod layers;
pub mod material;
pub mod mesh;
pub mod motion;
pub mod rng;
pub mod scene;
pub mod textures;
pub mod user_assets;

pub use class::SemanticClass;
pub use config::{SceneConfig, SceneKind};
pub use ego::{CurvatureSegment, Ego, SpeedKnot, Trajectory};
pub use error::SceneError;
pub use export::{export_glb, export_glb_bytes};
pub use generate::generate;
pub use import::gltf::import_gltf;
pub use import::obj::import_obj;
pub use import::{ImportOptions, ImportedAsset, ImportedPart, import_asset, import_scene};
pub use material::{Material, Texture};
pub use mesh::{BoxUv, Mesh, UvRect};
pub use motion::{Motion, PathMode, PathMotion};
pub use scene::{Instance, Lighting, RayHit, Scene, WorldTriangle, yaw_pose};
pub use svdist_camera::Pose;
