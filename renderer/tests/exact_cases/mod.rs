//! Exact ground truth: every number here is checked against an analytic answer or a CPU f64 ray
//! cast of the same scene, never against the renderer's own earlier output. The cases take the
//! backends to render with, so that `exact.rs` runs them on the adapter a user gets and
//! `exact_gl.rs` on OpenGL.

use glam::{DQuat, DVec2, DVec3, Vec3};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use std::f64::consts::PI;
use svdist_camera::*;
use svdist_renderer::*;
use svdist_scenes::{Mesh, Motion, Scene, SemanticClass, Texture};

/// Calls `$runner!` with the name of every case, so that no test binary misses one.
macro_rules! every_case {
    ($runner:ident) => {
        $runner!(
            inside_a_polyhedron_every_pixel_matches_the_cpu_ray_cast,
            ground_plane_is_seen_at_h_over_cos_for_every_model_and_pitch,
            boxes_have_the_class_and_instance_of_a_cpu_ray_cast,
            unshaded_texture_shows_its_value_at_the_exact_hit_uv,
            anti_aliasing_blends_only_across_edges,
            sub_texel_poles_and_lane_marks_are_not_missed,
            filtered_texture_matches_64_supersamples,
            a_view_shows_nothing_of_the_views_before_it,
        );
    };
}

/// `None`: the adapter `Renderer::new` picks; else only these backends.
pub type Backends = Option<svdist_renderer::Backends>;

fn renderer(backends: Backends, samples: u32) -> Renderer {
    let settings = RenderSettings {
        color_samples: samples,
        ..Default::default()
    };
    match backends {
        None => Renderer::new(settings),
        Some(b) => Renderer::on(b, settings),
    }
    .expect("an adapter that passes the start-up self-check (lavapipe on CPU machines)")
}

/// Every model ([`svdist_camera::fixtures::every_model`]), at a small size so that the CPU
/// reference stays quick.
fn lenses(width: u32, height: u32) -> Vec<(&'static str, Camera)> {
    svdist_camera::fixtures::every_model(width, height)
}

/// A camera looking along world `forward` (tilted), at `position`.
fn pose_looking(position: DVec3, yaw: f64, pitch_down: f64, roll: f64) -> Pose {
    let rotation = Orientation::Angles {
        yaw_deg: yaw.to_degrees(),
        pitch_down_deg: pitch_down.to_degrees(),
        roll_deg: roll.to_degrees(),
    }
    .rotation();
    Pose::new(rotation, position)
}

fn render_one(r: &mut Renderer, gpu_scene: &GpuScene, scene: &Scene, camera: &Camera, pose: Pose) -> Frame {
    let view = View {
        lens: camera,
        camera_to_world: pose,
    };
    r.render_one(gpu_scene, scene, 0.0, view).unwrap()
}

fn world_ray(camera: &Camera, pose: &Pose, u: u32, v: u32) -> Option<DVec3> {
    camera
        .unproject(DVec2::new(u as f64, v as f64))
        .map(|r| pose.transform_vector(r))
}

