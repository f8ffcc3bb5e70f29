//! `svdist calib` as a user runs it.

mod common;
use common::svdist;

#[test]
fn calib_describes_woodscape_front() {
    let out = svdist(&[
        "calib",
        "calibration/woodscape/front.json",
        "--json",
        "--project",
        "0,0,1",
        "--unproject",
        "643.442,479.407",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["model"], "radial_poly");
    assert_eq!((v["width"].as_u64(), v["height"].as_u64()), (Some(1280), Some(966)));
    // WoodScape's cameras are sold as 190° horizontal.
    let hfov = v["fov_deg"]["horizontal"].as_f64().unwrap();
    assert!((hfov - 190.0).abs() < 1.0, "{hfov}");
    // The optical axis lands on the principal point and back.
    let px = &v["project"]["pixel"];
    assert!((px[0].as_f64().unwrap() - 643.442).abs() < 1e-9 && (px[1].as_f64().unwrap() - 479.407).abs() < 1e-9);
    let ray = &v["unproject"]["ray"];
    assert!((ray[2].as_f64().unwrap() - 1.0).abs() < 1e-12, "{ray}");

    let text = svdist(&["calib", "calibration/woodscape/front.json"]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(
        text.contains("radial_poly") && text.contains("θ_max") && text.contains("189.77° horizontal"),
        "{text}"
    );
}

#[test]
fn calib_fails_clearly_on_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad_cam.json");
    std::fs::write(&bad, r#"{"name": "FV", "extrinsic": {"quaternion": [0,0,0,1], "translation": [0,0,0]}, "intrinsic": {"model": "radial_poly", "width": 1280, "height": 966}}"#).unwrap();
    let out = svdist(&["calib", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad_cam.json") && err.contains("intrinsic.k1"), "{err}");
    let out = svdist(&["calib", "calibration/woodscape/front.json", "--project", "1,2"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--project takes 3"));
}
