//! Mutated glTF (.gltf text and .glb bytes), OBJ + MTL and scene config TOML (byte flips,
//! truncation, splicing, numbers replaced by NaN, infinity, huge or negative values): never a
//! panic, never a hang, and every accepted input is valid (the scene passes `validate()`, every
//! number is finite, colours are in range).

use std::path::Path;
use std::time::{Duration, Instant};

use glam::DVec3;
use proptest::prelude::*;
use svdist_camera::fixtures::fuzz::{apply, mutation};
use svdist_scenes::{
    ImportOptions, ImportedAsset, Mesh, Motion, Pose, Scene, SceneConfig, SceneKind, SemanticClass, Texture,
    export_glb_bytes, import_obj, import_scene,
};

const ODD_NUMBERS: [&str; 16] = [
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e308",
    "-1e308",
    "1e39",
    "1e9",
    "-5",
    "0",
    "1e-320",
    "null",
    "\"x\"",
    "4294967296",
    "100000000",
];

/// A small scene exported by svdist itself: two boxes, one moving, textured.
fn exported_glb() -> Vec<u8> {
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::cuboid(glam::Vec3::ONE),
        Texture::checker(4, 2, [255; 4], [0, 0, 0, 255]),
        [0.5, 0.6, 0.7, 1.0],
        SemanticClass::Vehicles,
        Motion::ConstantVelocity {
            start: Pose::IDENTITY,
            velocity: DVec3::new(3.0, 0.0, 0.0),
            yaw_rate: 0.1,
        },
        "car",
    );
    scene.add_object(
        Mesh::plane(4.0, 4.0),
        Texture::solid([90, 90, 90, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "road",
    );
    export_glb_bytes(&scene, 0.5).unwrap()
}

/// The .glb's JSON chunk as a .gltf text with the BIN chunk as a base64 data URI.
fn exported_gltf_text(glb: &[u8]) -> String {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut json: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin = &glb[20 + json_len + 8..];
    const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut b64 = String::new();
    for c in bin.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            b64.push(if k <= c.len() {
                T[(n >> (18 - 6 * k) & 63) as usize] as char
            } else {
                '='
            });
        }
    }
    json["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{b64}").into();
    serde_json::to_string_pretty(&json).unwrap()
}

fn check_scene(scene: &Scene) {
    scene.validate().expect("an accepted scene validates");
    for (i, inst) in scene.instances.iter().enumerate() {
        let p = scene.instance_pose(i, 0.0);
        assert!(
            p.rotation.is_finite() && p.translation.is_finite(),
            "instance `{}` pose",
            inst.name
        );
    }
    for m in &scene.materials {
        assert!(
            m.base_color.iter().all(|c| (0.0..=1.0).contains(c)),
            "base colour {:?}",
            m.base_color
        );
    }
    // What svdist accepted, it can export and read back.
    let bytes = export_glb_bytes(scene, 0.0).expect("an accepted scene exports");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("again.glb");
    std::fs::write(&p, bytes).unwrap();
    import_scene(&p, &ImportOptions::default()).expect("an exported scene imports");
}

fn check_asset(asset: &ImportedAsset) {
    for p in &asset.parts {
        p.mesh.validate().expect("accepted part mesh");
        assert!(
            p.base_color.iter().all(|c| (0.0..=1.0).contains(c)),
            "{:?}",
            p.base_color
        );
        assert!(p.pose.rotation.is_finite() && p.pose.translation.is_finite());
    }
    for t in &asset.textures {
        t.validate().expect("accepted texture");
    }
}

/// Runs `f` on its own, failing the property on a panic or when it takes too long.
fn guarded(f: impl FnOnce(), limit: Duration) -> Result<(), TestCaseError> {
    let start = Instant::now();
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    prop_assert!(r.is_ok(), "panicked");
    prop_assert!(start.elapsed() < limit, "took {:?}", start.elapsed());
    Ok(())
}

