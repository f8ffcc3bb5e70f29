//! Atomic files, written through [`svdist_camera::fs::write_atomic`]: every file is written under
//! a temporary name beside its final one, synced and renamed into place, so that no partial file
//! ever stands under a final name. Temporary names carry the host, the process and a counter
//! (`.{name}.{host}-{pid}-{n}.tmp`), so that shards on several machines writing into one shared
//! folder never collide, and so that a later run can tell which leftovers of a killed run it may
//! delete: this module parses them back.

use std::path::{Path, PathBuf};

pub use svdist_camera::fs::host_tag;

use crate::error::{DatasetError, Result};

/// Writes `bytes` to `path` atomically (temporary name, fsync, rename, fsync of the folder).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if path.file_name().is_none() {
        return Err(DatasetError::Invalid(format!("{}: not a file path", path.display())));
    }
    svdist_camera::fs::write_atomic(path, bytes).map_err(|e| DatasetError::write(path, e))
}

/// A leftover temporary file: the final name it stood for and the writer's tag.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TempFile {
    pub path: PathBuf,
    /// The file name it would have been renamed to.
    pub final_name: String,
    pub host: String,
    pub pid: Option<u32>,
}

/// Parses `.{final}.{host}-{pid}-{n}.tmp`.
pub fn parse_temp(path: &Path) -> Option<TempFile> {
    let name = path.file_name()?.to_str()?;
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (final_name, tag) = inner.rsplit_once('.')?;
    let mut parts = tag.rsplitn(3, '-');
    let _counter = parts.next()?;
    let pid = parts.next().and_then(|p| p.parse().ok());
    let host = parts.next().unwrap_or("").to_owned();
    Some(TempFile {
        path: path.to_owned(),
        final_name: final_name.to_owned(),
        host,
        pid,
    })
}

/// Temporary files in `dir` (not recursive); a missing folder has none.
pub fn temp_files(dir: &Path) -> Vec<TempFile> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<TempFile> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| parse_temp(&e.path()))
        .collect();
    out.sort_by(|a, b| a.path.cmp(&b.path));
    out
}

/// Whether the writer of a temporary file may still be running: it is, unless it ran on this
/// host and its process is gone.
pub fn writer_may_be_alive(t: &TempFile) -> bool {
    if t.host != host_tag() {
        return true;
    }
    match t.pid {
        Some(pid) if pid == std::process::id() => true,
        Some(pid) => Path::new(&format!("/proc/{pid}")).exists() || !Path::new("/proc/self").exists(),
        None => false,
    }
}

pub fn create_dir_all(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| DatasetError::write(dir, e))
}

pub fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| DatasetError::read(path, e))
}

pub fn read_to_string(path: &Path) -> Result<String> {
    let bytes = read(path)?;
    String::from_utf8(bytes).map_err(|_| DatasetError::corrupt(path, "not UTF-8 text"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_names_parse_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("00012_FV.png");
        write_atomic(&path, b"x").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"x");
        assert!(temp_files(dir.path()).is_empty(), "the temporary file was renamed");
        let t = parse_temp(Path::new(".00012_FV.png.my_host-4242-7.tmp")).unwrap();
        assert_eq!(t.final_name, "00012_FV.png");
        assert_eq!((t.host.as_str(), t.pid), ("my_host", Some(4242)));
        assert!(parse_temp(Path::new("00012_FV.png")).is_none());
    }

    #[test]
    fn the_writers_temporary_names_parse_back_as_ours() {
        let tmp = svdist_camera::fs::temporary_path(Path::new("rgb_images/00012_FV.png")).unwrap();
        let t = parse_temp(&tmp).unwrap();
        assert_eq!(t.final_name, "00012_FV.png");
        assert_eq!(
            (t.host.as_str(), t.pid),
            (host_tag().as_str(), Some(std::process::id()))
        );
        assert!(writer_may_be_alive(&t), "this process is alive");
    }

    #[test]
    fn a_failed_write_names_the_path_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing/00012_FV.png");
        let e = write_atomic(&path, b"x").unwrap_err().to_string();
        assert!(e.contains("missing/00012_FV.png"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
