//! Small OBJ+MTL and glTF files written by the tests import with the right counts, transforms
//! and colours; user assets from a config replace the built-in vehicles.

use std::path::Path;

use glam::{DVec3, Vec3};
use svdist_scenes::{ImportOptions, SceneConfig, SemanticClass, generate, import_gltf, import_obj};

fn write_png(path: &Path, w: u32, h: u32, rgba: &[u8]) {
    image::save_buffer(path, rgba, w, h, image::ExtendedColorType::Rgba8).unwrap();
}

fn options(patterns: &[(&str, SemanticClass)]) -> ImportOptions {
    ImportOptions {
        patterns: patterns.iter().map(|(p, c)| (p.to_string(), *c)).collect(),
        default_class: SemanticClass::Void,
        y_up: true,
    }
}

const OBJ: &str = "mtllib box.mtl
o crate_box
v -1 0 -1
v 1 0 -1
v 1 2 -1
v -1 2 -1
v -1 0 1
v 1 0 1
v 1 2 1
v -1 2 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
usemtl red
f 1/1 2/2 3/3 4/4
f 5/1 8/4 7/3 6/2
f 1/1 5/2 6/3 2/4
f 4/1 3/2 7/3 8/4
f 1/1 4/2 8/3 5/4
f 2/1 6/2 7/3 3/4
o flag
v 0 3 0
v 0 4 0
v 0 3 1
usemtl blue
f 9 10 11
";

const MTL: &str = "newmtl red
Kd 0.8 0.1 0.1
map_Kd stripes.png
newmtl blue
Kd 0.1 0.2 0.9
d 0.5
";

#[test]
fn obj_mtl_imports_with_counts_transforms_colours() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("box.obj"), OBJ).unwrap();
    std::fs::write(dir.path().join("box.mtl"), MTL).unwrap();
    write_png(&dir.path().join("stripes.png"), 2, 1, &[255, 0, 0, 255, 0, 0, 255, 255]);
    let asset = import_obj(
        &dir.path().join("box.obj"),
        &options(&[("crate*", SemanticClass::Vehicles)]),
    )
    .unwrap();
    assert_eq!(asset.parts.len(), 2);
    let (bx, flag) = (&asset.parts[0], &asset.parts[1]);
    assert_eq!(bx.name, "crate_box");
    assert_eq!(bx.mesh.triangle_count(), 12);
    assert_eq!(flag.mesh.triangle_count(), 1);
    assert_eq!(bx.class, SemanticClass::Vehicles);
    assert_eq!(flag.class, SemanticClass::Void);
    assert_eq!(bx.base_color, [0.8, 0.1, 0.1, 1.0]);
    assert_eq!(flag.base_color, [0.1, 0.2, 0.9, 0.5]);
    assert_eq!(flag.texture, None);
    let tex = &asset.textures[bx.texture.unwrap()];
    assert_eq!((tex.width, tex.height), (2, 1));
    assert_eq!(&tex.rgba8[..8], &[255, 0, 0, 255, 0, 0, 255, 255]);
    // y-up file axes → z up: OBJ (x, y, z) lands at svdist (z, x, y).
    let world: Vec<DVec3> = flag
        .mesh
        .positions
        .iter()
        .map(|p| flag.pose.transform_point(Vec3::from(*p).as_dvec3()))
        .collect();
    assert!(world.contains(&DVec3::new(0.0, 0.0, 4.0)), "{world:?}");
    assert!(world.contains(&DVec3::new(1.0, 0.0, 3.0)), "{world:?}");
    // Box: 2 m tall in OBJ y → 2 m in svdist z.
    let [lo, hi] = bx.mesh.bounds().unwrap();
    let (lo, hi) = (
        bx.pose.transform_point(lo.as_dvec3()),
        bx.pose.transform_point(hi.as_dvec3()),
    );
    assert!((lo.z.min(hi.z) - 0.0).abs() < 1e-9 && (lo.z.max(hi.z) - 2.0).abs() < 1e-9);
}

/// A glTF with external buffer and image: a parent node moved and classified by extras, a
/// rotated and scaled child inheriting the class, and a root node classified by name pattern.
fn write_gltf(dir: &Path) -> std::path::PathBuf {
    let positions: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let uvs: [[f32; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let indices: [u16; 3] = [0, 1, 2];
    let mut bin = Vec::new();
    for p in positions.iter().flatten() {
        bin.extend_from_slice(&p.to_le_bytes());
    }
    for p in uvs.iter().flatten() {
        bin.extend_from_slice(&p.to_le_bytes());
    }
    for i in indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    bin.extend_from_slice(&[0, 0]);
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    write_png(&dir.join("green.png"), 1, 1, &[0, 255, 0, 255]);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 2]}],
        "nodes": [
            {"name": "car", "translation": [1.0, 0.0, 0.0], "children": [1], "mesh": 0,
             "extras": {"class": "vehicles"}},
            {"name": "wheel", "rotation": [0.0, s, 0.0, s], "scale": [2.0, 2.0, 2.0], "mesh": 0},
            {"name": "sign_plate", "translation": [0.0, 3.0, 0.0], "mesh": 1}
        ],
        "meshes": [
            {"name": "tri", "primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]},
            {"name": "tri2", "primitives": [{"attributes": {"POSITION": 0}, "indices": 2, "material": 1}]}
        ],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1.0], "baseColorTexture": {"index": 0}}},
            {"pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.5, 0.25, 1.0]}}
        ],
        "textures": [{"source": 0}],
        "images": [{"uri": "green.png"}],
        "buffers": [{"uri": "tri.bin", "byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24},
            {"buffer": 0, "byteOffset": 60, "byteLength": 6}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}
        ]
    });
    let path = dir.join("asset.gltf");
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    path
}

