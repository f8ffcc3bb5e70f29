//! Distance networks on svdist datasets, with burn: the SVDistNet-style model with the camera
//! geometry tensor C_t, its supervised training on exact ground truth, and evaluation.

pub mod data;
pub mod error;
pub mod eval;
pub mod experiment;
pub mod inference;
pub mod loss;
pub mod metrics;
pub mod model;
pub mod training;

pub use error::TrainError;
