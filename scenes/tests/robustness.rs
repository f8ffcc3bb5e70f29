//! Regression tests for issue 13 (scenes and asset import): absurd export times, non-finite
//! material values, glTF inputs that panicked inside the gltf crate or in our URI decoding,
//! non-finite data that was reported without its file, and scene configs whose errors named a
//! merged text or took minutes (or all memory) to refuse.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glam::DVec3;
use svdist_scenes::{
    ImportOptions, Motion, Pose, Scene, SceneConfig, SceneKind, export_glb, export_glb_bytes, import_gltf, import_obj,
    import_scene,
};

mod common;
use common::{err, one_box};

fn assert_has(m: &str, parts: &[&str]) {
    for p in parts {
        assert!(m.contains(p), "`{m}` does not contain `{p}`");
    }
}

/// A one-box scene whose box drives at 10 m/s along x.
fn moving_box() -> Scene {
    one_box(Motion::ConstantVelocity {
        start: Pose::IDENTITY,
        velocity: DVec3::new(10.0, 0.0, 0.0),
        yaw_rate: 0.0,
    })
}

#[test]
fn export_refuses_absurd_times_and_writes_no_null() {
    let scene = moving_box();
    for t in [1e308, -1e308, 1e7, f64::NAN, f64::INFINITY] {
        let m = export_glb_bytes(&scene, t).expect_err("absurd time exported");
        assert!(m.contains("time"), "{m}");
    }
    // At the bound the export still works and holds no null.
    let bytes = export_glb_bytes(&scene, 1e6).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json = std::str::from_utf8(&bytes[20..20 + json_len]).unwrap();
    assert!(!json.contains("null"), "{json}");

    // A non-finite number anywhere is refused by name, and no file appears.
    let mut bad = moving_box();
    bad.materials[0].base_color = [f32::NAN, 1.0, 1.0, 1.0];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bad.glb");
    let m = err(export_glb(&bad, 0.0, &out));
    assert_has(&m, &["bad.glb", "material 0", "not finite"]);
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "a temporary file was left"
    );
}

fn write_obj(dir: &Path, mtl: &str) -> PathBuf {
    std::fs::write(dir.join("paint.mtl"), mtl).unwrap();
    let p = dir.join("car.obj");
    std::fs::write(
        &p,
        "mtllib paint.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\no body\nusemtl red\nf 1 2 3\n",
    )
    .unwrap();
    p
}

#[test]
fn mtl_with_non_finite_or_out_of_range_values_is_refused_by_file_material_and_key() {
    let dir = tempfile::tempdir().unwrap();
    for (mtl, key) in [
        ("newmtl red\nKd nan nan nan\n", "`Kd`"),
        ("newmtl red\nKd 1 inf 0\n", "`Kd`"),
        ("newmtl red\nKd 1.5 0 0\n", "`Kd`"),
        ("newmtl red\nKd 1 0 0\nd -0.5\n", "`d`"),
        ("newmtl red\nKd 1 0 0\nNs nan\n", "`Ns`"),
    ] {
        let p = write_obj(dir.path(), mtl);
        let m = err(import_obj(&p, &ImportOptions::default()));
        assert_has(&m, &["paint.mtl", "`red`", key]);
    }
    // A line tobj panics on (too few numbers) names the .mtl, not a parser panic.
    let p = write_obj(dir.path(), "newmtl red\nKd 1 1\n");
    let m = err(import_obj(&p, &ImportOptions::default()));
    assert_has(&m, &["paint.mtl"]);
    // A valid MTL still imports with its colour.
    let p = write_obj(dir.path(), "newmtl red\nKd 1 0 0\nd 0.5\n");
    let a = import_obj(&p, &ImportOptions::default()).unwrap();
    assert_eq!(a.parts[0].base_color, [1.0, 0.0, 0.0, 0.5]);
}

/// A one-triangle glTF with the buffer embedded; `edit` changes the JSON before it is written.
fn write_gltf(dir: &Path, name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    let b64 = base64(&bin);
    let mut json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "tri", "mesh": 0}],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}}]}],
        "buffers": [{"uri": format!("data:application/octet-stream;base64,{b64}"), "byteLength": bin.len()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}
        ]
    });
    edit(&mut json);
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(&json).unwrap()).unwrap();
    p
}

