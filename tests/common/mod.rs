//! What every CLI test needs: the binary, run as a user runs it, and scratch folders under
//! cargo's target directory.

#![allow(dead_code)] // each test file uses its own part

use std::path::Path;
use std::process::{Command, Output};

/// `svdist ARGS` in `dir`, with Mesa's device-selection warning silenced.
pub fn svdist_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_svdist"))
        .args(args)
        .current_dir(dir)
        .env("NODEVICE_SELECT", "1")
        .output()
        .unwrap()
}

/// `svdist ARGS` in the repository root.
pub fn svdist(args: &[&str]) -> Output {
    svdist_in(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh folder, removed when dropped.
pub fn scratch(name: &str) -> tempfile::TempDir {
    let base = Path::new(env!("CARGO_TARGET_TMPDIR")).join("svdist-cli-tests");
    std::fs::create_dir_all(&base).unwrap();
    tempfile::Builder::new().prefix(name).tempdir_in(base).unwrap()
}

/// `svdist ARGS` in the repository root, with extra environment variables.
pub fn svdist_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_svdist"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NODEVICE_SELECT", "1")
        .envs(env.iter().copied())
        .output()
        .unwrap()
}

/// Every file under `root`, by path relative to it, with its bytes.
pub fn files_under(root: &Path) -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut std::collections::BTreeMap<std::path::PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(p.strip_prefix(root).unwrap().to_owned(), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = std::collections::BTreeMap::new();
    walk(root, root, &mut out);
    out
}

/// The tiny preset, rendered once per test binary (rendering is slow on a CPU).
pub fn tiny_dataset() -> &'static Path {
    static DIR: std::sync::OnceLock<(tempfile::TempDir, std::path::PathBuf)> = std::sync::OnceLock::new();
    &DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("tiny");
        let config = svdist_datasets::GenerateConfig::preset(svdist_datasets::Preset::Tiny);
        svdist_datasets::generate(&config, &svdist_datasets::GenerateOptions::new(&out))
            .expect("generate --preset tiny");
        (dir, out)
    })
    .1
}
