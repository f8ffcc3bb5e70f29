//! The glTF export's extras: every instance's node and its mesh carry the same `class`,
//! `class_id`, `instance_id` and `moving` (trimesh keeps only mesh extras, as
//! `Scene.geometry[name].metadata`), instances of the same geometry share its accessors, and
//! svdist's importer reads classes and instance ids back from either place.

use std::borrow::Cow;
use std::collections::HashMap;

use serde_json::Value;
use svdist_scenes::{Scene, SceneConfig, SceneKind, export_glb_bytes, generate, import_scene};

/// The default parking lot, with one more instance that reuses instance 0's mesh and material
/// (so that the export has geometry shared between instances).
fn scene() -> Scene {
    let mut scene = generate(&SceneConfig::default_for(SceneKind::ParkingLot), 3).unwrap();
    let mut twin = scene.instances[0].clone();
    twin.id = scene.instances.iter().map(|i| i.id).max().unwrap() + 1;
    twin.name = format!("{}_twin", twin.name);
    scene.instances.push(twin);
    scene.validate().unwrap();
    scene
}

fn glb_json(bytes: &[u8]) -> (Value, Vec<u8>) {
    let glb = gltf::binary::Glb::from_slice(bytes).unwrap();
    (
        serde_json::from_slice(&glb.json).unwrap(),
        glb.bin.map(|b| b.into_owned()).unwrap_or_default(),
    )
}

fn to_glb(json: &Value, bin: Vec<u8>) -> Vec<u8> {
    let mut text = serde_json::to_vec(json).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0,
        },
        json: Cow::Owned(text),
        bin: Some(Cow::Owned(bin)),
    };
    let mut out = Vec::new();
    glb.to_writer(&mut out).unwrap();
    out
}

#[test]
fn every_instance_mesh_carries_the_node_extras_and_geometry_is_shared() {
    let scene = scene();
    let (json, _) = glb_json(&export_glb_bytes(&scene, 1.0).unwrap());
    let nodes = json["nodes"].as_array().unwrap();
    let meshes = json["meshes"].as_array().unwrap();
    let by_id: HashMap<u64, _> = scene.instances.iter().map(|i| (u64::from(i.id), i)).collect();
    let mut users = vec![0usize; meshes.len()];
    let mut seen = 0;
    for node in nodes.iter().filter(|n| n.get("mesh").is_some()) {
        let m = node["mesh"].as_u64().unwrap() as usize;
        users[m] += 1;
        let mesh = &meshes[m];
        assert_eq!(mesh["extras"], node["extras"], "mesh {m} and its node");
        assert_eq!(mesh["name"], node["name"], "mesh {m} is named after its instance");
        let x = &mesh["extras"];
        let inst = by_id[&x["instance_id"].as_u64().unwrap()];
        assert_eq!(x["class"], inst.class.name());
        assert_eq!(x["class_id"], u64::from(inst.class.id()));
        assert_eq!(x["moving"], !inst.motion.is_static());
        assert_eq!(node["name"], inst.name.as_str());
        let ego = std::ptr::eq(inst, &scene.instances[scene.ego.body]);
        assert_eq!(x.get("ego_body").is_some(), ego, "ego_body only on the ego's body");
        seen += 1;
    }
    assert_eq!(seen, scene.instances.len());
    assert!(users.iter().all(|&u| u == 1), "every instance has a mesh of its own");
    assert_eq!(meshes.len(), scene.instances.len());
    // The twin's mesh reuses instance 0's accessors: no geometry is written twice.
    let prim = |name: &str| {
        let n = nodes.iter().find(|n| n["name"] == name).unwrap();
        meshes[n["mesh"].as_u64().unwrap() as usize]["primitives"][0].clone()
    };
    let first = &scene.instances[0].name;
    assert_eq!(prim(first), prim(&format!("{first}_twin")));
    let mut keys: Vec<_> = scene.instances.iter().map(|i| (i.mesh, i.material)).collect();
    keys.sort_unstable();
    keys.dedup();
    let positions: std::collections::HashSet<_> = meshes
        .iter()
        .map(|m| m["primitives"][0]["attributes"]["POSITION"].as_u64().unwrap())
        .collect();
    assert_eq!(
        positions.len(),
        keys.len(),
        "one POSITION accessor per (mesh, material)"
    );
}

fn assert_round_trip(scene: &Scene, bytes: &[u8], what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.glb");
    std::fs::write(&path, bytes).unwrap();
    let back = import_scene(&path, &Default::default()).unwrap();
    assert_eq!(back.instances.len(), scene.instances.len(), "{what}");
    for inst in &scene.instances {
        let b = back
            .instances
            .iter()
            .find(|b| b.name == inst.name)
            .unwrap_or_else(|| panic!("{what}: `{}` lost", inst.name));
        assert_eq!(b.id, inst.id, "{what}: instance id of `{}`", inst.name);
        assert_eq!(b.class, inst.class, "{what}: class of `{}`", inst.name);
    }
    assert_eq!(
        back.ego_body().map(|i| back.instances[i].id),
        Some(scene.instances[scene.ego.body].id),
        "{what}: the ego's body"
    );
}

#[test]
fn import_reads_classes_and_ids_from_node_or_mesh_extras() {
    let scene = scene();
    let bytes = export_glb_bytes(&scene, 0.0).unwrap();
    assert_round_trip(&scene, &bytes, "as exported");

    // Node extras dropped (as a trimesh round trip does): the mesh extras say the same.
    let (mut json, bin) = glb_json(&bytes);
    for node in json["nodes"].as_array_mut().unwrap() {
        if node.get("mesh").is_some() {
            node.as_object_mut().unwrap().remove("extras");
        }
    }
    assert_round_trip(&scene, &to_glb(&json, bin.clone()), "mesh extras only");

    // Mesh extras dropped: the node extras alone still do, as before.
    let (mut json, _) = glb_json(&bytes);
    for mesh in json["meshes"].as_array_mut().unwrap() {
        mesh.as_object_mut().unwrap().remove("extras");
    }
    assert_round_trip(&scene, &to_glb(&json, bin), "node extras only");
}

#[test]
fn a_mesh_shared_by_several_nodes_gives_its_class_but_no_instance_id() {
    let scene = scene();
    let (mut json, bin) = glb_json(&export_glb_bytes(&scene, 0.0).unwrap());
    // Two nodes on one mesh, neither with extras of its own.
    let nodes = json["nodes"].as_array_mut().unwrap();
    let shared = nodes[0]["mesh"].clone();
    let class = json["meshes"][shared.as_u64().unwrap() as usize]["extras"]["class"]
        .as_str()
        .unwrap()
        .to_owned();
    let nodes = json["nodes"].as_array_mut().unwrap();
    nodes[1]["mesh"] = shared;
    for n in &mut nodes[..2] {
        n.as_object_mut().unwrap().remove("extras");
    }
    let names = [nodes[0]["name"].clone(), nodes[1]["name"].clone()];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shared.glb");
    std::fs::write(&path, to_glb(&json, bin)).unwrap();
    let back = import_scene(&path, &Default::default()).expect("no instance id used twice");
    for name in names {
        let b = back
            .instances
            .iter()
            .find(|b| b.name == name.as_str().unwrap())
            .unwrap();
        assert_eq!(b.class.name(), class, "{name}");
        let original = scene
            .instances
            .iter()
            .find(|i| i.name == name.as_str().unwrap())
            .unwrap();
        assert_ne!(b.id, original.id, "{name}: a shared mesh names no instance");
    }
}
