//! Distance networks on svdist datasets, with burn: the SVDistNet-style model with the camera
//! geometry tensor C_t, its supervised and self-supervised training, and evaluation. It reads
//! datasets and takes samples from any [`svdist_datasets::SampleSource`]; it never renders.

pub mod camera_conv;
pub mod camera_input;
pub mod checkpoint;
pub mod data;
pub mod decoder;
pub mod device;
pub mod dynamic_mask;
pub mod ego_mask;
pub mod encoder;
pub mod error;
pub mod eval;
pub mod inference;
pub mod losses;
pub mod metrics;
pub mod model;
pub mod pac;
pub mod pose;
pub mod projection;
pub mod runtime;
pub mod san;
pub mod self_supervised;
pub mod training;
pub mod view_synthesis;

pub use device::DeviceKind;
pub use error::TrainError;
