//! Mutated calibration JSON (byte flips, truncation, splicing, numbers replaced by NaN, infinity,
//! huge or negative values): never a panic, never a hang, and every accepted file is a valid
//! camera with finite everything. Plus the regression test for NaN fields named by their full
//! JSON path.

use std::path::Path;
use std::time::{Duration, Instant};

use glam::{DVec2, DVec3};
use proptest::prelude::*;
use svdist_camera::fixtures::fuzz::{apply, mutation};
use svdist_camera::*;

fn front_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../calibration/woodscape/front.json")).unwrap()
}

#[test]
fn nan_fields_are_named_by_their_full_json_path() {
    let text = front_text();
    for (from, to, field) in [
        ("-31.988", "NaN", "intrinsic.k2"),
        ("48.275", "-Infinity", "intrinsic.k3"),
        ("-0.5879", "NaN", "extrinsic.quaternion[1]"),
        ("0.66017", "Infinity", "extrinsic.translation[2]"),
    ] {
        let broken = text.replacen(from, to, 1);
        let m = Calibration::from_json(&broken, Path::new("cam.json"))
            .unwrap_err()
            .to_string();
        assert!(m.contains("cam.json"), "{m}");
        assert!(m.contains(&format!("field `{field}`")), "`{m}` does not name `{field}`");
    }
}

const ODD_NUMBERS: [&str; 12] = [
    "NaN",
    "Infinity",
    "-Infinity",
    "1e308",
    "-1e308",
    "1e400",
    "-5",
    "0",
    "1e-320",
    "null",
    "\"x\"",
    "4294967296",
];

fn check_accepted(cal: &Calibration) {
    let cam = &cal.camera;
    for (field, v) in cam.model().parameters() {
        assert!(v.is_finite(), "accepted non-finite {field} = {v}");
    }
    assert!(cal.extrinsic.quaternion.iter().all(|q| q.is_finite()));
    assert!(cal.extrinsic.translation.iter().all(|q| q.is_finite()));
    let norm = cal.extrinsic.quaternion.iter().map(|q| q * q).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() <= 0.01, "accepted quaternion of norm {norm}");
    // The same intrinsics validate again, and θ_max is a real angle.
    Camera::new(*cam.intrinsics()).expect("an accepted camera re-validates");
    assert!(cam.theta_max().is_finite() && cam.theta_max() > 0.0);
    let (w, h) = cam.size();
    assert!(w > 0 && h > 0);
    for p in [DVec3::Z, DVec3::new(1.0, 0.5, 2.0), DVec3::new(-1.0, 2.0, 0.1)] {
        if let Some(px) = cam.project(p) {
            assert!(px.is_finite(), "project({p}) = {px}");
        }
    }
    if let Some(r) = cam.unproject(DVec2::new(w as f64 / 2.0, h as f64 / 2.0)) {
        assert!(r.is_finite());
    }
    // Written back, it reads back the same.
    let again = Calibration::from_json(&cal.to_json(), Path::new("again.json")).expect("round trip");
    assert_eq!(&again, cal);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_calibration_json_never_panics_and_accepted_is_valid(
        mutations in prop::collection::vec(mutation(&ODD_NUMBERS), 1..4)
    ) {
        let text = apply(front_text().as_bytes(), &mutations);
        let text = String::from_utf8_lossy(&text).into_owned();
        let start = Instant::now();
        let result = std::panic::catch_unwind(|| {
            if let Ok(cal) = Calibration::from_json(&text, Path::new("mutated.json")) {
                check_accepted(&cal);
            }
        });
        prop_assert!(result.is_ok(), "panicked on {:?}", text);
        prop_assert!(start.elapsed() < Duration::from_secs(2), "took {:?}", start.elapsed());
    }
}
