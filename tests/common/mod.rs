//! What every workspace test needs: the binary, run as a user runs it, and the datasets crate's
//! helpers (scratch folders under cargo's target directory, the tiny dataset, folder contents).

#![allow(dead_code, unused_imports)] // each test file uses its own part

use std::path::Path;
use std::process::{Command, Output};

// The datasets crate's test helpers: scratch folders, the tiny dataset, folder contents.
#[path = "../../datasets/tests/common/mod.rs"]
mod datasets_common;
pub use datasets_common::{files as files_under, scratch, tiny as tiny_dataset};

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