const OBJ: &str = "mtllib paint.mtl\no body\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl red\nf 1/1/1 2/2/1 3/3/1 4/4/1\no roof\nv 0 0 1\nv 1 0 1\nv 0 1 1\nusemtl blue\nf 5 6 7\n";
const MTL: &str =
    "newmtl red\nKa 0 0 0\nKd 0.8 0.1 0.1\nKs 0.5 0.5 0.5\nNs 10\nd 1.0\nnewmtl blue\nKd 0.1 0.2 0.9\nd 0.5\n";

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_gltf_never_panics_and_accepted_is_valid(
        mutations in prop::collection::vec(mutation(&ODD_NUMBERS), 1..4),
        binary in any::<bool>(),
    ) {
        let glb = exported_glb();
        let dir = tempfile::tempdir().unwrap();
        let (bytes, name) = if binary {
            (apply(&glb, &mutations), "m.glb")
        } else {
            (apply(exported_gltf_text(&glb).as_bytes(), &mutations), "m.gltf")
        };
        let p = dir.path().join(name);
        std::fs::write(&p, &bytes).unwrap();
        guarded(|| {
            if let Ok(scene) = import_scene(&p, &ImportOptions::default()) {
                check_scene(&scene);
            }
        }, Duration::from_secs(3))?;
    }

    #[test]
    fn mutated_obj_and_mtl_never_panic_and_accepted_is_valid(
        obj_mutations in prop::collection::vec(mutation(&ODD_NUMBERS), 0..3),
        mtl_mutations in prop::collection::vec(mutation(&ODD_NUMBERS), 0..3),
    ) {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("paint.mtl"), apply(MTL.as_bytes(), &mtl_mutations)).unwrap();
        let p = dir.path().join("car.obj");
        std::fs::write(&p, apply(OBJ.as_bytes(), &obj_mutations)).unwrap();
        guarded(|| {
            if let Ok(asset) = import_obj(&p, &ImportOptions::default()) {
                check_asset(&asset);
            }
            if let Ok(scene) = import_scene(&p, &ImportOptions::default()) {
                check_scene(&scene);
            }
        }, Duration::from_secs(3))?;
    }

    #[test]
    fn mutated_scene_config_never_panics_and_accepted_is_valid(
        mutations in prop::collection::vec(mutation(&ODD_NUMBERS), 1..3),
        street in any::<bool>(),
    ) {
        let base = if street {
            svdist_scenes::config::DEFAULT_STREET_TOML
        } else {
            svdist_scenes::config::DEFAULT_PARKING_LOT_TOML
        };
        let text = String::from_utf8_lossy(&apply(base.as_bytes(), &mutations)).into_owned();
        guarded(|| {
            let Ok(config) = SceneConfig::from_toml_str(&text, Path::new("mutated.toml")) else {
                return;
            };
            config.validate().expect("an accepted config validates");
            // Generation of an accepted config finishes or is refused; big textures are slow to
            // bake, so only configs with the default texture sizes are generated here.
            if config.texture_size <= 256
                && config.ground_texture_size <= 512
                && let Ok(scene) = svdist_scenes::generate(&config, 1)
            {
                scene.validate().expect("a generated scene validates");
                for (i, _) in scene.instances.iter().enumerate() {
                    let p = scene.instance_pose(i, config.duration);
                    assert!(p.rotation.is_finite() && p.translation.is_finite());
                }
            }
        }, Duration::from_secs(8))?;
    }
}

#[test]
fn the_unmutated_inputs_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let glb = exported_glb();
    let p = dir.path().join("ok.glb");
    std::fs::write(&p, &glb).unwrap();
    check_scene(&import_scene(&p, &ImportOptions::default()).unwrap());
    let p = dir.path().join("ok.gltf");
    std::fs::write(&p, exported_gltf_text(&glb)).unwrap();
    check_scene(&import_scene(&p, &ImportOptions::default()).unwrap());
    std::fs::write(dir.path().join("paint.mtl"), MTL).unwrap();
    let p = dir.path().join("car.obj");
    std::fs::write(&p, OBJ).unwrap();
    check_asset(&import_obj(&p, &ImportOptions::default()).unwrap());
    for kind in [SceneKind::ParkingLot, SceneKind::Street] {
        SceneConfig::default_for(kind).validate().unwrap();
    }
}