pub fn inside_a_polyhedron_every_pixel_matches_the_cpu_ray_cast(backends: Backends) {
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::uv_sphere(5.0, 48, 24, true),
        Texture::solid([200, 180, 160, 255]),
        [1.0; 4],
        SemanticClass::Void,
        Motion::Static(Pose::IDENTITY),
        "sphere",
    );
    let mut r = renderer(backends, 1);
    let gpu_scene = r.upload(&scene).unwrap();
    // A five-face lens and a six-face one (θ_max beyond the back face's 125.26°).
    let wide = Camera::new(Stereographic {
        fx: 40.0,
        fy: 40.0,
        cx: 159.5,
        cy: 120.5,
        width: 320,
        height: 242,
    })
    .unwrap();
    assert_eq!(face_count(&wide), 6);
    let five = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(320, 242)
        .unwrap();
    assert_eq!(face_count(&five), 5);
    for (name, camera) in [("woodscape", five), ("stereographic 6 faces", wide)] {
        let pose = pose_looking(DVec3::new(0.7, -0.4, 0.3), 0.4, 0.3, 0.1);
        let frame = &render_one(&mut r, &gpu_scene, &scene, &camera, pose);
        let (mut checked, mut worst) = (0, 0.0f64);
        for v in 0..frame.height {
            for u in 0..frame.width {
                let i = frame.index(u, v);
                let Some(d) = world_ray(&camera, &pose, u, v) else {
                    assert!(!frame.valid[i], "{name}: pixel ({u}, {v}) beyond θ_max is valid");
                    continue;
                };
                assert!(
                    frame.valid[i],
                    "{name}: pixel ({u}, {v}) inside θ_max and inside a closed sphere is invalid"
                );
                let cpu = scene
                    .ray_cast(pose.translation, d, 0.0)
                    .expect("the CPU misses the sphere")
                    .distance;
                let rel = (frame.distance[i] as f64 - cpu).abs() / cpu;
                worst = worst.max(rel);
                checked += 1;
            }
        }
        assert!(worst <= 1e-5, "{name}: worst relative distance error {worst:e}");
        assert!(checked > 50_000, "{name}: only {checked} pixels checked");
    }
}

