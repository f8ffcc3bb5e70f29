//! Render time per camera and per four-camera rig on the default scene, split into raster,
//! resolve and readback: the median of `--frames` frames after a warm-up, printed and written as
//! JSON. Run: `cargo run --release -p svdist-bench --bin render -- --out bench/results/render.json`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Parser;
use serde_json::json;
use svdist_camera::{Camera, CameraName, Mounts, RadialPoly, Rig, Spread, sample_lens_sets};
use svdist_renderer::{RenderSettings, Renderer, Timings};
use svdist_scenes::{SceneConfig, generate};

#[derive(Parser)]
struct Args {
    /// Frames measured per resolution (after one warm-up frame).
    #[arg(long, default_value_t = 10)]
    frames: usize,
    /// Resolutions, WxH.
    #[arg(long, value_delimiter = ',', default_values_t = ["1280x966".to_string(), "640x483".to_string()])]
    resolutions: Vec<String>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Jittered colour rays per pixel.
    #[arg(long, default_value_t = RenderSettings::default().color_samples)]
    samples: u32,
    /// Where to write the JSON report.
    #[arg(long, default_value = "bench/results/render.json")]
    out: PathBuf,
}

fn median(mut v: Vec<Duration>) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e3
}

fn main() -> Result<()> {
    let args = Args::parse();
    let config = SceneConfig::default_parking_lot();
    let scene = generate(&config, args.seed)?;
    let sets = sample_lens_sets(4, &Spread::WOODSCAPE, args.seed, &RadialPoly::WOODSCAPE_FRONT)?;
    let mut renderer = Renderer::new(RenderSettings {
        color_samples: args.samples,
        ..Default::default()
    })?;
    let gpu_scene = renderer.upload(&scene)?;
    println!(
        "adapter: {}\nscene: parking lot, seed {}, {} instances, {} triangles",
        renderer.adapter(),
        args.seed,
        scene.instances.len(),
        scene.triangle_count()
    );
    let mut results = Vec::new();
    for res in &args.resolutions {
        let (w, h) = res.split_once('x').context("resolution must be WxH")?;
        let (w, h): (u32, u32) = (w.parse()?, h.parse()?);
        let lenses: [Camera; 4] = std::array::from_fn(|i| sets[i].lens.resized(w, h).expect("a valid lens"));
        let rig = Rig::new(&Mounts::default(), lenses);
        let duration = scene.ego.trajectory.duration();
        renderer.render_rig(&gpu_scene, &scene, 0.0, &rig)?; // warm-up: pipelines, ray tables
        let mut per_camera: Vec<Vec<Timings>> = vec![Vec::new(); 4];
        let mut rig_times = Vec::new();
        for k in 0..args.frames {
            let t = duration * k as f64 / args.frames as f64;
            let start = Instant::now();
            let frames = renderer.render_rig(&gpu_scene, &scene, t, &rig)?;
            rig_times.push(start.elapsed());
            for (c, f) in frames.iter().enumerate() {
                per_camera[c].push(f.timings);
            }
        }
        let all: Vec<Timings> = per_camera.iter().flatten().copied().collect();
        let stage = |f: fn(&Timings) -> Duration| median(all.iter().map(f).collect());
        let cameras: Vec<_> = CameraName::ALL
            .iter()
            .zip(&per_camera)
            .map(|(name, t)| json!({"camera": name.as_str(), "total_ms": median(t.iter().map(Timings::total).collect())}))
            .collect();
        let row = json!({
            "resolution": res,
            "frames": args.frames,
            "per_camera_ms": {"raster": stage(|t| t.raster), "resolve": stage(|t| t.resolve), "readback": stage(|t| t.readback), "total": stage(|t| t.total())},
            "per_rig_ms": median(rig_times),
            "cameras": cameras,
        });
        println!("{res}: {}", serde_json::to_string(&row)?);
        results.push(row);
    }
    let report = json!({
        "benchmark": "render",
        "adapter": renderer.adapter(),
        "scene": {"kind": "parking-lot", "seed": args.seed, "instances": scene.instances.len(), "triangles": scene.triangle_count()},
        "settings": format!("{:?}", renderer.settings()),
        "results": results,
    });
    if let Some(dir) = args.out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&args.out, serde_json::to_string_pretty(&report)?)?;
    println!("written to {}", args.out.display());
    Ok(())
}
