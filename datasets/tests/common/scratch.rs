//! Scratch folders, shared by `common` and `synthetic` (the latter included without `common`,
//! whose tiny dataset needs the renderer).

use std::path::Path;
use std::time::{Duration, SystemTime};

/// A fresh folder under the target's tmp dir; folders of earlier runs older than an hour go.
pub fn scratch(name: &str) -> tempfile::TempDir {
    let base = Path::new(env!("CARGO_TARGET_TMPDIR")).join("svdist-datasets-tests");
    std::fs::create_dir_all(&base).unwrap();
    if let Ok(entries) = std::fs::read_dir(&base) {
        for e in entries.flatten() {
            let old = e
                .metadata()
                .and_then(|m| m.modified())
                .is_ok_and(|t| SystemTime::now().duration_since(t).unwrap_or_default() > Duration::from_secs(3600));
            if old {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
    tempfile::Builder::new().prefix(name).tempdir_in(base).unwrap()
}