pub fn ground_plane_is_seen_at_h_over_cos_for_every_model_and_pitch(backends: Backends) {
    let mut scene = Scene::empty();
    // 400 m square in 10 m tiles: no single triangle's f32 corners are far from the camera.
    scene.add_object(
        Mesh::plane_subdivided(400.0, 400.0, 40, 40),
        Texture::solid([128, 128, 128, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "ground",
    );
    let mut r = renderer(backends, 1);
    let gpu_scene = r.upload(&scene).unwrap();
    let h = 1.37;
    for (name, camera) in lenses(256, 194) {
        for pitch_deg in [0.0f64, 23.0, 60.0, 90.0] {
            let pose = pose_looking(DVec3::new(3.3, -1.2, h), 0.7, pitch_deg.to_radians(), 0.05);
            let frame = &render_one(&mut r, &gpu_scene, &scene, &camera, pose);
            let mut errors = Vec::new();
            for v in 0..frame.height {
                for u in 0..frame.width {
                    let i = frame.index(u, v);
                    let Some(d) = world_ray(&camera, &pose, u, v) else {
                        assert!(!frame.valid[i], "{name}: pixel beyond θ_max is valid");
                        continue;
                    };
                    let expected = h / -d.z;
                    // Only rays that land well inside the plane: elsewhere the answer is sky.
                    if d.z < 0.0 && expected * (d.x.hypot(d.y)) < 150.0 {
                        assert!(
                            frame.valid[i],
                            "{name} pitch {pitch_deg}: ground pixel ({u}, {v}) invalid"
                        );
                        errors.push((frame.distance[i] as f64 - expected).abs() / expected);
                        assert_eq!(frame.class[i], SemanticClass::Road.id());
                    } else if d.z >= 0.0 {
                        assert!(
                            !frame.valid[i],
                            "{name} pitch {pitch_deg}: sky pixel ({u}, {v}) is valid"
                        );
                        assert_eq!((frame.distance[i], frame.class[i], frame.instance[i]), (0.0, 0, 0));
                    }
                }
            }
            assert!(
                errors.len() > 1000,
                "{name} pitch {pitch_deg}: only {} ground pixels",
                errors.len()
            );
            errors.sort_by(f64::total_cmp);
            let (median, max) = (errors[errors.len() / 2], errors[errors.len() - 1]);
            assert!(
                median <= 1e-5 && max <= 1e-4,
                "{name} pitch {pitch_deg}: median {median:e}, max {max:e}"
            );
        }
    }
}

pub fn boxes_have_the_class_and_instance_of_a_cpu_ray_cast(backends: Backends) {
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::plane(60.0, 60.0),
        Texture::solid([90, 90, 90, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "road",
    );
    let boxes = [
        (
            SemanticClass::Vehicles,
            Vec3::new(4.2, 1.8, 1.5),
            DVec3::new(5.0, 0.5, 0.75),
            0.3,
        ),
        (
            SemanticClass::Person,
            Vec3::new(0.5, 0.5, 1.8),
            DVec3::new(3.0, -2.0, 0.9),
            0.0,
        ),
        (
            SemanticClass::TrafficSign,
            Vec3::new(0.1, 0.8, 0.8),
            DVec3::new(6.0, -5.0, 2.0),
            1.0,
        ),
        (
            SemanticClass::Curb,
            Vec3::new(20.0, 0.3, 0.15),
            DVec3::new(2.0, 3.0, 0.075),
            0.0,
        ),
        (
            SemanticClass::Bicycle,
            Vec3::new(1.8, 0.5, 1.1),
            DVec3::new(8.0, 2.5, 0.55),
            -0.5,
        ),
    ];
    let mut ids = Vec::new();
    for (class, size, at, yaw) in boxes {
        let i = scene.add_object(
            Mesh::cuboid(size),
            Texture::solid([200, 40, 40, 255]),
            [1.0; 4],
            class,
            Motion::Static(Pose::new(DQuat::from_rotation_z(yaw), at)),
            class.name(),
        );
        ids.push(scene.instances[i].id);
    }
    let mut r = renderer(backends, 1);
    let gpu_scene = r.upload(&scene).unwrap();
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(320, 242)
        .unwrap();
    let pose = pose_looking(DVec3::new(0.0, 0.0, 1.0), 0.1, 0.35, 0.0);
    let frame = &render_one(&mut r, &gpu_scene, &scene, &camera, pose);
    let (mut total, mut wrong) = (0usize, 0usize);
    let mut seen = std::collections::BTreeSet::new();
    for v in 0..frame.height {
        for u in 0..frame.width {
            let i = frame.index(u, v);
            let Some(d) = world_ray(&camera, &pose, u, v) else {
                continue;
            };
            total += 1;
            let cpu = scene
                .ray_cast(pose.translation, d, 0.0)
                .map(|h| (scene.instances[h.instance].class.id(), scene.instances[h.instance].id));
            let gpu = frame.valid[i].then_some((frame.class[i], frame.instance[i]));
            if cpu != gpu {
                wrong += 1;
            }
            if let Some((_, id)) = gpu {
                seen.insert(id);
            }
        }
    }
    // Measured 0 of 77 440 (2 before the edge layer and the neighbour walks).
    assert!(wrong <= 2, "{wrong} of {total} pixels disagree with the CPU ray cast");
    for id in ids {
        assert!(seen.contains(&id), "box {id} not seen at all; seen {seen:?}");
    }
}

/// Linear-light bilinear sample with repeat wrap, texel centres at (i + 0.5)/W: the renderer's
/// documented texture filter, in f64.
fn bilinear(tex: &Texture, uv: DVec2) -> [f64; 3] {
    let decode = |c: u8| {
        let c = c as f64 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let (w, h) = (tex.width as i64, tex.height as i64);
    let texel = |x: i64, y: i64| {
        let (x, y) = (x.rem_euclid(w), y.rem_euclid(h));
        let p = &tex.rgba8[4 * (y * w + x) as usize..];
        [decode(p[0]), decode(p[1]), decode(p[2])]
    };
    let (x, y) = (uv.x * w as f64 - 0.5, uv.y * h as f64 - 0.5);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (i, j) = (x0 as i64, y0 as i64);
    let (a, b, c, d) = (texel(i, j), texel(i + 1, j), texel(i, j + 1), texel(i + 1, j + 1));
    std::array::from_fn(|k| (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy)
}

fn encode(c: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    255.0
        * if c <= 0.0031308 {
            c * 12.92
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        }
}

/// A texture of uniform random sRGB texels, opaque.
fn noise_texture(seed: u64, width: u32, height: u32) -> Texture {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Texture {
        width,
        height,
        rgba8: (0..width * height * 4)
            .map(|i| if i % 4 == 3 { 255 } else { (rng.next_u32() & 0xff) as u8 })
            .collect(),
    }
}

/// An unshaded scene of one static, textured road plane.
fn textured_plane(plane: &Mesh, texture: &Texture) -> Scene {
    let mut scene = unshaded();
    scene.add_object(
        plane.clone(),
        texture.clone(),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "plane",
    );
    scene
}

/// An empty scene lit by ambient light alone, so that a pixel shows its texture's value.
fn unshaded() -> Scene {
    let mut scene = Scene::empty();
    scene.lighting.ambient = [1.0; 3];
    scene.lighting.sun_color = [0.0; 3];
    scene
}

pub fn unshaded_texture_shows_its_value_at_the_exact_hit_uv(backends: Backends) {
    let texture = noise_texture(5, 16, 12);
    let plane = Mesh::plane(8.0, 6.0);
    let scene = textured_plane(&plane, &texture);
    let mut r = renderer(backends, 1);
    let gpu_scene = r.upload(&scene).unwrap();
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(256, 194)
        .unwrap();
    let pose = pose_looking(DVec3::new(0.2, 0.1, 2.5), 0.0, PI / 2.0, 0.0);
    let frame = &render_one(&mut r, &gpu_scene, &scene, &camera, pose);
    let (mut checked, mut worst) = (0, 0.0f64);
    for v in 0..frame.height {
        for u in 0..frame.width {
            let Some(d) = world_ray(&camera, &pose, u, v) else {
                continue;
            };
            let Some(hit) = scene.ray_cast(pose.translation, d, 0.0) else {
                continue;
            };
            let tri = &plane.indices[3 * hit.triangle..3 * hit.triangle + 3];
            let [b1, b2] = hit.barycentric;
            let uv = [(1.0 - b1 - b2), b1, b2]
                .iter()
                .zip(tri)
                .fold(DVec2::ZERO, |acc, (w, &k)| {
                    acc + DVec2::from(plane.uvs[k as usize].map(f64::from)) * *w
                });
            let expected = bilinear(&texture, uv);
            let i = frame.index(u, v);
            for (got, want) in frame.rgb[3 * i..3 * i + 3].iter().zip(expected) {
                worst = worst.max((*got as f64 - encode(want)).abs());
            }
            checked += 1;
        }
    }
    assert!(checked > 10_000, "{checked}");
    // Within one 8-bit step (the GPU rounds once, the reference not at all).
    assert!(worst <= 1.0, "worst colour difference {worst} of 255");
}

pub fn anti_aliasing_blends_only_across_edges(backends: Backends) {
    let mut scene = unshaded();
    scene.lighting.sky_color = [0.0, 0.0, 1.0];
    scene.add_object(
        Mesh::plane(3.0, 2.0),
        Texture::solid([255, 0, 0, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "red",
    );
    let mut r = renderer(backends, 4);
    let gpu_scene = r.upload(&scene).unwrap();
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(256, 194)
        .unwrap();
    let pose = pose_looking(DVec3::new(0.0, 0.0, 2.0), 0.0, PI / 2.0, 0.0);
    let frame = &render_one(&mut r, &gpu_scene, &scene, &camera, pose);
    let (mut interior, mut blended) = (0, 0);
    for v in 1..frame.height - 1 {
        for u in 1..frame.width - 1 {
            let around: Vec<bool> = (0..9)
                .map(|k| frame.valid[frame.index(u + k % 3 - 1, v + k / 3 - 1)])
                .collect();
            let rgb = &frame.rgb[3 * frame.index(u, v)..][..3];
            if around.iter().all(|&x| x) {
                assert_eq!(rgb, [255, 0, 0], "interior pixel ({u}, {v}) is not the plane's colour");
                interior += 1;
            } else if around.iter().any(|&x| x) && around.iter().any(|&x| !x) && rgb[0] > 0 && rgb[2] > 0 {
                blended += 1;
            }
        }
    }
    assert!(
        interior > 1000 && blended > 20,
        "interior {interior}, blended edge pixels {blended}"
    );
}

/// Geometry thinner than a cube texel: poles of 1–6 cm at 4–25 m and lane marks 1–4 cm above the
/// road, along and across the view. The cube's texel centres miss most of them, so only the
/// raster of their edges and corners (visibility.wgsl) puts them among a pixel's candidates. A
/// pixel must give the CPU ray cast's instance, except where the pixel-centre ray passes within
/// 10⁻⁵ rad of a boundary (f32 against f64 may then legitimately differ): there a ray turned by
/// that angle must give the renderer's answer.
pub fn sub_texel_poles_and_lane_marks_are_not_missed(backends: Backends) {
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::plane_subdivided(120.0, 120.0, 12, 12),
        Texture::solid([90, 90, 90, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "road",
    );
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut unit = move || (rng.next_u32() as f64) / (u32::MAX as f64);
    for k in 0..40 {
        let (range, bearing) = (4.0 + 21.0 * unit(), -1.4 + 2.8 * unit());
        let width = (0.01 + 0.05 * unit()) as f32;
        scene.add_object(
            Mesh::cuboid(Vec3::new(width, width, 3.0)),
            Texture::solid([200, 200, 200, 255]),
            [1.0; 4],
            SemanticClass::TrafficSign,
            Motion::Static(Pose::new(
                DQuat::from_rotation_z(unit() * PI),
                DVec3::new(range * bearing.cos(), range * bearing.sin(), 1.5),
            )),
            format!("pole {k}"),
        );
    }
    for k in 0..16 {
        let (range, bearing) = (3.0 + 20.0 * unit(), -1.2 + 2.4 * unit());
        let along = k % 2 == 0;
        let (sx, sy) = if along { (6.0, 0.12) } else { (0.12, 6.0) };
        scene.add_object(
            Mesh::plane(sx, sy),
            Texture::solid([240, 240, 240, 255]),
            [1.0; 4],
            SemanticClass::Lanemarks,
            Motion::Static(Pose::new(
                DQuat::from_rotation_z(bearing),
                // Distinct heights, so that where two cross the nearer one is well defined.
                DVec3::new(range * bearing.cos(), range * bearing.sin(), 0.01 + 0.002 * k as f64),
            )),
            format!("lane mark {k}"),
        );
    }
    let mut r = renderer(backends, 1);
    let gpu_scene = r.upload(&scene).unwrap();
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(640, 484)
        .unwrap();
    let pose = pose_looking(DVec3::new(0.0, 0.0, 1.0), 0.0, 0.3, 0.0);
    let frame = &render_one(&mut r, &gpu_scene, &scene, &camera, pose);
    let id_of = |d: DVec3| {
        scene
            .ray_cast(pose.translation, d, 0.0)
            .map_or(0, |h| scene.instances[h.instance].id)
    };
    let (mut thin, mut wrong, mut near_edge) = (0usize, Vec::new(), 0usize);
    for v in 0..frame.height {
        for u in 0..frame.width {
            let Some(d) = world_ray(&camera, &pose, u, v) else {
                continue;
            };
            let i = frame.index(u, v);
            let (cpu, gpu) = (id_of(d), if frame.valid[i] { frame.instance[i] } else { 0 });
            thin += usize::from(cpu > 1);
            if cpu == gpu {
                continue;
            }
            let side = d.any_orthonormal_vector();
            let turned = (0..8).any(|k| {
                let a = k as f64 * PI / 4.0;
                let offset = DQuat::from_axis_angle(d, a) * side * 1e-5;
                id_of((d + offset).normalize()) == gpu
            });
            if turned {
                near_edge += 1;
            } else {
                wrong.push((u, v, cpu, gpu));
            }
        }
    }
    assert!(thin > 2000, "only {thin} pixels see a pole or a lane mark");
    // Measured: 1 pixel, where pole 3 shows between two nearer poles (8 and 24) that are within
    // a texel of it, so that their edges take every texel of its neighbourhood in the edge layer:
    // one id per texel and layer is the limit. Before the edge layer and the neighbour walks, 90.
    assert!(
        wrong.len() <= 2,
        "{} pixels (of {thin} on thin geometry; {near_edge} within 1e-5 rad of an edge) disagree \
         with the CPU ray cast, (u, v, cpu id, gpu id): {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(12)]
    );
}

/// Texture filtering against a 64-sample reference: a ground plane with a 7.8 cm noise texture,
/// seen from 1.5 m by a fisheye, so that footprints go from a fraction of a texel under the car
/// to metres at the horizon. The reference averages 8×8 exact sub-pixel rays per pixel (CPU, f64,
/// bilinear in linear light). The renderer's pixel must be much nearer that average than a point
/// sample at the pixel centre is (what the colour of a pixel without filtering is), where the
/// whole pixel sees the plane.
pub fn filtered_texture_matches_64_supersamples(backends: Backends) {
    let texture = noise_texture(9, 64, 64);
    let mut plane = Mesh::plane(40.0, 40.0);
    for uv in &mut plane.uvs {
        *uv = uv.map(|x| x * 8.0);
    }
    let scene = textured_plane(&plane, &texture);
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(256, 194)
        .unwrap();
    let pose = pose_looking(DVec3::new(0.3, -0.2, 1.5), 0.0, 0.35, 0.0);
    let mut r = renderer(backends, 4);
    let gpu_scene = r.upload(&scene).unwrap();
    let frame = &render_one(&mut r, &gpu_scene, &scene, &camera, pose);
    // Where a ray meets the plane z = 0 (inside its 40 m square), its uv.
    let uv_at = |d: DVec3| -> Option<DVec2> {
        let o = pose.translation;
        if d.z >= 0.0 {
            return None;
        }
        let p = o + d * (-o.z / d.z);
        (p.x.abs() < 20.0 && p.y.abs() < 20.0).then(|| DVec2::new(p.x / 40.0 + 0.5, 0.5 - p.y / 40.0) * 8.0)
    };
    let (mut n, mut err_filtered, mut err_point) = (0usize, 0.0f64, 0.0f64);
    for v in 0..frame.height {
        for u in 0..frame.width {
            let mut sum = [0.0f64; 3];
            let mut all = true;
            for k in 0..64 {
                let offset = DVec2::new((k % 8) as f64 + 0.5, (k / 8) as f64 + 0.5) / 8.0 - 0.5;
                let Some(uv) = camera
                    .unproject(DVec2::new(u as f64, v as f64) + offset)
                    .and_then(|r| uv_at(pose.transform_vector(r)))
                else {
                    all = false;
                    break;
                };
                let c = bilinear(&texture, uv);
                for i in 0..3 {
                    sum[i] += c[i] / 64.0;
                }
            }
            let Some(centre) = world_ray(&camera, &pose, u, v).and_then(uv_at) else {
                continue;
            };
            if !all {
                continue;
            }
            let point = bilinear(&texture, centre);
            let got = &frame.rgb[3 * frame.index(u, v)..][..3];
            for i in 0..3 {
                let want = encode(sum[i]);
                err_filtered += (got[i] as f64 - want).abs();
                err_point += (encode(point[i]) - want).abs();
            }
            n += 3;
        }
    }
    let (filtered, point) = (err_filtered / n as f64, err_point / n as f64);
    eprintln!(
        "mean |error| against 64 samples over {} px: filtered {filtered:.2}, point sample {point:.2} (of 255)",
        n / 3
    );
    assert!(n / 3 > 10_000, "{} pixels see only the plane", n / 3);
    assert!(filtered < 0.5 * point, "filtered {filtered}, point sample {point}");
    assert!(filtered < 5.0, "filtered {filtered} of 255 from the 64-sample mean");
}

/// The visibility targets are not cleared between views (their ids carry the view's epoch), so a
/// view must not see an earlier view's ids where it draws nothing. A closed sphere seen through a
/// wide lens fills every texel of five faces. Then a ground plane, which leaves the upper half
/// empty, is seen through a narrow lens, which draws only the front face, for 254 views: the
/// next view has the sphere's epoch again, after a new round of epochs began, which clears the
/// targets. Last, the ground through the wide lens, which reads the side faces that the narrow
/// lens never drew. Every ground view matches the CPU ray cast, and is the same image, colour
/// included, as the ground drawn first by a new renderer.
pub fn a_view_shows_nothing_of_the_views_before_it(backends: Backends) {
    let object = |mesh: Mesh, texture: Texture, name: &str| {
        let mut scene = Scene::empty();
        scene.add_object(
            mesh,
            texture,
            [1.0; 4],
            SemanticClass::Road,
            Motion::Static(Pose::IDENTITY),
            name,
        );
        scene
    };
    let sphere = object(Mesh::uv_sphere(5.0, 48, 24, true), Texture::solid([128; 4]), "sphere");
    // 40 m in 5 m tiles: few triangles for the CPU ray cast, none with corners far away. Textured,
    // so that a pixel that took a stale edge id for a second surface, and so jittered colour rays
    // instead of one filtered sample, has another colour.
    let ground = object(
        Mesh::plane_subdivided(40.0, 40.0, 8, 8),
        noise_texture(3, 64, 64),
        "ground",
    );
    let wide = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(64, 48)
        .unwrap();
    // About 22° across: only the front face.
    let narrow = Camera::new(Pinhole {
        fx: 160.0,
        fy: 160.0,
        cx: 31.5,
        cy: 23.5,
        width: 64,
        height: 48,
    })
    .unwrap();
    let pose = pose_looking(DVec3::new(0.3, -0.2, 1.37), 0.4, 0.1, 0.0);
    let first = |camera: &Camera| {
        let mut fresh = renderer(backends, 4);
        let gpu = fresh.upload(&ground).unwrap();
        render_one(&mut fresh, &gpu, &ground, camera, pose)
    };
    let (first_wide, first_narrow) = (first(&wide), first(&narrow));
    let mut r = renderer(backends, 4);
    let (gpu_sphere, gpu_ground) = (r.upload(&sphere).unwrap(), r.upload(&ground).unwrap());
    // The narrow lens has the larger faces: drawn first, so that the targets are not made anew
    // (and so cleared) later on.
    render_one(&mut r, &gpu_ground, &ground, &narrow, pose);
    let full = render_one(&mut r, &gpu_sphere, &sphere, &wide, pose);
    assert!(
        full.valid.iter().filter(|&&v| v).count() > 2000,
        "the sphere is missing"
    );
    for round in 0..254 {
        let frame = render_one(&mut r, &gpu_ground, &ground, &narrow, pose);
        check_ground_view(
            &frame,
            &first_narrow,
            &ground,
            &narrow,
            &pose,
            &format!("narrow view {round}"),
        );
    }
    let frame = render_one(&mut r, &gpu_ground, &ground, &wide, pose);
    check_ground_view(&frame, &first_wide, &ground, &wide, &pose, "the last, wide view");
}

/// A view of the ground plane against the CPU ray cast, and against the same view drawn first
/// by a new renderer.
fn check_ground_view(frame: &Frame, first: &Frame, ground: &Scene, camera: &Camera, pose: &Pose, what: &str) {
    let (mut sky, mut hits) = (0, 0);
    for v in 0..frame.height {
        for u in 0..frame.width {
            let i = frame.index(u, v);
            let Some(d) = world_ray(camera, pose, u, v) else {
                continue;
            };
            match ground.ray_cast(pose.translation, d, 0.0) {
                None => {
                    assert!(!frame.valid[i], "{what}: sky pixel ({u}, {v}) is valid");
                    sky += 1;
                }
                Some(hit) => {
                    assert!(frame.valid[i], "{what}: ground pixel ({u}, {v}) is invalid");
                    let rel = (frame.distance[i] as f64 - hit.distance).abs() / hit.distance;
                    assert!(rel <= 1e-4, "{what}: pixel ({u}, {v}) off by {rel:e}");
                    hits += 1;
                }
            }
        }
    }
    assert!(sky > 300 && hits > 300, "{what}: {sky} sky and {hits} ground pixels");
    let same = (&frame.rgb, &frame.distance, &frame.instance) == (&first.rgb, &first.distance, &first.instance);
    assert!(same, "{what} differs from a new renderer's");
}
