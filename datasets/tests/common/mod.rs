//! Helpers shared by the integration tests: one tiny dataset per test binary, and byte-for-byte
//! comparison of dataset folders.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use svdist_datasets::{GenerateConfig, GenerateOptions, Preset, generate};

mod scratch;
pub use scratch::scratch;

/// The `--preset tiny` dataset, generated once per test binary.
pub fn tiny() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch("tiny");
        let config = GenerateConfig::preset(Preset::Tiny);
        let report = generate(&config, &GenerateOptions::new(dir.path())).expect("the tiny preset renders");
        assert_eq!((report.frames, report.rendered, report.skipped), (9, 9, 0));
        dir
    })
    .path()
}

/// Every file under `root`, relative path → bytes.
pub fn files(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(p.strip_prefix(root).unwrap().to_owned(), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(root, root, &mut out);
    out
}

/// Asserts that two dataset folders hold the same files with the same bytes.
pub fn assert_same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names_a: Vec<&PathBuf> = fa.keys().collect();
    let names_b: Vec<&PathBuf> = fb.keys().collect();
    assert_eq!(names_a, names_b, "the two datasets hold different files");
    for (name, bytes) in &fa {
        assert!(
            bytes == &fb[name],
            "{} differs between {} and {}",
            name.display(),
            a.display(),
            b.display()
        );
    }
}

/// Copies a dataset folder.
pub fn copy_dataset(from: &Path, to: &Path) {
    for (rel, bytes) in files(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}
