//! What `svdist generate` refuses, and that a refusal writes nothing: a folder of the user's own,
//! sizes the adapter cannot bind, thread counts the machine cannot start, and scene assets that
//! fail to load; and that an OpenGL adapter either renders right or is refused.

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
fn an_opengl_adapter_writes_a_dataset_that_inspect_passes() {
    // llvmpipe through OpenGL once drew nothing (every pixel sky, none valid), and this run
    // exited 0 with such a dataset, which inspect called ok. Now the adapter either passes the
    // renderer's start-up self-check and renders right, or is refused before anything is written.
    let dir = scratch("gl");
    let out = dir.path().join("dataset");
    let out_arg = out.to_str().unwrap();
    let gl = [("WGPU_BACKEND", "gl")];
    let args = [
        "generate",
        "--preset",
        "tiny",
        "--sequences",
        "1",
        "--frames",
        "2",
        "--quiet",
        "--out",
        out_arg,
    ];
    let o = svdist_env(&args, &gl);
    if !o.status.success() {
        assert_refused(&o, &["mesa-vulkan-drivers"]);
        assert!(!out.exists(), "a refused adapter wrote {}", out.display());
        return;
    }
    assert!(stderr(&o).contains("Gl)"), "rendered on OpenGL: {}", stderr(&o));
    let inspected = svdist(&["inspect", out_arg]);
    assert!(inspected.status.success(), "{}", stderr(&inspected));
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
