//! `svdist generate` and `svdist inspect` as a user runs them: a run killed mid-way and run
//! again ends with a clean run's bytes; bad input is refused with the file (or key) and the
//! problem named, never a panic.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

mod common;
use common::{files_under as files, scratch, stderr, svdist};

/// A clean `--preset tiny` run, once per run of this file.
fn clean() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch("clean");
        let out = svdist(&[
            "generate",
            "--preset",
            "tiny",
            "--quiet",
            "--out",
            dir.path().to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        dir
    })
    .path()
}

#[test]
fn a_killed_run_run_again_ends_with_a_clean_runs_bytes() {
    let clean = clean();
    let dir = scratch("killed");
    let out = dir.path().to_str().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_svdist"))
        .args(["generate", "--preset", "tiny", "--quiet", "--out", out])
        .env("NODEVICE_SELECT", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it (SIGKILL: no clean-up of any kind) once the first frame is on disk.
    let last_of_frame_0 = dir.path().join("vehicle_data/previous_images/00000_RV.json");
    let started = Instant::now();
    while !last_of_frame_0.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        assert!(started.elapsed() < Duration::from_secs(120), "no frame appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = files(dir.path());
    let total = files(clean).len();
    assert!(
        partial.len() < total,
        "killed too late: {} of {total} files",
        partial.len()
    );

    let again = svdist(&["generate", "--preset", "tiny", "--quiet", "--out", out]);
    assert!(again.status.success(), "{}", stderr(&again));
    let report = stderr(&again);
    assert!(!report.contains(" 0 already complete"), "nothing was resumed: {report}");
    let (a, b) = (files(clean), files(dir.path()));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "different files (temporary files left?)"
    );
    for (name, bytes) in &a {
        assert!(bytes == &b[name], "{} differs from a clean run's", name.display());
    }
    let inspect = svdist(&["inspect", out]);
    assert!(inspect.status.success(), "{}", stderr(&inspect));
}

fn assert_refused(out: &Output, needles: &[&str]) {
    let e = stderr(out);
    assert!(!out.status.success(), "accepted: {e}");
    assert_eq!(out.status.code(), Some(1), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
}

#[test]
fn generate_names_bad_input() {
    let dir = scratch("bad");
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    // An output folder that cannot be made (root may write anywhere, but not below a file).
    let under_file = file.join("dataset");
    let o = svdist(&["generate", "--preset", "tiny", "--out", under_file.to_str().unwrap()]);
    assert_refused(&o, &[under_file.to_str().unwrap(), "cannot write"]);
    let out = dir.path().join("never").to_str().unwrap().to_owned();
    for (config, needles) in [
        ("framez = 3\n", vec!["framez"]),
        ("frames = 0\n", vec!["`frames`", "at least 2"]),
        ("resolution = [-320, 242]\n", vec!["`resolution`", "-320"]),
        ("[render]\ncolor_samples = 99\n", vec!["`render.color_samples`"]),
        (
            "[lenses]\nspread = { focal_scale = 0.2, coefficient_scale = 0.3, principal_offset_px = 100000.0, aspect_ratio = 0.0 }\n",
            vec!["`lenses.spread`", "monotonic"],
        ),
    ] {
        let path = dir.path().join("config.toml");
        std::fs::write(&path, config).unwrap();
        let o = svdist(&[
            "generate",
            "--preset",
            "tiny",
            "--config",
            path.to_str().unwrap(),
            "--out",
            &out,
        ]);
        let mut needles = needles;
        needles.push(path.to_str().unwrap());
        assert_refused(&o, &needles);
    }
    assert_refused(
        &svdist(&["generate", "--frames", "0", "--out", &out]),
        &["--frames", "`frames`"],
    );
    assert_refused(
        &svdist(&["generate", "--resolution", "-320x242", "--out", &out]),
        &["--resolution", "-320"],
    );
    assert_refused(
        &svdist(&["generate", "--spread", "huge", "--out", &out]),
        &["--spread", "huge"],
    );
    assert_refused(
        &svdist(&["generate", "--shard", "3/3", "--out", &out]),
        &["--shard", "3/3"],
    );
    assert!(!Path::new(&out).exists(), "a refused config wrote nothing");
}

#[test]
fn inspect_passes_a_clean_dataset_and_names_broken_files() {
    let clean = clean();
    let dir = scratch("inspect");
    let sheet = dir.path().join("sheet.png");
    let o = svdist(&["inspect", clean.to_str().unwrap(), "--preview", sheet.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("12 sets over 4 poses") && text.contains("test_unseen"),
        "{text}"
    );
    assert!(std::fs::read(&sheet).unwrap().starts_with(b"\x89PNG"));

    let broken = dir.path().join("broken");
    for (rel, bytes) in files(clean) {
        let p = broken.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
    let png = broken.join("semantic_annotations/gtLabels/00003_MVR.png");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n truncated").unwrap();
    let exr = broken.join("distance/00006_FV.exr");
    std::fs::remove_file(&exr).unwrap();
    let json = broken.join("calibration_data/calibration/00008_RV.json");
    std::fs::write(&json, "{\"name\": \"RV\"}").unwrap();
    let o = svdist(&["inspect", broken.to_str().unwrap()]);
    assert_refused(
        &o,
        &[
            &format!("{}: not a readable PNG", png.display()),
            &format!("{}: missing", exr.display()),
            &format!("{}: field `extrinsic`: missing", json.display()),
        ],
    );
    let o = svdist(&["inspect", dir.path().to_str().unwrap()]);
    assert_refused(&o, &["manifest.json", "missing"]);
}
