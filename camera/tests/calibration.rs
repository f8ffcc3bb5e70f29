//! WoodScape calibration JSON: read, write, and every kind of bad input.

use std::path::{Path, PathBuf};
use svdist_camera::*;

fn front_json() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../calibration/woodscape/front.json")
}

#[test]
fn front_json_reads_and_writes_field_for_field() {
    let path = front_json();
    let cal = Calibration::load(&path).unwrap();
    assert_eq!(cal.name, "FV");
    assert_eq!(cal.extrinsic.quaternion, [0.5942, -0.5879, 0.3873, -0.3890]);
    assert_eq!(cal.extrinsic.translation, [3.7484, 0.0, 0.66017]);
    assert_eq!(
        cal.camera.intrinsics(),
        &Intrinsics::RadialPoly(RadialPoly::WOODSCAPE_FRONT)
    );
    // Written back in WoodScape's own layout, byte for byte: keys sorted, two-space indent, as
    // WoodScape's published scripts/calibration/front.json, whose first lines are these.
    let original = std::fs::read_to_string(&path).unwrap();
    assert_eq!(cal.to_json(), original);
    assert!(
        original.starts_with("{\n  \"extrinsic\": {\n    \"quaternion\": [\n      0.5942,\n"),
        "{original}"
    );
    let again = Calibration::from_json(&cal.to_json(), Path::new("again.json")).unwrap();
    assert_eq!(again, cal);
}

#[test]
fn every_model_round_trips_through_json() {
    for (_, camera) in svdist_camera::fixtures::every_model(1280, 960) {
        let cal = Calibration {
            name: "X".into(),
            extrinsic: Extrinsic {
                quaternion: [0.0, 0.0, 0.0, 1.0],
                translation: [1.0, 2.0, 3.0],
            },
            camera,
        };
        let text = cal.to_json();
        let back = Calibration::from_json(&text, Path::new("x.json")).unwrap();
        assert_eq!(back, cal, "{text}");
        assert!(text.contains(&format!("\"model\": \"{}\"", cal.camera.model_name())));
    }
}

/// Loads front.json with one edit applied, and returns the error text.
fn error_after(edit: impl Fn(&str) -> String) -> String {
    let text = edit(&std::fs::read_to_string(front_json()).unwrap());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken_fv.json");
    std::fs::write(&path, text).unwrap();
    let err = Calibration::load(&path).expect_err("broken calibration loaded");
    let msg = err.to_string();
    assert!(msg.contains("broken_fv.json"), "error does not name the file: {msg}");
    msg
}

/// A change to front.json's text.
type Edit = Box<dyn Fn(&str) -> String>;

#[test]
fn bad_input_names_file_and_field() {
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|s| s.replace("\"radial_poly\"", "\"fancy\"")),
            "intrinsic.model",
        ),
        (Box::new(|s| s.replace("\"k3\": 48.275,", "")), "intrinsic.k3"),
        (Box::new(|s| s.replace("339.749", "\"big\"")), "intrinsic.k1"),
        (Box::new(|s| s.replace("-31.988", "NaN")), "intrinsic.k2"),
        (Box::new(|s| s.replace("48.275", "-Infinity")), "intrinsic.k3"),
        (
            Box::new(|s| s.replace("\"width\": 1280.0", "\"width\": 0.0")),
            "intrinsic.width",
        ),
        (
            Box::new(|s| s.replace("\"height\": 966.0", "\"height\": -966.0")),
            "intrinsic.height",
        ),
        (
            Box::new(|s| s.replace("\"height\": 966.0", "\"height\": 966.5")),
            "intrinsic.height",
        ),
        (
            Box::new(|s| {
                s.replacen("0.5942", "0.0", 1)
                    .replace("-0.5879", "0.0")
                    .replace("0.3873", "0.0")
                    .replace("-0.389", "0.0")
            }),
            "extrinsic.quaternion",
        ),
        (
            Box::new(|s| s.replace("-0.389\n", "-0.389,\n 0.1\n")),
            "extrinsic.quaternion",
        ),
        (Box::new(|s| s.replace("339.749", "-339.749")), "intrinsic.k1"),
        (Box::new(|s| s.replace("\"name\": \"FV\"", "\"name\": 3")), "name"),
        (
            Box::new(|s| s.replace("\"poly_order\": 4", "\"poly_order\": 7")),
            "intrinsic.poly_order",
        ),
        (
            Box::new(|s| s.replace("\"aspect_ratio\": 1.0", "\"aspect_ratio\": 0.0")),
            "intrinsic.aspect_ratio",
        ),
    ];
    for (edit, field) in cases {
        let msg = error_after(edit);
        assert!(
            msg.contains(&format!("`{field}`")),
            "expected field `{field}` in: {msg}"
        );
    }
    let msg = error_after(|s| s[..s.len() / 2].to_owned());
    assert!(msg.contains("not valid JSON"), "{msg}");
    let missing = Calibration::load("/nonexistent/cal.json").unwrap_err().to_string();
    assert!(
        missing.contains("/nonexistent/cal.json") && missing.contains("cannot read"),
        "{missing}"
    );
}

#[test]
fn save_is_atomic_and_loadable() {
    let dir = tempfile::tempdir().unwrap();
    let cal = Calibration::load(front_json()).unwrap();
    let out = dir.path().join("fv.json");
    cal.save(&out).unwrap();
    assert_eq!(Calibration::load(&out).unwrap(), cal);
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names,
        vec![std::ffi::OsString::from("fv.json")],
        "temporary file left behind"
    );
    let unwritable = cal
        .save(dir.path().join("no/such/dir/fv.json"))
        .unwrap_err()
        .to_string();
    assert!(unwritable.contains("cannot write"), "{unwritable}");
    assert!(
        unwritable.contains("no/such/dir/fv.json"),
        "names the path: {unwritable}"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "nothing left by the failure"
    );
}
