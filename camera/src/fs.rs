//! The one atomic file writer of the workspace. Every file is written under a temporary name
//! beside its final one, synced to disk and renamed into place, and then its folder is synced,
//! so that no partial file ever stands under a final name, even after a crash.
//!
//! Temporary names carry the host, the process and a counter (`.{name}.{host}-{pid}-{n}.tmp`),
//! so that shards on several machines writing into one shared folder never collide, and so that a
//! later run can tell which leftovers of a killed run it may delete (svdist-datasets parses them
//! back).

use std::ffi::OsString;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// This machine's name, reduced to `[A-Za-z0-9_]` so that it can stand inside a file name.
pub fn host_tag() -> String {
    let raw = std::env::var("HOSTNAME")
        .ok()
        .filter(|h| !h.trim().is_empty())
        .or_else(|| std::fs::read_to_string("/etc/hostname").ok())
        .unwrap_or_else(|| "host".into());
    let tag: String = raw
        .trim()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .take(64)
        .collect();
    if tag.is_empty() { "host".into() } else { tag }
}

/// A fresh temporary name beside `path`, as [`write_atomic`] writes to first:
/// `.{name}.{host}-{pid}-{n}.tmp`, `n` counting the names this process has made.
pub fn temporary_path(path: &Path) -> io::Result<PathBuf> {
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}: not a file path", path.display()),
        )
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut tmp_name = OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}-{}-{n}.tmp", host_tag(), std::process::id()));
    Ok(path.with_file_name(tmp_name))
}

/// Writes `bytes` to `path` atomically: to a temporary file beside it, which is synced to disk
/// and renamed into place; then the folder is synced, so that the rename is durable too. On
/// error the temporary file is removed and `path` is left as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = temporary_path(path)?;
    let write = || -> io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    };
    write().inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })?;
    sync_dir(path)
}

/// Syncs the folder that holds `path`, which makes a rename into it durable.
fn sync_dir(path: &Path) -> io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    File::open(dir)?.sync_all()
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;

    #[test]
    fn temporary_names_carry_host_pid_and_counter() {
        let tmp = temporary_path(Path::new("some/dir/00012_FV.png")).unwrap();
        let name = tmp.file_name().unwrap().to_str().unwrap().to_owned();
        assert_eq!(tmp.parent(), Some(Path::new("some/dir")));
        let prefix = format!(".00012_FV.png.{}-{}-", host_tag(), std::process::id());
        let n = name.strip_prefix(&prefix).and_then(|r| r.strip_suffix(".tmp")).unwrap();
        assert!(n.parse::<u64>().is_ok(), "{name}");
        assert!(temporary_path(Path::new("/")).is_err());
    }

    /// The names of the entries of `dir`.
    fn listing(dir: &Path) -> BTreeSet<OsString> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect()
    }

    #[test]
    fn the_file_appears_whole_and_no_temporary_is_left() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("front.json");
        for bytes in [&b"{\"a\": 1}\n"[..], b"replaced"] {
            write_atomic(&path, bytes).unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), bytes);
        }
        assert_eq!(listing(dir.path()), BTreeSet::from(["front.json".into()]));
    }

    #[test]
    fn a_failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("missing").join("front.json");
        let e = write_atomic(&path, b"x").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound);
        assert!(listing(dir.path()).is_empty());
        // The rename fails (a folder stands under the name): the temporary file is removed.
        let taken = dir.path().join("taken");
        std::fs::create_dir(&taken).unwrap();
        std::fs::write(taken.join("inside"), b"y").unwrap();
        assert!(write_atomic(&taken, b"x").is_err());
        assert_eq!(listing(dir.path()), BTreeSet::from(["taken".into()]));
    }

    #[test]
    fn host_tags_are_file_name_safe() {
        let tag = host_tag();
        assert!(!tag.is_empty());
        assert!(tag.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'), "{tag}");
    }
}
