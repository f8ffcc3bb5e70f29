//! Bad input gives an error that names the file and says what is wrong; never a panic.

use std::path::Path;

use svdist_scenes::{ImportOptions, Motion, Pose, SceneConfig, export_glb, import_gltf, import_obj, import_scene};

mod common;
use common::{err, one_box};

fn assert_names(m: &str, file: &Path, what: &str) {
    let f = file.file_name().unwrap().to_string_lossy();
    assert!(m.contains(f.as_ref()), "`{m}` does not name {f}");
    assert!(
        m.to_lowercase().contains(&what.to_lowercase()),
        "`{m}` does not say `{what}`"
    );
}

#[test]
fn missing_file_names_file() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["nothing.glb", "nothing.gltf", "nothing.obj", "nothing.toml"] {
        let p = dir.path().join(name);
        let m = match name {
            "nothing.obj" => err(import_obj(&p, &ImportOptions::default())),
            "nothing.toml" => err(SceneConfig::from_file(&p)),
            _ => err(import_gltf(&p, &ImportOptions::default())),
        };
        assert_names(&m, &p, "cannot read");
    }
}

#[test]
fn truncated_glb_names_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = one_box(Motion::Static(Pose::IDENTITY));
    let p = dir.path().join("cut.glb");
    export_glb(&scene, 0.0, &p).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    for keep in [bytes.len() / 2, 8, 20] {
        std::fs::write(&p, &bytes[..keep]).unwrap();
        let m = err(import_scene(&p, &ImportOptions::default()));
        assert_names(&m, &p, "truncated");
    }
}

#[test]
fn obj_index_out_of_range_names_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("broken.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let m = err(import_obj(&p, &ImportOptions::default()));
    assert_names(&m, &p, "out of bounds");
}

#[test]
fn undecodable_texture_names_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("junk.png"), b"this is not a png at all").unwrap();
    std::fs::write(dir.path().join("m.mtl"), "newmtl a\nKd 1 1 1\nmap_Kd junk.png\n").unwrap();
    let p = dir.path().join("tex.obj");
    std::fs::write(&p, "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n").unwrap();
    let m = err(import_obj(&p, &ImportOptions::default()));
    assert_names(&m, &dir.path().join("junk.png"), "does not decode");

    // The same through glTF.
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "images": [{"uri": "junk.png"}],
    });
    let g = dir.path().join("img.gltf");
    std::fs::write(&g, json.to_string()).unwrap();
    let m = err(import_gltf(&g, &ImportOptions::default()));
    assert_names(&m, &dir.path().join("junk.png"), "does not decode");
}

#[test]
fn unknown_class_in_mapping_names_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scene.toml");
    std::fs::write(
        &p,
        "[assets]\nfiles = [{ path = \"car.glb\", class = \"spaceship\" }]\n",
    )
    .unwrap();
    let m = err(SceneConfig::from_file(&p));
    assert_names(&m, &p, "unknown semantic class `spaceship`");

    std::fs::write(
        &p,
        "[assets]\npatterns = [{ pattern = \"*wheel*\", class = \"wheels\" }]\n",
    )
    .unwrap();
    let m = err(SceneConfig::from_file(&p));
    assert_names(&m, &p, "unknown semantic class `wheels`");

    // A class in a glTF node's extras.
    let g = dir.path().join("x.gltf");
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "ufo", "extras": {"class": "spaceship"}}],
    });
    std::fs::write(&g, json.to_string()).unwrap();
    let m = err(import_gltf(&g, &ImportOptions::default()));
    assert_names(&m, &g, "unknown semantic class `spaceship`");
}

#[test]
fn config_with_unknown_key_names_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("typo.toml");
    std::fs::write(&p, "kind = \"street\"\n[street]\nlenght = 120.0\n").unwrap();
    let m = err(SceneConfig::from_file(&p));
    assert_names(&m, &p, "unknown field `lenght`");
    std::fs::write(&p, "colour = 3\n").unwrap();
    let m = err(SceneConfig::from_file(&p));
    assert_names(&m, &p, "unknown field `colour`");
}