fn base64(data: &[u8]) -> String {
    const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[test]
fn gltf_position_accessor_out_of_range_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_gltf(dir.path(), "bad_accessor.gltf", |j| {
        j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 99.into();
    });
    let m = err(import_gltf(&p, &ImportOptions::default()));
    assert_has(&m, &["bad_accessor.gltf", "POSITION", "accessor 99 does not exist"]);
    assert!(!m.contains("malformed file"), "caught as a panic: {m}");

    let p = write_gltf(dir.path(), "huge_count.gltf", |j| {
        j["accessors"][0]["count"] = 4_000_000_000u64.into();
        j["accessors"][0].as_object_mut().unwrap().remove("bufferView");
    });
    let m = err(import_gltf(&p, &ImportOptions::default()));
    assert_has(&m, &["huge_count.gltf", "accessors[0].count"]);
}

#[test]
fn gltf_percent_escaped_uris_decode_on_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let material = |uri: &'static str| {
        move |j: &mut serde_json::Value| {
            j["images"] = serde_json::json!([{"uri": uri}]);
            j["textures"] = serde_json::json!([{"source": 0}]);
            j["materials"] = serde_json::json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
            j["meshes"][0]["primitives"][0]["material"] = 0.into();
        }
    };
    // An invalid escape next to multi-byte UTF-8 stays literal: the file is looked up by its name.
    let p = write_gltf(dir.path(), "esc.gltf", material("%aé.png"));
    let m = err(import_gltf(&p, &ImportOptions::default()));
    assert_has(&m, &["%aé.png", "cannot read"]);
    // Escapes that decode to invalid UTF-8 name the glTF and the URI.
    let p = write_gltf(dir.path(), "utf8.gltf", material("%C3%28.png"));
    let m = err(import_gltf(&p, &ImportOptions::default()));
    assert_has(&m, &["utf8.gltf", "%C3%28.png", "UTF-8"]);
    // Valid escapes still find the file.
    std::fs::write(dir.path().join("a b.png"), b"not a png").unwrap();
    let p = write_gltf(dir.path(), "space.gltf", material("a%20b.png"));
    let m = err(import_gltf(&p, &ImportOptions::default()));
    assert_has(&m, &["a b.png", "does not decode"]);
}

