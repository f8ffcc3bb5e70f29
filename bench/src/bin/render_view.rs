//! One view of the default scene rendered by svdist, with everything another renderer needs to
//! render the same view: the scene at time t as .glb (the scene crate's glTF export), the lens,
//! the camera → world pose, svdist's distance / instance / RGB images and its time per frame.
//! `bench/blender/compare.py` runs it and renders the same view in Blender Cycles.
//!
//! Run: `cargo run --release -p svdist-bench --bin render_view -- --size 640x483 --out-dir bench/results/view`.
//!
//! Written to `--out-dir`: `scene.glb`, `distance.f32` (row-major little-endian f32 metres, 0
//! where invalid), `distance.exr` (the dataset format), `instance.u16` (row-major little-endian),
//! `instance.png` (16-bit), `valid.u8` (0/1), `rgb.png` and `view.json` (pose, intrinsics,
//! timings, check points for the coordinate conversions).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Parser;
use glam::DVec2;
use serde_json::{Value, json};
use svdist_camera::{Camera, CameraName, Intrinsics, Mounts, RadialPoly, Spread, sample_lens_sets};
use svdist_datasets::codec::{encode_distance_exr, encode_gray16_png, encode_rgb_png};
use svdist_renderer::{Frame, RenderSettings, Renderer, Timings, View};
use svdist_scenes::{SceneConfig, export_glb, generate};

#[derive(Parser)]
struct Args {
    /// Image size, WxH (the lens is resized to it).
    #[arg(long, default_value = "640x483")]
    size: String,
    /// Lens: `front` (WoodScape's published front camera) or `set:N` (randomised lens set N of
    /// the default WoodScape spread around it, drawn from `--seed`).
    #[arg(long, default_value = "front")]
    lens: String,
    /// Seed of the scene generator (and of the lens sets).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Time in seconds along the ego trajectory.
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    time: f64,
    /// Frames timed (after one warm-up frame) per colour-sample setting.
    #[arg(long, default_value_t = 10)]
    frames: usize,
    /// Colour rays per pixel to time, comma-separated; the images come from the first.
    #[arg(long, value_delimiter = ',', default_values_t = [4u32, 1, 16])]
    samples: Vec<u32>,
    /// Output folder.
    #[arg(long, default_value = "bench/results/view")]
    out_dir: PathBuf,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn median_ms(mut v: Vec<Duration>) -> f64 {
    v.sort();
    ms(v[v.len() / 2])
}

fn lens(args: &Args, width: u32, height: u32) -> Result<Camera> {
    let nominal = RadialPoly::WOODSCAPE_FRONT;
    let camera = match args.lens.as_str() {
        "front" => Camera::new(nominal)?,
        other => {
            let n: usize = other
                .strip_prefix("set:")
                .and_then(|n| n.parse().ok())
                .with_context(|| format!("--lens must be `front` or `set:N`, got `{other}`"))?;
            let sets = sample_lens_sets(n + 1, &Spread::WOODSCAPE, args.seed, &nominal)?;
            sets[n].lens
        }
    };
    Ok(camera.resized(width, height)?)
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))
}

