//! Motion ground truth (`svdist_datasets::flow`) against analytic answers: a camera moving past a
//! plane (the plane point moved by the known motion and projected), a box moving at a known
//! velocity and yaw rate in front of a wall (CPU f64 ray casts for the hits and for what is
//! occluded), and a generated dataset whose forward and backward flows, scene flow and optical
//! flow must agree with each other, byte-identical across shards and beside the files that a
//! dataset without flow has.

mod common;

use std::f64::consts::FRAC_PI_2;
use std::path::Path;
use std::sync::{Mutex, MutexGuard};

use glam::{DQuat, DVec2, DVec3, Vec3};
use svdist_camera::*;
use svdist_datasets::flow::{self, Depth, OpticalFlow, PointMotion, Rays};
use svdist_datasets::layout::FileKind;
use svdist_datasets::*;
use svdist_renderer::*;
use svdist_scenes::{Mesh, Motion, Scene, SemanticClass, Texture};

use common::*;

/// One test renders at a time: a software adapter shared by several renderers at once under a
/// loaded machine is not what these tests are about.
static GPU: Mutex<()> = Mutex::new(());

fn gpu_lock() -> MutexGuard<'static, ()> {
    GPU.lock().unwrap_or_else(|e| e.into_inner())
}

fn renderer() -> Renderer {
    Renderer::new(RenderSettings {
        color_samples: 1,
        ..Default::default()
    })
    .expect("a Vulkan adapter (lavapipe on CPU machines)")
}

fn lenses() -> Vec<(&'static str, Camera)> {
    let (w, h) = (320, 242);
    let kb = KannalaBrandt {
        fx: 330.0 * 0.25,
        fy: 331.0 * 0.25,
        cx: 159.7,
        cy: 121.2,
        k1: 0.02,
        k2: -0.004,
        k3: 0.0006,
        k4: -0.00005,
        width: w,
        height: h,
    };
    vec![
        (
            "radial_poly",
            Camera::new(RadialPoly::WOODSCAPE_FRONT.resized(w, h)).unwrap(),
        ),
        ("kannala_brandt", Camera::new(kb).unwrap()),
    ]
}

fn pose_looking(position: DVec3, yaw_deg: f64, pitch_down_deg: f64, roll_deg: f64) -> Pose {
    let rotation = Orientation::Angles {
        yaw_deg,
        pitch_down_deg,
        roll_deg,
    }
    .rotation();
    Pose::new(rotation, position)
}

fn render(r: &mut Renderer, gpu: &GpuScene, scene: &Scene, camera: &Camera, pose: Pose, t: f64) -> Frame {
    let view = View {
        lens: camera,
        camera_to_world: pose,
    };
    r.render_one(gpu, scene, t, view).unwrap()
}

fn pixel(i: usize, w: u32) -> DVec2 {
    DVec2::new((i % w as usize) as f64, (i / w as usize) as f64)
}

fn flow_at(f: &OpticalFlow, i: usize) -> DVec2 {
    DVec2::new(f.flow[i][0] as f64, f.flow[i][1] as f64)
}

