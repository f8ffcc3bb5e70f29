use std::path::PathBuf;

use svdist_camera::{CalibrationError, CameraError};
use svdist_datasets::DatasetError;

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("{0}")]
    Config(String),
    #[error("{0}")]
    Data(String),
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    #[error("{}: {message}", path.display())]
    Checkpoint { path: PathBuf, message: String },
    /// Reading a dataset or rendering its samples.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// A lens that cannot be scaled to the network's size.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A calibration file that cannot be read.
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
}

impl TrainError {
    pub fn io(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        TrainError::Io {
            path: path.into(),
            message: e.to_string(),
        }
    }
}
