//! One error type for everything that reads user input (configs, assets, textures) or writes
//! files. Every message starts with the file it concerns, so a failing batch job says which input
//! to fix without a debugger.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{}: cannot read file: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{}: cannot write file: {source}", .path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{}: invalid scene config: {message}", .path.display())]
    Config { path: PathBuf, message: String },

    #[error(
        "{}: unknown semantic class `{name}` ({context}); known classes: void, road, lanemarks, curb, person, rider, vehicles, bicycle, motorcycle, traffic_sign",
        .path.display()
    )]
    UnknownClass {
        path: PathBuf,
        name: String,
        context: String,
    },

    #[error("{}: truncated .glb: the header declares {declared} bytes but the file has {actual}", .path.display())]
    TruncatedGlb { path: PathBuf, declared: u64, actual: u64 },

    #[error("{}: invalid glTF: {message}", .path.display())]
    Gltf { path: PathBuf, message: String },

    #[error("{}: invalid OBJ: {message}", .path.display())]
    Obj { path: PathBuf, message: String },

    #[error("{}: texture does not decode: {message}", .path.display())]
    Texture { path: PathBuf, message: String },

    #[error("{}: glTF export failed: {message}", .path.display())]
    Export { path: PathBuf, message: String },

    #[error("invalid scene: {0}")]
    InvalidScene(String),
}

pub type Result<T, E = SceneError> = std::result::Result<T, E>;

impl SceneError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SceneError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn config(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        SceneError::Config {
            path: path.into(),
            message: message.into(),
        }
    }
    pub(crate) fn gltf(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        SceneError::Gltf {
            path: path.into(),
            message: message.into(),
        }
    }
    pub(crate) fn obj(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        SceneError::Obj {
            path: path.into(),
            message: message.into(),
        }
    }
    pub(crate) fn texture(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        SceneError::Texture {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Third-party parsers are not guaranteed panic-free on hostile input; a panic there must still
/// reach the caller as an error naming the file, not abort a dataset run.
pub(crate) fn catch_panic<T>(
    path: &std::path::Path,
    make: impl FnOnce(PathBuf, String) -> SceneError,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "parser panicked".to_string());
            Err(make(path.to_path_buf(), format!("malformed file ({msg})")))
        }
    }
}