/// (a) Pure ego motion past a ground plane, and ego motion with a turn: every pixel's flow is
/// the projection of its plane point moved by the camera's known motion, to 10⁻³ px, and every
/// pixel whose point stays in view (nearer than 30 m, off the image border) is valid.
#[test]
fn a_camera_moving_past_a_plane_has_the_analytic_flow() {
    let _gpu = gpu_lock();
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::plane_subdivided(400.0, 400.0, 40, 40),
        Texture::solid([128, 128, 128, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "ground",
    );
    let mut r = renderer();
    let gpu = r.upload(&scene).unwrap();
    let h = 1.3;
    let c = DVec3::new(0.3, -0.4, h);
    let from = pose_looking(c, 24.0, 35.0, 2.0);
    let cases = [
        ("translation", Pose::new(from.rotation, c + DVec3::new(0.9, 0.3, 0.0))),
        (
            "translation and turn",
            pose_looking(c + DVec3::new(0.7, 0.4, 0.02), 27.0, 37.0, 1.5),
        ),
    ];
    for (lens, camera) in lenses() {
        let rays = Rays::new(&camera);
        let at_t = render(&mut r, &gpu, &scene, &camera, from, 0.0);
        for (case, to) in cases {
            let at_t2 = render(&mut r, &gpu, &scene, &camera, to, 0.1);
            let motion = PointMotion::new(&scene, from, to, 0.0, 0.1);
            let (optical, scene_flow) =
                flow::compute(&camera, &rays, Depth::from(&at_t), Depth::from(&at_t2), &motion).unwrap();
            let (w, _) = camera.size();
            let (mut checked, mut must_be_valid, mut largest) = (0, 0, 0f64);
            for i in 0..optical.flow.len() {
                let p = pixel(i, w);
                // The analytic answer: the ray's plane point, seen from the moved camera.
                let d = camera.unproject(p).map(|ray| from.transform_vector(ray));
                let Some(d) = d.filter(|d| d.z < 0.0) else {
                    assert!(
                        !optical.valid[i],
                        "{lens}, {case}: pixel {p} sees no plane but has a flow"
                    );
                    continue;
                };
                let x_world = c + d * (h / -d.z);
                if x_world.x.abs() > 190.0 || x_world.y.abs() > 190.0 {
                    continue;
                }
                let x2 = to.inverse().transform_point(x_world);
                let q = camera.project(x2).filter(|&q| camera.in_image(q));
                let Some(q) = q else {
                    assert!(
                        !optical.valid[i],
                        "{lens}, {case}: pixel {p} leaves the image but has a flow"
                    );
                    continue;
                };
                let (wf, hf) = (w as f64, camera.size().1 as f64);
                let inside = q.x > 1.0 && q.y > 1.0 && q.x < wf - 2.0 && q.y < hf - 2.0;
                if inside && x2.length() < 30.0 && at_t.valid[i] {
                    must_be_valid += 1;
                    assert!(
                        optical.valid[i],
                        "{lens}, {case}: pixel {p} → {q} stays in view but is invalid"
                    );
                }
                if optical.valid[i] {
                    let err = (flow_at(&optical, i) - (q - p)).length();
                    assert!(err <= 1e-3, "{lens}, {case}: pixel {p}: flow off by {err:e} px");
                    // The scene flow is the same motion in 3-D: X′ − X.
                    let x = from.inverse().transform_point(x_world);
                    let s = DVec3::from(scene_flow.flow[i].map(f64::from));
                    assert!(
                        (s - (x2 - x)).length() <= 1e-4 * x.length().max(1.0),
                        "{lens}, {case}: scene flow at {p}"
                    );
                    checked += 1;
                    largest = largest.max((q - p).length());
                }
            }
            assert!(
                checked > 20_000 && must_be_valid > 10_000,
                "{lens}, {case}: {checked} pixels checked"
            );
            assert!(
                largest > 20.0,
                "{lens}, {case}: the motion moves pixels by at most {largest} px"
            );
        }
    }
}

/// (b) One actor moving at a known velocity and yaw rate in front of a static wall, seen from a
/// standing camera: flow on the box equals the analytic one, the wall's is zero, and pixels
/// whose point is hidden at the other time (occluded forward, disoccluded backward) are
/// invalid; pixels whose point is seen at the other time are valid.
#[test]
fn a_moving_box_has_its_analytic_flow_and_hidden_points_are_invalid() {
    let _gpu = gpu_lock();
    let mut scene = Scene::empty();
    // A 40 m × 12 m wall at x = 12 facing the camera.
    scene.add_object(
        Mesh::plane(12.0, 40.0),
        Texture::solid([150, 140, 130, 255]),
        [1.0; 4],
        SemanticClass::Void,
        Motion::Static(Pose::new(
            DQuat::from_rotation_y(-FRAC_PI_2),
            DVec3::new(12.0, 0.0, 6.0),
        )),
        "wall",
    );
    let velocity = DVec3::new(0.3, 1.6, 0.0);
    let box_index = scene.add_object(
        Mesh::cuboid(Vec3::splat(1.2)),
        Texture::solid([200, 40, 40, 255]),
        [1.0; 4],
        SemanticClass::Vehicles,
        Motion::ConstantVelocity {
            start: Pose::new(DQuat::from_rotation_z(0.3), DVec3::new(5.0, -0.5, 1.5)),
            velocity,
            yaw_rate: 0.4,
        },
        "box",
    );
    let box_id = scene.instances[box_index].id;
    let mut r = renderer();
    let gpu = r.upload(&scene).unwrap();
    let pose = pose_looking(DVec3::new(0.0, 0.0, 1.5), 0.0, 0.0, 0.0);
    let (t0, t1) = (0.0, 0.5);
    for (lens, camera) in lenses() {
        let rays = Rays::new(&camera);
        let (w, _) = camera.size();
        let frames = [t0, t1].map(|t| render(&mut r, &gpu, &scene, &camera, pose, t));
        for (a, b, direction) in [(0, 1, "forward"), (1, 0, "backward")] {
            let (ta, tb) = ([t0, t1][a], [t0, t1][b]);
            let motion = PointMotion::new(&scene, pose, pose, ta, tb);
            let (optical, _) = flow::compute(
                &camera,
                &rays,
                Depth::from(&frames[a]),
                Depth::from(&frames[b]),
                &motion,
            )
            .unwrap();
            let (mut box_checked, mut wall_checked, mut hidden) = (0, 0, 0);
            let hit = |p: DVec2, t: f64| {
                let ray = pose.transform_vector(camera.unproject(p)?);
                scene.ray_cast(pose.translation, ray, t).map(|h| (h, ray))
            };
            for i in 0..optical.flow.len() {
                let p = pixel(i, w);
                let Some((here, ray)) = hit(p, ta) else { continue };
                if !frames[a].valid[i] || frames[a].instance[i] != scene.instances[here.instance].id {
                    continue;
                }
                // The point, carried by its instance's motion (the wall stands still).
                let x_world = pose.translation + ray * here.distance;
                let moved = scene.instance_pose(here.instance, tb) * scene.instance_pose(here.instance, ta).inverse();
                let x2_world = moved.transform_point(x_world);
                let x2 = pose.inverse().transform_point(x2_world);
                let Some(q) = camera.project(x2).filter(|&q| camera.in_image(q)) else {
                    assert!(
                        !optical.valid[i],
                        "{lens} {direction}: pixel {p} leaves the image but has a flow"
                    );
                    continue;
                };
                if optical.valid[i] {
                    let err = (flow_at(&optical, i) - (q - p)).length();
                    assert!(err <= 1e-3, "{lens} {direction}: pixel {p}: flow off by {err:e} px");
                    if here.instance == box_index {
                        box_checked += 1;
                    } else {
                        wall_checked += 1;
                        assert!(flow_at(&optical, i).length() < 1e-3, "{lens}: the wall moves at {p}");
                    }
                }
                // What the camera sees at tb towards the point and around its pixel.
                let towards = x2_world - pose.translation;
                let first = scene.ray_cast(pose.translation, towards.normalize(), tb);
                let around: Vec<Option<usize>> = (-1..=1)
                    .flat_map(|dy| (-1..=1).map(move |dx| DVec2::new(q.x.round() + dx as f64, q.y.round() + dy as f64)))
                    .map(|c| hit(c, tb).map(|(h, _)| h.instance))
                    .collect();
                let seen = first.is_some_and(|f| {
                    f.instance == here.instance && (f.distance - towards.length()).abs() < 1e-4 * towards.length()
                });
                let covered =
                    first.is_some_and(|f| f.instance != here.instance && f.distance < towards.length() - 0.05);
                if seen && around.iter().all(|&n| n == Some(here.instance)) {
                    assert!(
                        optical.valid[i],
                        "{lens} {direction}: pixel {p} → {q} is seen at {tb} but invalid"
                    );
                }
                if covered && around.iter().all(|&n| n.is_some_and(|n| n != here.instance)) {
                    assert!(
                        !optical.valid[i],
                        "{lens} {direction}: pixel {p} is hidden at {tb} but valid"
                    );
                    hidden += 1;
                }
            }
            assert!(
                box_checked > 300 && wall_checked > 5_000 && hidden > 100,
                "{lens} {direction}: {box_checked} box, {wall_checked} wall, {hidden} hidden pixels"
            );
            // The box's flow is that of its motion, not zero.
            let box_flow = (0..optical.flow.len())
                .filter(|&i| optical.valid[i] && frames[a].instance[i] == box_id)
                .map(|i| flow_at(&optical, i).length())
                .fold(0.0, f64::max);
            assert!(
                box_flow > 5.0,
                "{lens} {direction}: the box moves {box_flow} px at most"
            );
        }
    }
}

fn flow_config() -> GenerateConfig {
    GenerateConfig::from_toml_str(Preset::Tiny, "[outputs]\nflow = true\n", "flow.toml").unwrap()
}

fn generate_into(config: &GenerateConfig, root: &Path, shard: Shard) -> GenerateReport {
    let mut options = GenerateOptions::new(root);
    options.shard = shard;
    generate(config, &options).unwrap()
}

/// Bilinear sample of a flow at q where the four pixels around it are valid.
fn bilinear(f: &OpticalFlow, q: DVec2) -> Option<DVec2> {
    let (x0, y0) = (q.x.floor(), q.y.floor());
    let (fx, fy) = (q.x - x0, q.y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let mut sum = DVec2::ZERO;
    for (dx, dy, wt) in [
        (0, 0, (1.0 - fx) * (1.0 - fy)),
        (1, 0, fx * (1.0 - fy)),
        (0, 1, (1.0 - fx) * fy),
        (1, 1, fx * fy),
    ] {
        let (x, y) = (x0 + dx, y0 + dy);
        if x < 0 || y < 0 || x >= f.width as i64 || y >= f.height as i64 {
            return None;
        }
        let i = (y * f.width as i64 + x) as usize;
        if !f.valid[i] {
            return None;
        }
        sum += flow_at(f, i) * wt;
    }
    Some(sum)
}

/// (c) A generated tiny dataset with `[outputs] flow = true`: inspect passes; the files are the
/// same bytes when rendered in two shards, and every file a dataset without flow has is the
/// same bytes in it; forward flow of t and backward flow of t + 1 undo each other; the forward
/// optical flow is the projection of the point moved by the scene flow; a damaged flow file is
/// reported by inspect and rewritten by generate.
#[test]
fn a_generated_dataset_has_consistent_motion_files() {
    let gpu = gpu_lock();
    let config = flow_config();
    let one = scratch("flow-one");
    let report = generate_into(&config, one.path(), Shard::default());
    assert_eq!((report.frames, report.rendered), (9, 9));
    let inspected = validate(one.path());
    assert!(inspected.is_ok(), "inspect finds problems: {:#?}", inspected.problems);

    // Shards: the same bytes.
    let two = scratch("flow-two");
    for index in 0..2 {
        generate_into(&config, two.path(), Shard { index, count: 2 });
    }
    assert_same_files(one.path(), two.path());

    // Beside a dataset without flow: the same files, the flow files added.
    let plain = tiny();
    drop(gpu);
    let (with, without) = (files(one.path()), files(plain));
    for (name, bytes) in &without {
        if name != Path::new("manifest.json") {
            assert!(with.get(name) == Some(bytes), "{} differs with flow on", name.display());
        }
    }
    let added: Vec<_> = with.keys().filter(|n| !without.contains_key(*n)).collect();
    assert_eq!(added.len(), 9 * 4 * 3, "three motion files per image");
    assert!(
        added
            .iter()
            .all(|n| n.starts_with("optical_flow") || n.starts_with("scene_flow"))
    );
    let manifest = std::str::from_utf8(&without[Path::new("manifest.json")]).unwrap();
    assert!(
        !manifest.contains("outputs"),
        "a dataset without flow does not name the key"
    );

    let ds = Dataset::open(one.path()).unwrap();
    assert!(
        Dataset::open(plain)
            .unwrap()
            .load_flow(&ds.entries()[0])
            .unwrap()
            .is_none()
    );
    let mut cycle = Vec::new();
    let (mut forward_valid, mut returned) = (0usize, 0usize);
    for entry in ds.entries() {
        let sample = ds
            .load(
                entry,
                &LoadOptions {
                    neighbours: false,
                    semantics: false,
                    ..Default::default()
                },
            )
            .unwrap();
        let motion = ds.load_flow(entry).unwrap().expect("the dataset has flow");
        let camera = sample.calibration.camera;
        let distance = sample.distance.unwrap();
        let w = camera.size().0;
        let forward = &motion.forward;
        for (name, f) in [("forward", forward), ("backward", &motion.backward)] {
            assert!(
                f.valid_count() > 1000,
                "{}: {name} flow has {} valid pixels",
                entry.name,
                f.valid_count()
            );
            assert!(
                (0..f.valid.len()).all(|i| !f.valid[i] || distance.valid[i]),
                "{}: {name}",
                entry.name
            );
        }
        for i in 0..forward.valid.len() {
            let s = motion.scene_flow.flow[i];
            if !distance.valid[i] {
                assert_eq!(s, [0.0; 3]);
                continue;
            }
            if !forward.valid[i] {
                continue;
            }
            // Optical flow from scene flow: project(X + s) − p, to KITTI's 1/128 px.
            let p = pixel(i, w);
            let x = camera.unproject(p).unwrap() * distance.distance[i] as f64;
            let q = camera.project(x + DVec3::from(s.map(f64::from))).unwrap();
            let err = (q - p - flow_at(forward, i)).length();
            assert!(
                err <= 0.5f64.hypot(0.5) / 64.0 + 1e-3,
                "{}: pixel {p}: {err} px",
                entry.name
            );
        }
        // Forward then backward comes back.
        let Some(next) = entry.next else { continue };
        let next_entry = ds
            .entries()
            .iter()
            .find(|e| e.frame == next && e.camera == entry.camera)
            .unwrap();
        let back = ds.load_flow(next_entry).unwrap().unwrap().backward;
        for i in 0..forward.valid.len() {
            if !forward.valid[i] {
                continue;
            }
            forward_valid += 1;
            let p = pixel(i, w);
            let q = p + flow_at(forward, i);
            if let Some(b) = bilinear(&back, q) {
                returned += 1;
                cycle.push((q + b - p).length());
            }
        }
    }
    cycle.sort_by(f64::total_cmp);
    let (median, p99) = (cycle[cycle.len() / 2], cycle[cycle.len() * 99 / 100]);
    eprintln!(
        "forward-backward: {} of {forward_valid} pixels return; error median {median:.4} px, 99th percentile {p99:.4} px",
        cycle.len()
    );
    assert!(
        returned as f64 > 0.93 * forward_valid as f64,
        "{returned} of {forward_valid} return"
    );
    assert!(median < 0.01 && p99 < 0.05, "median {median}, 99th percentile {p99}");

    // A damaged flow file: inspect names it, generate rewrites it.
    let damaged = one.path().join(FileKind::FlowForward.folder()).join("00004_MVL.png");
    let good = std::fs::read(&damaged).unwrap();
    std::fs::write(&damaged, &good[..good.len() / 2]).unwrap();
    let inspected = validate(one.path());
    assert!(
        inspected.problems.iter().any(|p| p.contains("00004_MVL.png")),
        "{:#?}",
        inspected.problems
    );
    let _gpu = gpu_lock();
    let report = generate_into(&config, one.path(), Shard::default());
    assert_eq!(report.rendered, 1);
    assert_same_files(one.path(), two.path());
}
