//! One error type for everything that reads a config or a dataset, or writes one. Every message
//! starts with what it concerns (a file, a config key, a flag), so a failing batch job says what
//! to fix without a debugger.

use std::path::PathBuf;

use svdist_camera::CalibrationError;
#[cfg(feature = "render")]
use svdist_renderer::RenderError;
use svdist_scenes::SceneError;

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A config value (from a file, a preset or a flag) that cannot be used.
    /// `origin` is the file, preset or flag that set the value; `message` names the key.
    #[error("{origin}: {message}")]
    Config { origin: String, message: String },

    #[error("{}: cannot read: {source}", .path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{}: cannot write: {source}", .path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{}: missing", .path.display())]
    Missing { path: PathBuf },

    /// A file that exists but does not hold what it should (does not decode, wrong size, bad
    /// values).
    #[error("{}: {problem}", .path.display())]
    Corrupt { path: PathBuf, problem: String },

    #[error(transparent)]
    Calibration(#[from] CalibrationError),

    #[error(transparent)]
    Scene(#[from] SceneError),

    #[cfg(feature = "render")]
    #[error(transparent)]
    Render(#[from] RenderError),

    /// Anything else about the request (shard syntax, an output folder that holds another
    /// dataset, a sample that does not exist).
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T, E = DatasetError> = std::result::Result<T, E>;

impl DatasetError {
    pub fn config(origin: impl Into<String>, key: impl Into<String>, problem: impl Into<String>) -> Self {
        DatasetError::Config {
            origin: origin.into(),
            message: format!("`{}`: {}", key.into(), problem.into()),
        }
    }

    pub fn corrupt(path: impl Into<PathBuf>, problem: impl Into<String>) -> Self {
        DatasetError::Corrupt {
            path: path.into(),
            problem: problem.into(),
        }
    }

    pub fn read(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        let path = path.into();
        if source.kind() == std::io::ErrorKind::NotFound {
            DatasetError::Missing { path }
        } else {
            DatasetError::Read { path, source }
        }
    }

    pub fn write(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DatasetError::Write {
            path: path.into(),
            source,
        }
    }
}
