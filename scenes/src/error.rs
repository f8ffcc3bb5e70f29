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

    /// An imported asset that parses but cannot become a valid scene (e.g. vertex data that
    /// overflows once the file's own transforms are applied).
    #[error("{}: invalid asset: {message}", .path.display())]
    Asset { path: PathBuf, message: String },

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
    pub(crate) fn asset(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        SceneError::Asset {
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
/// reach the caller as an error naming the file, not abort a dataset run. The panic is caught
/// silently: no message or backtrace is printed for it (see [`quietly`]).
pub(crate) fn catch_panic<T>(
    path: &std::path::Path,
    make: impl FnOnce(PathBuf, String) -> SceneError,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    match quietly(f) {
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

thread_local! {
    /// How many [`quietly`] calls are active on this thread.
    static QUIET: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
}

/// Runs `f` under `catch_unwind` with panic output silenced on this thread: a process-wide panic
/// hook, installed once, says nothing while the thread is inside `quietly` and otherwise hands the
/// panic to the hook that was there before (so panics elsewhere print as usual).
pub(crate) fn quietly<T>(f: impl FnOnce() -> T) -> std::thread::Result<T> {
    static INSTALL: std::sync::Once = std::sync::Once::new();
    INSTALL.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let quiet = QUIET.try_with(|q| q.get() > 0).unwrap_or(false);
            if !quiet {
                previous(info);
            }
        }));
    });
    struct Guard;
    impl Drop for Guard {
        fn drop(&mut self) {
            let _ = QUIET.try_with(|q| q.set(q.get().saturating_sub(1)));
        }
    }
    QUIET.with(|q| q.set(q.get() + 1));
    let _guard = Guard;
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
}
