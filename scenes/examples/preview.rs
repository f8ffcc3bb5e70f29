//! CPU preview of a generated scene from five viewpoints around the ego (for eyeballing the
//! generators; the renderer is the real thing): `cargo run --release -p svdist-scenes --example
//! preview -- parking-lot|street|gallery SEED TIME OUT_DIR`. `gallery` shows the built-in assets.

use glam::{DVec3, Vec3};
use svdist_scenes::{SceneConfig, SceneKind, generate, material::srgb_to_linear};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = if args.get(1).map(String::as_str) == Some("street") {
        SceneKind::Street
    } else {
        SceneKind::ParkingLot
    };
    let seed = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let t: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let out = std::path::PathBuf::from(args.get(4).cloned().unwrap_or_else(|| "/tmp".into()));
    let scene = if args.get(1).map(String::as_str) == Some("gallery") {
        gallery()
    } else {
        generate(&SceneConfig::default_for(kind), seed).expect("generate")
    };
    let ego = scene.ego.trajectory.pose_at(t);
    let views = [
        // (name, eye in vehicle frame, forward in vehicle frame, up)
        (
            "front",
            DVec3::new(3.8, 0.0, 1.0),
            DVec3::new(1.0, 0.0, -0.15),
            DVec3::Z,
        ),
        ("left", DVec3::new(1.9, 1.1, 1.0), DVec3::new(0.0, 1.0, -0.35), DVec3::Z),
        (
            "rear",
            DVec3::new(-1.2, 0.0, 1.0),
            DVec3::new(-1.0, 0.0, -0.2),
            DVec3::Z,
        ),
        (
            "chase",
            DVec3::new(-9.0, 0.0, 5.0),
            DVec3::new(1.0, 0.0, -0.4),
            DVec3::Z,
        ),
        ("top", DVec3::new(8.0, 0.0, 45.0), DVec3::new(0.0, 0.0, -1.0), DVec3::X),
    ];
    let (w, h) = (480usize, 300usize);
    let sun = scene.lighting.sun_direction;
    for (name, eye_v, fwd_v, up) in views {
        let eye = ego.transform_point(eye_v);
        let fwd = ego.transform_vector(fwd_v).normalize();
        let up_w = if name == "top" { ego.transform_vector(up) } else { up };
        let right = fwd.cross(up_w).normalize();
        let upv = right.cross(fwd);
        let f = 0.9 * w as f64 / 2.0;
        let rows: Vec<Vec<u8>> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..4)
                .map(|part| {
                    let scene = &scene;
                    s.spawn(move || {
                        let mut buf = Vec::new();
                        for y in (part * h / 4)..((part + 1) * h / 4) {
                            for x in 0..w {
                                let dx = (x as f64 + 0.5 - w as f64 / 2.0) / f;
                                let dy = (y as f64 + 0.5 - h as f64 / 2.0) / f;
                                let dir = (fwd + right * dx - upv * dy).normalize();
                                let c = match scene.ray_cast(eye, dir, t) {
                                    None => scene.lighting.sky_color,
                                    Some(hit) => {
                                        let inst = &scene.instances[hit.instance];
                                        let mesh = &scene.meshes[inst.mesh];
                                        let tri = &mesh.indices[hit.triangle * 3..hit.triangle * 3 + 3];
                                        let [u, v] = hit.barycentric;
                                        let wts = [1.0 - u - v, u, v];
                                        let mut uv = [0.0f32; 2];
                                        let mut n = Vec3::ZERO;
                                        for k in 0..3 {
                                            let i = tri[k] as usize;
                                            uv[0] += mesh.uvs[i][0] * wts[k] as f32;
                                            uv[1] += mesh.uvs[i][1] * wts[k] as f32;
                                            n += Vec3::from(mesh.normals[i]) * wts[k] as f32;
                                        }
                                        let pose = scene.instance_pose(hit.instance, t);
                                        let nw = pose.transform_vector(n.as_dvec3()).normalize();
                                        let mat = &scene.materials[inst.material];
                                        let tex = &scene.textures[mat.texture];
                                        let texel = tex.sample_nearest(uv);
                                        let lam = nw.dot(sun).max(0.0) as f32;
                                        let mut out = [0.0f32; 3];
                                        for k in 0..3 {
                                            let albedo = srgb_to_linear(texel[k] as f32 / 255.0) * mat.base_color[k];
                                            out[k] = albedo
                                                * (scene.lighting.ambient[k] + scene.lighting.sun_color[k] * lam);
                                        }
                                        out
                                    }
                                };
                                for ck in c {
                                    let v = ck / (1.0 + ck);
                                    buf.push((svdist_scenes::material::linear_to_srgb(v) * 255.0) as u8);
                                }
                            }
                        }
                        buf
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let data: Vec<u8> = rows.concat();
        let path = out.join(format!("preview_{kind:?}_{name}.png"));
        image::save_buffer(&path, &data, w as u32, h as u32, image::ExtendedColorType::Rgb8).unwrap();
        println!("{}", path.display());
    }
}

fn gallery() -> svdist_scenes::Scene {
    use svdist_scenes::assets::*;
    use svdist_scenes::textures::{Pattern, bake};
    use svdist_scenes::{Material, Motion, Scene, SemanticClass, yaw_pose};
    let mut s = Scene::empty();
    let add = |s: &mut Scene, mesh: svdist_scenes::Mesh, p: Pattern, at: DVec3, yaw: f64| {
        let t = s.add_texture(bake(p, 256).as_ref().clone());
        let m = s.add_material(Material {
            base_color: [1.0; 4],
            texture: t,
        });
        let me = s.add_mesh(mesh);
        s.add_instance(SemanticClass::Void, me, m, Motion::Static(yaw_pose(yaw, at)), "g");
    };
    add(
        &mut s,
        ground_rect(glam::Vec2::splat(-30.0), glam::Vec2::splat(30.0), 0.0, 4.0),
        Pattern::Asphalt { variant: 0 },
        DVec3::ZERO,
        0.0,
    );
    let person_p = Pattern::PersonAtlas {
        skin: [230, 190, 160],
        top: [200, 30, 30],
        bottom: [30, 40, 90],
        hair: [60, 40, 20],
        stripes: true,
    };
    add(
        &mut s,
        person(1.8, PersonPose::Walking { phase: 1.2 }, false),
        person_p,
        DVec3::new(6.0, -3.0, 0.0),
        2.6,
    );
    let (bm, mount) = bicycle(0.34, 1.05);
    add(
        &mut s,
        bm,
        Pattern::CycleAtlas { frame: [200, 30, 30] },
        DVec3::new(6.0, -1.0, 0.0),
        1.57,
    );
    add(
        &mut s,
        person(1.75, mount.pose(), true),
        person_p,
        DVec3::new(6.0, -1.0, 0.0),
        1.57,
    );
    let (mm, mount) = motorcycle(0.31, 1.4);
    add(
        &mut s,
        mm,
        Pattern::CycleAtlas { frame: [30, 30, 200] },
        DVec3::new(6.0, 1.5, 0.0),
        1.57,
    );
    add(
        &mut s,
        person(1.75, mount.pose(), true),
        person_p,
        DVec3::new(6.0, 1.5, 0.0),
        1.57,
    );
    add(
        &mut s,
        vehicle(&VehicleParams::new(4.5, 1.8, 1.45, VehicleStyle::Sedan)),
        Pattern::VehicleAtlas { paint: [180, 20, 20] },
        DVec3::new(9.0, 5.0, 0.0),
        0.5,
    );
    add(
        &mut s,
        sign_plate(SignKind::SpeedLimit).translated(glam::Vec3::new(0.0, 0.0, 2.0)),
        Pattern::SignAtlas,
        DVec3::new(5.0, 4.0, 0.0),
        std::f64::consts::PI,
    );
    add(
        &mut s,
        sign_post(1.9),
        Pattern::SignAtlas,
        DVec3::new(5.0, 4.0, 0.0),
        std::f64::consts::PI,
    );
    add(
        &mut s,
        sign_plate(SignKind::Warning).translated(glam::Vec3::new(0.0, 0.0, 2.0)),
        Pattern::SignAtlas,
        DVec3::new(5.0, 5.5, 0.0),
        std::f64::consts::PI,
    );
    add(
        &mut s,
        sign_plate(SignKind::Stop).translated(glam::Vec3::new(0.0, 0.0, 2.0)),
        Pattern::SignAtlas,
        DVec3::new(5.0, 7.0, 0.0),
        std::f64::consts::PI,
    );
    add(
        &mut s,
        tree(6.0, 3, glam::Vec2::ZERO),
        Pattern::TreeAtlas { variant: 0 },
        DVec3::new(14.0, -4.0, 0.0),
        0.0,
    );
    add(
        &mut s,
        ego_body(3.7, 1.02, 1.8, 1.47, 2.7, 0.32),
        Pattern::VehicleAtlas { paint: [140, 145, 150] },
        DVec3::new(0.0, 0.0, 0.0),
        0.0,
    );
    s
}
