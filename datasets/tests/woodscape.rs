//! The reader on a fixture shaped like the real WoodScape release (`tests/fixtures/woodscape`):
//! full-size 1280×966 images (flat bands, a few kB each), WoodScape's calibration JSON (FV is
//! `calibration/woodscape/front.json`), gtLabels, vehicle_data with WoodScape's fields only
//! (timestamp in µs, ego_speed in km/h), a previous image for one image only, and split files.

mod common;

use std::path::Path;

use svdist_camera::{Calibration, CameraName};
use svdist_datasets::*;

fn fixture() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/woodscape"))
}

#[test]
fn reads_the_woodscape_release_layout() {
    let ds = Dataset::open(fixture()).unwrap();
    assert_eq!(ds.kind, DatasetKind::WoodScape);
    let names: Vec<&str> = ds.entries().iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["00000_FV", "00001_MVL", "00002_RV"]);
    let train: Vec<&str> = ds
        .select(&Filter::split(Split::Train))
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    assert_eq!(train, ["00000_FV", "00002_RV"], "train.txt");
    let mvl = Filter {
        cameras: vec![CameraName::MVL],
        ..Default::default()
    };
    assert_eq!(ds.select(&mvl)[0].split, Some(Split::Val), "val.txt");
    let by_lens = Filter {
        lenses: vec![0],
        ..Default::default()
    };
    assert!(ds.select(&by_lens).is_empty(), "WoodScape images have no lens-set ids");

    // Full size: the calibration is WoodScape's front.json, field for field.
    let fv = ds.entry("00000_FV").unwrap();
    let s = ds.load(fv, &LoadOptions::default()).unwrap();
    let front = Calibration::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../calibration/woodscape/front.json"
    ))
    .unwrap();
    assert_eq!(s.calibration, front);
    assert_eq!((s.image.width, s.image.height), (1280, 966));
    assert!(s.distance.is_none(), "WoodScape has no distance");
    assert!(s.next.is_none(), "WoodScape has no sequences, so no t + 1");
    let prev = s.previous.as_ref().expect("previous_images/00000_FV_prev.png");
    assert_ne!(prev.data, s.image.data);
    let sem = s.semantics.as_ref().unwrap();
    assert_eq!(
        (sem.data[0], sem.data[(900 * 1280) as usize]),
        (0, 1),
        "void above, road below"
    );
    // Ego motion from WoodScape's vehicle data: speed and time only, displacement as OmniDet
    // computes it (mean speed × time between the frames).
    let ego = s.ego.as_ref().unwrap();
    assert_eq!((ego.timestamp_us, ego.speed_kmh), (1551093547127463, 10.8));
    let p = ego.previous.as_ref().unwrap();
    assert!((p.dt + 0.033333).abs() < 1e-9);
    assert!(p.camera_to_neighbour.is_none());
    let expected = 0.5 * (10.8 + 9.0) / 3.6 * 0.033333;
    assert!(
        (p.displacement - expected).abs() < 1e-12,
        "{} vs {expected}",
        p.displacement
    );

    // Resized to a network's size: the calibration scales exactly, labels stay class ids.
    let small = ds
        .load(
            fv,
            &LoadOptions {
                size: Some((320, 240)),
                ..Default::default()
            },
        )
        .unwrap();
    assert_eq!(small.calibration.camera, front.camera.resized(320, 240).unwrap());
    assert_eq!(small.calibration.extrinsic, front.extrinsic);
    assert_eq!(
        (small.image.width, small.image.height, small.image.data.len()),
        (320, 240, 320 * 240 * 3)
    );
    let sem = small.semantics.unwrap();
    assert!(
        sem.data.iter().all(|&c| [0, 1, 3].contains(&c)),
        "nearest neighbour never blends class ids"
    );
    // Each band of the fixture is flat, so an area average inside a band is the band's colour.
    assert_eq!(small.image.pixel(100, 10), s.image.pixel(400, 40));

    // An image without a previous image or previous vehicle data.
    let mvl = ds
        .load(ds.entry("00001_MVL").unwrap(), &LoadOptions::default())
        .unwrap();
    assert!(mvl.previous.is_none() && mvl.ego.unwrap().previous.is_none());
    assert_eq!(mvl.calibration.name, "MVL");
}

#[test]
fn a_broken_woodscape_file_is_named() {
    let dir = common::scratch("woodscape");
    common::copy_dataset(fixture(), dir.path());
    let cal = dir.path().join("calibration_data/calibration/00002_RV.json");
    let text = std::fs::read_to_string(&cal)
        .unwrap()
        .replace("\"k1\": 339.749", "\"k1\": \"fast\"");
    std::fs::write(&cal, text).unwrap();
    let labels = dir.path().join("semantic_annotations/gtLabels/00001_MVL.png");
    std::fs::write(&labels, b"\x89PNG garbage").unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    let e = ds
        .load(ds.entry("00002_RV").unwrap(), &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(&cal.display().to_string()) && e.contains("intrinsic.k1"),
        "{e}"
    );
    let e = ds
        .load(ds.entry("00001_MVL").unwrap(), &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(&labels.display().to_string()) && e.contains("not a readable PNG"),
        "{e}"
    );
    std::fs::write(dir.path().join("val.txt"), "00001_MVL.png\nnot-an-image\n").unwrap();
    let e = Dataset::open(dir.path()).err().unwrap().to_string();
    assert!(e.contains("val.txt: line 2"), "{e}");
}
