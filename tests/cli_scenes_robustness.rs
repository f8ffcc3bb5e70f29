//! Issue 13 through the CLI: `export-scene --time` out of range, `calib --project 0,0,0`, and
//! asset files that used to panic inside the importer print an error and no panic output.

mod common;

use common::{scratch, stderr, svdist_in};

#[test]
fn export_scene_refuses_absurd_times_naming_the_flag() {
    let dir = scratch("export-time");
    for t in ["1e308", "-1e308", "1e7", "inf", "NaN"] {
        let o = svdist_in(dir.path(), &["export-scene", "--time", t, "--out", "s.glb"]);
        assert!(!o.status.success(), "--time {t} accepted");
        let e = stderr(&o);
        assert!(e.contains("--time"), "{e}");
        assert!(!dir.path().join("s.glb").exists());
    }
}

#[test]
fn calib_project_at_the_optical_centre_says_so() {
    let dir = scratch("calib-origin");
    let front = concat!(env!("CARGO_MANIFEST_DIR"), "/calibration/woodscape/front.json");
    let o = svdist_in(dir.path(), &["calib", front, "--project", "0,0,0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("optical centre"), "{out}");
    assert!(!out.contains("beyond θ_max"), "{out}");
    let o = svdist_in(dir.path(), &["calib", front, "--project", "1,nan,1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--project"), "{}", stderr(&o));
    // Points too far for f64 arithmetic still project by their direction.
    let o = svdist_in(dir.path(), &["calib", front, "--project", "0,0,1e308", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["project"]["pixel"][0].is_f64(), "{v}");
}

#[test]
fn broken_gltf_assets_give_an_error_naming_the_file_and_no_panic_output() {
    let dir = scratch("gltf-panic");
    let gltf = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}], "scene": 0,
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 99}}]}],
        "accessors": []
    });
    std::fs::write(dir.path().join("bad.gltf"), gltf.to_string()).unwrap();
    let mut escaped = gltf.clone();
    escaped["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 0.into();
    escaped["images"] = serde_json::json!([{"uri": "%aé.png"}]);
    std::fs::write(dir.path().join("escaped.gltf"), escaped.to_string()).unwrap();
    for asset in ["bad.gltf", "escaped.gltf"] {
        let config = format!(
            "[assets]\nfiles = [{{ path = \"{asset}\", class = \"vehicles\" }}]\nreplace_builtin = [\"vehicles\"]\n"
        );
        std::fs::write(dir.path().join("scene.toml"), config).unwrap();
        let o = svdist_in(
            dir.path(),
            &["export-scene", "--config", "scene.toml", "--out", "s.glb"],
        );
        assert!(!o.status.success());
        let e = stderr(&o);
        assert!(e.contains(asset), "{e}");
        assert!(!e.contains("panicked") && !e.contains("backtrace"), "{e}");
    }
}