fn pose_json(p: &svdist_camera::Pose) -> Value {
    json!({"quaternion_xyzw": p.quaternion_xyzw(), "translation": p.translation.to_array()})
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (w, h) = args.size.split_once('x').context("--size must be WxH")?;
    let (width, height): (u32, u32) = (w.parse()?, h.parse()?);
    if args.frames == 0 || args.samples.is_empty() {
        bail!("--frames and --samples must not be empty");
    }
    let camera = lens(&args, width, height)?;
    let Intrinsics::RadialPoly(poly) = camera.intrinsics() else {
        bail!("the lens is not a radial polynomial");
    };
    let config = SceneConfig::default_parking_lot();
    let scene = generate(&config, args.seed)?;
    let t = args.time;
    let mount = Mounts::default().get(CameraName::FV).pose();
    let vehicle_to_world = scene.ego.trajectory.pose_at(t);
    let camera_to_world = vehicle_to_world * mount;
    let view = View {
        lens: &camera,
        camera_to_world,
    };
    std::fs::create_dir_all(&args.out_dir)?;
    let glb = args.out_dir.join("scene.glb");
    let start = Instant::now();
    export_glb(&scene, t, &glb)?;
    let export_ms = ms(start.elapsed());

    let mut timings = Vec::new();
    let mut images: Option<Frame> = None;
    let mut adapter = String::new();
    for &samples in &args.samples {
        let mut renderer = Renderer::new(RenderSettings {
            color_samples: samples,
            ..Default::default()
        })?;
        adapter = renderer.adapter();
        let start = Instant::now();
        let gpu_scene = renderer.upload(&scene)?;
        let upload_ms = ms(start.elapsed());
        let start = Instant::now();
        let warm = renderer.render(&gpu_scene, &scene, t, &[view])?.remove(0);
        let warm_ms = ms(start.elapsed());
        let mut totals = Vec::new();
        let mut stages: Vec<Timings> = Vec::new();
        for _ in 0..args.frames {
            let start = Instant::now();
            let frame = renderer.render(&gpu_scene, &scene, t, &[view])?.remove(0);
            totals.push(start.elapsed());
            stages.push(frame.timings);
        }
        let stage = |f: fn(&Timings) -> Duration| median_ms(stages.iter().map(f).collect());
        let row = json!({
            "color_samples": samples,
            "frames": args.frames,
            "upload_ms": upload_ms,
            "first_frame_ms": warm_ms,
            "median_ms": median_ms(totals.clone()),
            "all_ms": totals.iter().map(|d| ms(*d)).collect::<Vec<_>>(),
            "stages_median_ms": {"raster": stage(|t| t.raster), "resolve": stage(|t| t.resolve), "readback": stage(|t| t.readback)},
        });
        println!(
            "svdist, {samples} colour rays per pixel: {}",
            serde_json::to_string(&row)?
        );
        timings.push(row);
        if images.is_none() {
            images = Some(warm);
        }
    }
    let frame = images.expect("at least one setting");

    let dir = &args.out_dir;
    let f32_bytes: Vec<u8> = frame.distance.iter().flat_map(|d| d.to_le_bytes()).collect();
    write(dir, "distance.f32", &f32_bytes)?;
    write(
        dir,
        "distance.exr",
        &encode_distance_exr(width, height, &frame.distance, &frame.valid),
    )?;
    let id_bytes: Vec<u8> = frame.instance.iter().flat_map(|i| i.to_le_bytes()).collect();
    write(dir, "instance.u16", &id_bytes)?;
    write(dir, "instance.png", &encode_gray16_png(width, height, &frame.instance))?;
    let valid: Vec<u8> = frame.valid.iter().map(|&v| v as u8).collect();
    write(dir, "valid.u8", &valid)?;
    write(dir, "rgb.png", &encode_rgb_png(width, height, &frame.rgb))?;

    // Check points for the other side's conversions: instance origins in the world, and a few
    // pixels' rays in the camera frame (OpenCV axes) from svdist's own unprojection.
    // Instances that are not at the origin (posed or moving ones), with their world bounding box.
    let instances: Vec<Value> = scene
        .instances
        .iter()
        .filter(|i| i.motion.pose_at(t).translation.length() > 1.0)
        .take(8)
        .map(|i| {
            let pose = i.motion.pose_at(t);
            let world: Vec<glam::DVec3> = scene.meshes[i.mesh]
                .positions
                .iter()
                .map(|p| pose.transform_point(glam::DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)))
                .collect();
            let lo = world.iter().fold(glam::DVec3::INFINITY, |a, b| a.min(*b));
            let hi = world.iter().fold(glam::DVec3::NEG_INFINITY, |a, b| a.max(*b));
            json!({"instance_id": i.id, "name": i.name, "pose": pose_json(&pose),
                   "world_bounds": [lo.to_array(), hi.to_array()]})
        })
        .collect();
    let pixels = [
        (0.0, 0.0),
        (width as f64 / 2.0, height as f64 / 2.0),
        (width as f64 - 1.0, 0.0),
        (width as f64 * 0.25, height as f64 * 0.75),
        (width as f64 - 1.0, height as f64 - 1.0),
    ];
    let rays: Vec<Value> = pixels
        .iter()
        .filter_map(|&(u, v)| {
            camera
                .unproject(DVec2::new(u, v))
                .map(|r| json!({"pixel": [u, v], "ray": r.to_array()}))
        })
        .collect();
    let report = json!({
        "renderer": "svdist",
        "adapter": adapter,
        "settings": format!("{:?}", RenderSettings::default()),
        "scene": {"kind": "parking-lot", "seed": args.seed, "time": t, "instances": scene.instances.len(),
                  "triangles": scene.triangle_count(), "glb": "scene.glb", "export_ms": export_ms},
        "camera": "FV",
        "lens": args.lens,
        "intrinsics": {"model": "radial_poly", "k1": poly.k1, "k2": poly.k2, "k3": poly.k3, "k4": poly.k4,
                       "cx_offset": poly.cx_offset, "cy_offset": poly.cy_offset, "aspect_ratio": poly.aspect_ratio,
                       "width": poly.width, "height": poly.height},
        "theta_max": camera.theta_max(),
        "near": RenderSettings::default().near,
        "camera_to_world": pose_json(&camera_to_world),
        "vehicle_to_world": pose_json(&vehicle_to_world),
        "valid_pixels": frame.valid_count(),
        "timings": timings,
        "check": {"instances": instances, "rays": rays},
        "files": {"distance": "distance.f32", "instance": "instance.u16", "valid": "valid.u8", "rgb": "rgb.png"},
    });
    write(dir, "view.json", serde_json::to_string_pretty(&report)?.as_bytes())?;
    println!("written to {}", dir.display());
    Ok(())
}