fn world_points(part: &svdist_scenes::ImportedPart) -> Vec<DVec3> {
    part.mesh
        .positions
        .iter()
        .map(|p| part.pose.transform_point(Vec3::from(*p).as_dvec3()))
        .collect()
}

fn close(a: DVec3, b: DVec3) -> bool {
    (a - b).length() < 1e-6
}

#[test]
fn gltf_imports_with_counts_transforms_colours() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_gltf(dir.path());
    let asset = import_gltf(&path, &options(&[("sign*", SemanticClass::TrafficSign)])).unwrap();
    assert_eq!(asset.parts.len(), 3);
    let by = |n: &str| asset.parts.iter().find(|p| p.name == n).unwrap();
    let (car, wheel, sign) = (by("car"), by("wheel"), by("sign_plate"));
    for p in &asset.parts {
        assert_eq!(p.mesh.triangle_count(), 1);
    }
    assert_eq!(car.class, SemanticClass::Vehicles);
    assert_eq!(
        wheel.class,
        SemanticClass::Vehicles,
        "children inherit the extras class"
    );
    assert_eq!(sign.class, SemanticClass::TrafficSign);
    assert_eq!(car.base_color, [0.2, 0.4, 0.6, 1.0]);
    assert_eq!(sign.base_color, [1.0, 0.5, 0.25, 1.0]);
    assert_eq!(sign.texture, None);
    assert_eq!(asset.textures[car.texture.unwrap()].rgba8, vec![0, 255, 0, 255]);
    // glTF (x, y, z) → svdist (z, x, y). car: glTF vertex (1, 0, 0) + (1, 0, 0) = (2, 0, 0).
    let pc = world_points(car);
    assert!(close(pc[1], DVec3::new(0.0, 2.0, 0.0)), "{pc:?}");
    // wheel: rotated +90° about glTF y (x → −z), scaled 2, then the parent's translation:
    // glTF (1, 0, 0) → (0, 0, −2) → (1, 0, −2) → svdist (−2, 1, 0); glTF (0, 1, 0) → (1, 2, 0)
    // → svdist (0, 1, 2).
    let pw = world_points(wheel);
    assert!(close(pw[1], DVec3::new(-2.0, 1.0, 0.0)), "{pw:?}");
    assert!(close(pw[2], DVec3::new(0.0, 1.0, 2.0)), "{pw:?}");
    // sign: translated 3 up (glTF y) → svdist z = 3.
    let ps = world_points(sign);
    assert!(close(ps[2], DVec3::new(0.0, 0.0, 4.0)), "{ps:?}");
}

#[test]
fn user_assets_replace_builtin_vehicles() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("assets")).unwrap();
    std::fs::write(dir.path().join("assets/box.obj"), OBJ).unwrap();
    std::fs::write(dir.path().join("assets/box.mtl"), MTL).unwrap();
    write_png(
        &dir.path().join("assets/stripes.png"),
        2,
        1,
        &[255, 0, 0, 255, 0, 0, 255, 255],
    );
    let cfg = dir.path().join("scene.toml");
    std::fs::write(
        &cfg,
        "kind = \"street\"\n[assets]\nfolder = \"assets\"\nreplace_builtin = [\"vehicles\"]\n\
         files = [{ path = \"*.obj\", class = \"vehicles\", scale = 2.0 }]\n\
         patterns = [{ pattern = \"flag\", class = \"traffic_sign\" }]\n",
    )
    .unwrap();
    let config = SceneConfig::from_file(&cfg).unwrap();
    let scene = generate(&config, 1).unwrap();
    let user: Vec<_> = scene.instances.iter().filter(|i| i.name.contains("box.obj")).collect();
    assert!(!user.is_empty());
    assert!(user.iter().any(|i| i.class == SemanticClass::Vehicles));
    assert!(user.iter().any(|i| i.class == SemanticClass::TrafficSign));
    let builtin_vehicles = scene
        .instances
        .iter()
        .filter(|i| i.class == SemanticClass::Vehicles && !i.name.contains("box.obj"))
        .count();
    assert_eq!(builtin_vehicles, 0, "built-in vehicles were replaced");
    // Normalised: scaled ×2 and standing on the ground.
    let crate_part = user.iter().find(|i| i.class == SemanticClass::Vehicles).unwrap();
    let [lo, hi] = scene.meshes[crate_part.mesh].bounds().unwrap();
    assert!(lo.z.abs() < 1e-5 && (hi.z - 4.0).abs() < 1e-5, "{lo} {hi}");
}
