//! `svdist experiment lens-diversity --preset tiny` as a user runs it: every dataset, run,
//! evaluation, table and chart of the sweep, end to end; run again, it resumes from disk and
//! reports the same numbers; `--lenses` and `--inputs` outside the preset are refused.

use std::path::Path;

mod common;
use common::{scratch, svdist};

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG", "{} is a PNG", path.display());
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn a_tiny_sweep_runs_end_to_end_and_resumes() {
    let dir = scratch("lens-diversity");
    let out = dir.path().join("sweep");
    let args = [
        "experiment",
        "lens-diversity",
        "--preset",
        "tiny",
        "--out",
        out.to_str().unwrap(),
    ];
    let first = svdist(&args);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));

    // Two lens counts (4 and online) × four camera inputs × two seeds, each on three test sets.
    let results: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let runs = results.as_array().unwrap();
    assert_eq!(runs.len(), 16);
    for r in runs {
        let reports = r["reports"].as_array().unwrap();
        assert_eq!(reports.len(), 3);
        for rep in reports {
            let abs_rel = rep["overall"]["abs_rel"].as_f64().unwrap();
            assert!(abs_rel.is_finite() && abs_rel > 0.0, "{rep}");
            assert_eq!(
                rep["per_camera"].as_object().unwrap().len(),
                4,
                "all four poses are tested"
            );
        }
    }
    for input in ["none", "ct", "ct-paper", "rays"] {
        assert!(out.join("runs/online/seed1").join(input).join("latest.json").exists());
        let config = std::fs::read_to_string(out.join("runs/N004/seed0").join(input).join("config.json")).unwrap();
        assert!(config.contains(&format!("\"camera_input\": \"{input}\"")), "{config}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for heading in [
        "## Abs Rel on the seen region test set",
        "## Abs Rel on the interpolation test set",
        "## Abs Rel on the extrapolation test set",
        "| N | none | ct | ct-paper | rays | ct − none | ct-paper − none | rays − none |",
        "## All seven metrics",
        "## Abs Rel per camera",
    ] {
        assert!(report.contains(heading), "the report lacks `{heading}`:\n{report}");
    }
    assert!(report.contains("| online |"), "{report}");
    let (w, h) = png_size(&out.join("chart.png"));
    assert!(w > 600 && h > 300, "chart {w}×{h}");
    // Three test sets × two poses, RGB + ground truth + one prediction per camera input.
    assert_eq!(png_size(&out.join("samples.png")), (64 * 6, 64 * 6));

    // Run again: everything is on disk, nothing is trained again, and the numbers are the same.
    let again = svdist(&args);
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let rerun: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let abs_rels = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .flat_map(|r| {
                r["reports"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x["overall"]["abs_rel"].as_f64().unwrap())
            })
            .collect()
    };
    assert_eq!(abs_rels(&rerun), abs_rels(&results));
}

#[test]
fn a_folder_of_something_else_is_refused_and_left_alone() {
    let dir = scratch("lens-diversity-foreign");
    let mine = dir.path().join("notes.txt");
    std::fs::write(&mine, "mine").unwrap();
    let out = svdist(&[
        "experiment",
        "lens-diversity",
        "--preset",
        "tiny",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("not a lens-diversity sweep"), "{e}");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "nothing was written");
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "mine");
}

/// `--lenses` and `--inputs` pick from the preset's lists; anything else is refused, naming the
/// flag and the value, before anything is written.
#[test]
fn a_lens_count_or_input_outside_the_preset_is_refused() {
    let dir = scratch("lens-diversity-subset");
    let out = dir.path().join("sweep");
    for (flag, value) in [("--lenses", "16"), ("--lenses", "4,many"), ("--inputs", "ct,fisheye")] {
        let o = svdist(&[
            "experiment",
            "lens-diversity",
            "--preset",
            "tiny",
            flag,
            value,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success(), "{flag} {value} was accepted");
        let e = String::from_utf8_lossy(&o.stderr);
        let bad = value.rsplit(',').next().unwrap();
        assert!(
            e.contains(flag) && e.contains(bad) && e.contains("not one of this preset's"),
            "{e}"
        );
        assert!(!out.exists(), "{flag} {value}: something was written");
    }
}
