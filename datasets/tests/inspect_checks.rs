//! Issue 13's inspect items on a CPU-built dataset (no GPU): degenerate renders (no valid pixel,
//! one colour) fail; edited vehicle data fail, field named; manifests whose sequences disagree
//! with their frames are refused by inspect and by the reader alike, naming `manifest.json` and
//! the field, without a panic.

mod synthetic;

use std::path::Path;

use serde_json::{Value, json};
use svdist_camera::CameraName;
use svdist_datasets::codec::{self, to_json_pretty};
use svdist_datasets::{Dataset, FileKind, Layout, LoadOptions, validate};

fn problems_naming(root: &Path, file: &Path, what: &str) -> Vec<String> {
    let report = validate(root);
    let named: Vec<String> = report
        .problems
        .iter()
        .filter(|p| p.starts_with(&file.display().to_string()) && p.contains(what))
        .cloned()
        .collect();
    assert!(
        !named.is_empty(),
        "inspect does not name {} with `{what}`:\n{}",
        file.display(),
        report.problems.join("\n")
    );
    named
}

fn load_all(root: &Path) -> Result<usize, String> {
    let ds = Dataset::open(root).map_err(|e| e.to_string())?;
    let options = LoadOptions {
        instances: true,
        ..Default::default()
    };
    for e in ds.entries() {
        ds.load(e, &options).map_err(|e| e.to_string())?;
    }
    Ok(ds.entries().len())
}

#[test]
fn the_synthetic_dataset_passes_inspect_and_loads() {
    let dir = synthetic::copy("clean");
    let report = validate(dir.path());
    assert!(report.is_ok(), "{}", report.problems.join("\n"));
    let summary = report.summary.unwrap();
    assert!(summary.stats.valid > 0);
    assert_eq!(load_all(dir.path()), Ok(24));
}

/// What a GPU adapter that draws nothing writes: sky colour everywhere, no valid pixel.
#[test]
fn a_degenerate_render_fails_inspect() {
    let dir = synthetic::copy("degenerate");
    let root = dir.path();
    let layout = Layout::new(root);
    let (w, h) = (160u32, 121u32);
    let n = (w * h) as usize;
    let sky: Vec<u8> = [135u8, 180, 230].repeat(n);
    let rgb = layout.path(FileKind::Rgb, 1, CameraName::FV);
    std::fs::write(&rgb, codec::encode_rgb_png(w, h, &sky)).unwrap();
    let prev = layout.path(FileKind::Previous, 2, CameraName::MVR);
    std::fs::write(&prev, codec::encode_rgb_png(w, h, &sky)).unwrap();
    // No valid pixel, and everything consistent with that (void classes, no instances).
    let (f, cam) = (3, CameraName::RV);
    let void = vec![0u8; n];
    std::fs::write(
        layout.path(FileKind::Distance, f, cam),
        codec::encode_distance_exr(w, h, &vec![0.0; n], &vec![false; n]),
    )
    .unwrap();
    std::fs::write(
        layout.path(FileKind::GtLabels, f, cam),
        codec::encode_gray8_png(w, h, &void),
    )
    .unwrap();
    std::fs::write(
        layout.path(FileKind::RgbLabels, f, cam),
        codec::encode_rgb_png(w, h, &codec::rgb_labels(&void)),
    )
    .unwrap();
    std::fs::write(
        layout.path(FileKind::Instance, f, cam),
        codec::encode_gray16_png(w, h, &vec![0; n]),
    )
    .unwrap();
    // The polygon, box and motion files that go with no instance.
    let image = svdist_datasets::layout::image_name(f, cam);
    let files = svdist_datasets::annotations::encode_files(
        &image,
        (w, h),
        (&void, &vec![0; n]),
        &[],
        None,
        codec::Encoding::default(),
    );
    for (kind, bytes) in files.unwrap() {
        std::fs::write(layout.path(kind, f, cam), bytes).unwrap();
    }

    problems_naming(root, &rgb, "every pixel is the colour [135, 180, 230]");
    problems_naming(root, &prev, "every pixel is the colour");
    problems_naming(root, &layout.path(FileKind::Distance, f, cam), "no valid pixel");
    let report = validate(root);
    assert_eq!(report.problems.len(), 3, "{}", report.problems.join("\n"));
}

