//! Properties of the default generated scenes: determinism, class coverage, moving actors, the
//! ego's speed, and the glTF export → import round trip.

use std::sync::OnceLock;

use svdist_scenes::{Scene, SceneConfig, SceneKind, SemanticClass, export_glb, generate, import_scene};

const SEED: u64 = 7;

fn default_scene(kind: SceneKind) -> &'static Scene {
    static PARKING: OnceLock<Scene> = OnceLock::new();
    static STREET: OnceLock<Scene> = OnceLock::new();
    let cell = match kind {
        SceneKind::ParkingLot => &PARKING,
        SceneKind::Street => &STREET,
    };
    cell.get_or_init(|| generate(&SceneConfig::default_for(kind), SEED).expect("default scene"))
}

const KINDS: [SceneKind; 2] = [SceneKind::ParkingLot, SceneKind::Street];

#[test]
fn same_seed_same_hash_other_seed_other_hash() {
    for kind in KINDS {
        let config = SceneConfig::default_for(kind);
        let a = default_scene(kind);
        let b = generate(&config, SEED).unwrap();
        assert_eq!(a.content_hash(), b.content_hash(), "{kind:?}: same seed, other hash");
        assert!(*a == b, "{kind:?}: same seed, other scene");
        let c = generate(&config, SEED + 1).unwrap();
        assert_ne!(a.content_hash(), c.content_hash(), "{kind:?}: other seed, same hash");
    }
}

#[test]
fn every_class_in_both_default_configs() {
    for kind in KINDS {
        let scene = default_scene(kind);
        for class in SemanticClass::ALL {
            assert!(
                scene.instances.iter().any(|i| i.class == class),
                "{kind:?}: no instance of class {class}"
            );
        }
        // Renderable on a CPU rasteriser: within the triangle and texture budgets.
        assert!(
            scene.triangle_count() < 300_000,
            "{kind:?}: {} triangles",
            scene.triangle_count()
        );
        assert!(
            scene.texture_bytes() < 64 << 20,
            "{kind:?}: {} texture bytes",
            scene.texture_bytes()
        );
        scene.validate().unwrap();
    }
}

#[test]
fn moving_actors_in_both_default_configs() {
    for kind in KINDS {
        let scene = default_scene(kind);
        let body = scene.ego_body().expect("ego body");
        for class in [
            SemanticClass::Vehicles,
            SemanticClass::Person,
            SemanticClass::Rider,
            SemanticClass::Bicycle,
            SemanticClass::Motorcycle,
        ] {
            let moved = scene.instances.iter().enumerate().any(|(i, inst)| {
                i != body
                    && inst.class == class
                    && !inst.motion.is_static()
                    && (scene.instance_pose(i, 1.0).translation - scene.instance_pose(i, 0.0).translation).length()
                        > 0.5
            });
            assert!(moved, "{kind:?}: no moving {class}");
        }
    }
}

#[test]
fn ego_speed_matches_config_and_body_follows_ego() {
    for kind in KINDS {
        let config = SceneConfig::default_for(kind);
        let scene = default_scene(kind);
        let traj = &scene.ego.trajectory;
        let (start, cruise) = match kind {
            SceneKind::ParkingLot => (config.parking_lot.ego_speed, config.parking_lot.ego_speed),
            SceneKind::Street => (config.street.ego_start_speed, config.street.ego_speed),
        };
        assert!((traj.speed_at(0.0) - start).abs() < 1e-9, "{kind:?}: start speed");
        let top = (0..=200)
            .map(|k| traj.speed_at(k as f64 * config.duration / 200.0))
            .fold(0.0, f64::max);
        assert!(
            (top - cruise).abs() < 1e-9,
            "{kind:?}: top speed {top}, config {cruise}"
        );
        // The pose moves at the profile's speed, and the body instance moves with the ego.
        let dt = 1e-4;
        for k in 0..20 {
            let t = k as f64 * config.duration / 20.0 + 0.013;
            let d = (traj.pose_at(t + dt).translation - traj.pose_at(t - dt).translation).length();
            let v = traj.speed_at(t);
            assert!(
                (d / (2.0 * dt) - v).abs() < 1e-3,
                "{kind:?} t={t}: {} vs {v}",
                d / (2.0 * dt)
            );
            let body = scene.instance_pose(scene.ego.body, t);
            let ego = traj.pose_at(t);
            assert!((body.translation - ego.translation).length() < 1e-12);
            assert!(body.rotation.angle_between(ego.rotation) < 1e-12);
        }
        if kind == SceneKind::ParkingLot {
            assert_eq!(traj.speed_at(config.duration), 0.0, "the ego ends parked");
        }
    }
}

#[test]
fn export_import_round_trip_keeps_instances_triangles_bounds_classes_ids() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.glb");
    let scene = default_scene(SceneKind::ParkingLot);
    let t = 2.5;
    export_glb(scene, t, &path).unwrap();
    let back = import_scene(&path, &Default::default()).unwrap();
    assert_eq!(back.instances.len(), scene.instances.len());
    assert_eq!(back.triangle_count(), scene.triangle_count());
    assert_eq!(
        back.ego_body().map(|i| back.instances[i].id),
        Some(scene.instances[scene.ego.body].id)
    );
    for (i, inst) in scene.instances.iter().enumerate() {
        let j = back
            .instances
            .iter()
            .position(|b| b.id == inst.id)
            .unwrap_or_else(|| panic!("instance id {} lost", inst.id));
        let b = &back.instances[j];
        assert_eq!(b.class, inst.class, "class of {}", inst.name);
        assert_eq!(b.name, inst.name);
        let (m0, m1) = (&scene.meshes[inst.mesh], &back.meshes[b.mesh]);
        assert_eq!(m0.triangle_count(), m1.triangle_count());
        let (l0, l1) = (m0.bounds().unwrap(), m1.bounds().unwrap());
        for k in 0..2 {
            assert!(
                (l0[k] - l1[k]).abs().max_element() < 1e-6,
                "local bounds of {}",
                inst.name
            );
        }
        // World bounds: glTF stores node transforms as f32, so the tolerance is 1e-6 relative
        // to the coordinate (f32 resolves 6e-8 of it).
        let (w0, w1) = (
            scene.instance_bounds_at(i, t).unwrap(),
            back.instance_bounds_at(j, 0.0).unwrap(),
        );
        for k in 0..2 {
            let tol = 1e-6 * w0[k].abs().max_element().max(1.0);
            assert!(
                (w0[k] - w1[k]).abs().max_element() < tol,
                "world bounds of {}",
                inst.name
            );
        }
        // Textures are stored losslessly.
        let (t0, t1) = (
            &scene.textures[scene.materials[inst.material].texture],
            &back.textures[back.materials[b.material].texture],
        );
        assert!(t0 == t1, "texture of {}", inst.name);
        assert_eq!(
            scene.materials[inst.material].base_color,
            back.materials[b.material].base_color
        );
    }
}