#[test]
fn non_finite_vertex_data_after_transforms_names_the_file_and_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_gltf(dir.path(), "overflow.gltf", |j| {
        j["nodes"][0]["scale"] = serde_json::json!([1e30, 1e30, 1e30]);
        j["nodes"][0]["translation"] = serde_json::json!([0.0, 0.0, 0.0]);
        j["meshes"][0]["name"] = "hull".into();
    });
    // Positions of 1 × 1e30 still fit f32; make them overflow.
    let mut j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1e10, 0.0, 0.0, 0.0, 1e10, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    j["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{}", base64(&bin)).into();
    j["accessors"][0]["max"] = serde_json::json!([1e10, 1e10, 0]);
    std::fs::write(&p, serde_json::to_string(&j).unwrap()).unwrap();
    let m = err(import_scene(&p, &ImportOptions::default()));
    assert_has(&m, &["overflow.gltf", "hull", "non-finite"]);

    // A base colour out of range or beyond f32 is refused by material.
    let p = write_gltf(dir.path(), "colour.gltf", |j| {
        j["materials"] =
            serde_json::json!([{"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [1e39, 0, 0, 1]}}]);
        j["meshes"][0]["primitives"][0]["material"] = 0.into();
    });
    let m = err(import_scene(&p, &ImportOptions::default()));
    assert_has(&m, &["colour.gltf", "`paint`", "baseColorFactor"]);
}

fn config_error(text: &str) -> (String, Duration) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("mine.toml");
    std::fs::write(&p, text).unwrap();
    let start = Instant::now();
    let r = SceneConfig::from_file(&p).and_then(|c| svdist_scenes::generate(&c, 0).map(|_| ()));
    let m = err(r);
    assert!(m.contains("mine.toml"), "does not name the file: {m}");
    (m, start.elapsed())
}

#[test]
fn scene_configs_bound_counts_and_sizes_quickly_naming_the_key() {
    for (text, key) in [
        ("kind = \"street\"\n[street]\nlength = 1e9\n", "street.length"),
        ("[parking_lot]\npedestrians = 100000000\n", "parking_lot.pedestrians"),
        (
            "kind = \"street\"\n[street]\npedestrians = 100000000\n",
            "street.pedestrians",
        ),
        ("[parking_lot]\nbays_per_row = 4000000000\n", "parking_lot.bays_per_row"),
        (
            "kind = \"street\"\n[street]\ndash_length = 1e-6\ndash_gap = 1e-6\n",
            "street",
        ),
        ("kind = \"street\"\nduration = 1e9\n", "duration"),
        ("[parking_lot]\naisles = 100\nbays_per_row = 1000\n", "instances"),
        ("[parking_lot]\ntrees = 1000\nsigns = 1000\n", "parking_lot.trees"),
    ] {
        let (m, took) = config_error(text);
        assert!(m.contains(key), "`{m}` does not name `{key}`");
        assert!(took < Duration::from_secs(2), "refusing `{text}` took {took:?}");
    }
}

#[test]
fn non_finite_floats_in_scene_configs_are_refused_by_key() {
    for (text, key) in [
        ("duration = nan\n", "duration"),
        ("[ego]\npaint = [nan, 0.5, 0.5]\n", "ego.paint"),
        ("[lighting]\nwarmth = [0.2, inf]\n", "lighting.warmth"),
        ("[parking_lot]\noccupancy = nan\n", "parking_lot.occupancy"),
        (
            "kind = \"street\"\n[street]\nbuilding_gap = [0.0, inf]\n",
            "street.building_gap",
        ),
        (
            "[assets]\nfiles = [{ path = \"car.obj\", class = \"vehicles\", yaw_deg = nan }]\n",
            "yaw_deg",
        ),
        (
            "[assets]\nfiles = [{ path = \"car.obj\", class = \"vehicles\", scale = inf }]\n",
            "scale",
        ),
    ] {
        let (m, _) = config_error(text);
        assert!(m.contains(key), "`{m}` does not name `{key}`");
    }
}

#[test]
fn toml_errors_name_the_key_path() {
    let (m, _) = config_error("[street]\nlength = \"long\"\n");
    assert_has(&m, &["line 2", "`street.length`"]);
    let (m, _) = config_error("[parking_lot]\npedestrianz = 3\n");
    assert_has(&m, &["`parking_lot.pedestrianz`", "unknown field"]);
}

#[test]
fn layered_configs_name_the_users_file_and_key_never_a_merged_line() {
    let overrides: toml::Table = toml::from_str("[parking_lot]\npedestrians = \"many\"\n").unwrap();
    let m = err(SceneConfig::from_layers(
        svdist_scenes::config::DEFAULT_PARKING_LOT_TOML,
        Path::new("<built-in parking-lot scene config>"),
        &overrides,
        Path::new("dataset.toml"),
        "scene.parking-lot",
    ));
    assert!(m.starts_with("dataset.toml:"), "{m}");
    assert_has(&m, &["`scene.parking-lot.parking_lot.pedestrians`"]);
    assert!(!m.contains("line"), "{m}");

    let overrides: toml::Table = toml::from_str("[street]\nlength = 1e9\n").unwrap();
    let m = err(SceneConfig::from_layers(
        svdist_scenes::config::DEFAULT_STREET_TOML,
        Path::new("<built-in street scene config>"),
        &overrides,
        Path::new("dataset.toml"),
        "scene.street",
    ));
    assert!(m.starts_with("dataset.toml:"), "{m}");
    assert_has(&m, &["scene.street.street.length must be at most"]);

    // A problem in the base is named against the base, with its line.
    let overrides: toml::Table = toml::from_str("duration = 9.0\n").unwrap();
    let base = "kind = \"street\"\n[street]\nlength = 20.0\n";
    let m = err(SceneConfig::from_layers(
        base,
        Path::new("my_street.toml"),
        &overrides,
        Path::new("dataset.toml"),
        "scene.street",
    ));
    assert!(m.starts_with("my_street.toml:"), "{m}");
    assert_has(&m, &["line 3", "street.length"]);

    // Valid layers give the same config as the merged text always did.
    let overrides: toml::Table = toml::from_str("duration = 9.0\n[street]\npedestrians = 3\n").unwrap();
    let c = SceneConfig::from_layers(
        svdist_scenes::config::DEFAULT_STREET_TOML,
        Path::new("<built-in>"),
        &overrides,
        Path::new("dataset.toml"),
        "scene.street",
    )
    .unwrap();
    let mut expected = SceneConfig::default_for(SceneKind::Street);
    expected.duration = 9.0;
    expected.street.pedestrians = 3;
    expected.source = c.source.clone();
    assert_eq!(c, expected);
}

#[test]
fn default_configs_are_inside_the_bounds() {
    for kind in [SceneKind::ParkingLot, SceneKind::Street] {
        SceneConfig::default_for(kind).validate().unwrap();
    }
}