fn edit_json(path: &Path, edit: impl FnOnce(&mut Value)) {
    // Read exactly, so that the fields not edited keep their bits.
    let mut v: Value = svdist_datasets::json::parse_exact(&std::fs::read(path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(path, to_json_pretty(&v)).unwrap();
}

/// Moving the ego 50 m, a speed of 999 km/h, frame 77, a timestamp or even a reformatted file:
/// each differs from what the generator writes and is named with its field.
#[test]
fn edited_vehicle_data_fail_inspect() {
    let dir = synthetic::copy("vehicle");
    let root = dir.path();
    let layout = Layout::new(root);
    let moved = layout.path(FileKind::VehicleData, 0, CameraName::FV);
    edit_json(&moved, |v| {
        let x = v["ego_pose"]["translation"][0].as_f64().unwrap();
        v["ego_pose"]["translation"][0] = json!(x + 50.0);
    });
    let fast = layout.path(FileKind::VehicleData, 1, CameraName::MVL);
    edit_json(&fast, |v| v["ego_speed"] = json!(999.0));
    let renumbered = layout.path(FileKind::VehicleDataPrevious, 2, CameraName::MVR);
    edit_json(&renumbered, |v| v["frame"] = json!(77));
    let body = layout.path(FileKind::VehicleData, 3, CameraName::RV);
    edit_json(&body, |v| v["ego_body_instance"] = json!(9999));
    let reformatted = layout.path(FileKind::VehicleData, 4, CameraName::FV);
    let text = std::fs::read_to_string(&reformatted).unwrap();
    std::fs::write(&reformatted, text.replace("    ", "  ")).unwrap();

    problems_naming(root, &moved, "field `ego_pose`");
    problems_naming(root, &fast, "field `ego_speed`: 999.0");
    problems_naming(root, &renumbered, "field `frame`: Some(77)");
    problems_naming(root, &body, "field `ego_body_instance`");
    problems_naming(root, &reformatted, "not the file the generator writes");
    assert_eq!(validate(root).problems.len(), 5);
    // The reader reads such files (they are well-formed); inspect is what catches them.
    assert_eq!(load_all(root), Ok(24));
}

/// Manifests whose sequences disagree with their frame list (issue 13, item 7): inspect used to
/// panic (range end index out of range) and the reader accepted them.
#[test]
fn inconsistent_manifests_are_refused_naming_the_field() {
    type Edit = fn(&mut Value);
    let cases: [(&str, Edit, &str); 10] = [
        (
            "frames = 1000",
            |m| m["sequences"][0]["frames"] = json!(1000),
            "sequences[0].frames",
        ),
        (
            "first_frame = 2^64 − 1",
            |m| m["sequences"][0]["first_frame"] = json!(u64::MAX),
            "sequences[0].first_frame",
        ),
        ("frames = []", |m| m["frames"] = json!([]), "sequences[0].frames"),
        (
            "sequence frames = 0",
            |m| m["sequences"][2]["frames"] = json!(0),
            "sequences[2].frames",
        ),
        (
            "frame out of order",
            |m| m["frames"][3]["frame"] = json!(u64::MAX),
            "frames[3].frame",
        ),
        (
            "frame in another sequence",
            |m| m["frames"][1]["sequence"] = json!(2),
            "frames[1].sequence",
        ),
        (
            "frame time",
            |m| m["frames"][5]["time"] = json!(1e300),
            "frames[5].time",
        ),
        (
            "lens set of another pose",
            |m| m["sequences"][1]["lenses"]["FV"] = json!(1),
            "sequences[1].lenses.FV",
        ),
        (
            "lens set that does not exist",
            |m| m["sequences"][1]["lenses"]["RV"] = json!(usize::MAX),
            "sequences[1].lenses.RV",
        ),
        (
            "split naming another split's sequence",
            |m| m["splits"]["val"]["sequences"] = json!([0]),
            "splits.val.sequences[0]",
        ),
    ];
    let dir = synthetic::copy("manifest");
    let root = dir.path();
    let path = root.join("manifest.json");
    let clean = std::fs::read(&path).unwrap();
    for (what, edit, field) in cases {
        let mut m: Value = svdist_datasets::json::parse_exact(&clean).unwrap();
        edit(&mut m);
        std::fs::write(&path, to_json_pretty(&m)).unwrap();
        let report = validate(root);
        assert!(
            report.problems.len() == 1
                && report.problems[0].starts_with(&path.display().to_string())
                && report.problems[0].contains(&format!("field `{field}`")),
            "{what}: inspect says {:?}",
            report.problems
        );
        let e = Dataset::open(root).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            e.starts_with(&path.display().to_string()) && e.contains(&format!("field `{field}`")),
            "{what}: the reader says `{e}`"
        );
    }
    std::fs::write(&path, &clean).unwrap();
    assert!(validate(root).is_ok());
}
