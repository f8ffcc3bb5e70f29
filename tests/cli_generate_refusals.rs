//! What `svdist generate` refuses, and that a refusal writes nothing: a GPU adapter that renders
//! wrong, a folder of the user's own, sizes the adapter cannot bind, thread counts the machine
//! cannot start, and scene assets that fail to load.

use std::path::Path;
use std::process::Output;

mod common;
use common::{files_under, scratch, stderr, svdist, svdist_env};

fn assert_refused(out: &Output, needles: &[&str]) {
    let e = stderr(out);
    assert!(!out.status.success(), "accepted: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
}

#[test]
fn an_opengl_adapter_is_refused_and_nothing_is_written() {
    // llvmpipe through OpenGL draws nothing (every pixel sky, none valid); before the self-check
    // this run exited 0 with such a dataset.
    let dir = scratch("gl");
    let out = dir.path().join("dataset");
    let o = svdist_env(
        &[
            "generate",
            "--preset",
            "tiny",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ],
        &[("WGPU_BACKEND", "gl")],
    );
    assert_refused(&o, &["mesa-vulkan-drivers"]);
    assert!(!out.exists(), "a refused adapter wrote {}", out.display());
}

#[test]
fn a_folder_that_is_not_an_svdist_dataset_is_left_untouched() {
    let dir = scratch("foreign");
    let copy = dir.path().join("woodscape");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/tests/fixtures/woodscape");
    for (rel, bytes) in files_under(&fixture) {
        let to = copy.join(rel);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::write(to, bytes).unwrap();
    }
    let before = files_under(&copy);
    assert!(before.len() > 10, "the fixture has its files");
    let o = svdist(&[
        "generate",
        "--preset",
        "tiny",
        "--quiet",
        "--out",
        copy.to_str().unwrap(),
    ]);
    assert_refused(&o, &["not an svdist dataset", copy.to_str().unwrap()]);
    assert_eq!(files_under(&copy), before, "every file as it was, and none added");
}

#[test]
fn sizes_threads_and_assets_that_cannot_work_are_refused_before_anything_is_written() {
    let dir = scratch("limits");
    let out = dir.path().join("dataset");
    let out_arg = out.to_str().unwrap();
    assert_refused(
        &svdist(&[
            "generate",
            "--preset",
            "tiny",
            "--resolution",
            "4096x4096",
            "--out",
            out_arg,
        ]),
        &["resolution", "4096×4096"],
    );
    assert_refused(
        &svdist(&["generate", "--preset", "tiny", "--jobs", "100000", "--out", out_arg]),
        &["--jobs", "100000"],
    );
    let config = dir.path().join("assets.toml");
    std::fs::write(
        &config,
        "[scene.parking-lot.assets]\nfolder = \"no-such-folder\"\nfiles = [{ path = \"car.glb\", class = \"vehicles\" }]\n\
         [scene.street.assets]\nfolder = \"no-such-folder\"\nfiles = [{ path = \"car.glb\", class = \"vehicles\" }]\n",
    )
    .unwrap();
    assert_refused(
        &svdist(&[
            "generate",
            "--preset",
            "tiny",
            "--config",
            config.to_str().unwrap(),
            "--out",
            out_arg,
        ]),
        &["car.glb"],
    );
    assert!(!out.exists(), "a refusal wrote {}", out.display());
}
