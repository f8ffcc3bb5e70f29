//! Mutated calibration JSON (byte flips, truncation, splicing, numbers replaced by NaN, infinity,
//! huge or negative values): never a panic, never a hang, and every accepted file is a valid
//! camera with finite everything. Plus the regression test for NaN fields named by their full
//! JSON path.

use std::path::Path;
use std::time::{Duration, Instant};

use glam::{DVec2, DVec3};
use proptest::prelude::*;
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

/// Byte offsets and lengths of the numbers in a JSON text.
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    let mut in_string = false;
    while i < text.len() {
        let c = text[i];
        if in_string {
            if c == b'\\' {
                i += 1;
            } else if c == b'"' {
                in_string = false;
            }
            i += 1;
            continue;
        }
        if c == b'"' {
            in_string = true;
            i += 1;
            continue;
        }
        if c == b'-' || c.is_ascii_digit() {
            let start = i;
            while i < text.len() && matches!(text[i], b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9') {
                i += 1;
            }
            out.push((start, i - start));
            continue;
        }
        i += 1;
    }
    out
}

#[derive(Debug, Clone)]
enum Mutation {
    Flip { at: usize, xor: u8 },
    Truncate { keep: usize },
    Splice { from: usize, len: usize, to: usize },
    Number { which: usize, value: &'static str },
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

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1u8..=255).prop_map(|(at, xor)| Mutation::Flip { at, xor }),
        any::<usize>().prop_map(|keep| Mutation::Truncate { keep }),
        (any::<usize>(), 0usize..64, any::<usize>()).prop_map(|(from, len, to)| Mutation::Splice { from, len, to }),
        (any::<usize>(), prop::sample::select(ODD_NUMBERS.to_vec()))
            .prop_map(|(which, value)| Mutation::Number { which, value }),
    ]
}

fn apply(text: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut t = text.to_vec();
    for m in mutations {
        if t.is_empty() {
            break;
        }
        match *m {
            Mutation::Flip { at, xor } => {
                let n = t.len();
                t[at % n] ^= xor;
            }
            Mutation::Truncate { keep } => t.truncate(keep % (t.len() + 1)),
            Mutation::Splice { from, len, to } => {
                let from = from % t.len();
                let piece: Vec<u8> = t[from..(from + len).min(t.len())].to_vec();
                let to = to % (t.len() + 1);
                t.splice(to..to, piece);
            }
            Mutation::Number { which, value } => {
                let nums = numbers(&t);
                if nums.is_empty() {
                    continue;
                }
                let (start, len) = nums[which % nums.len()];
                t.splice(start..start + len, value.bytes());
            }
        }
    }
    t
}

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
        mutations in prop::collection::vec(mutation(), 1..4)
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
