//! Encoding a surround frame's files with each lossless compression the dataset config offers
//! (`[encoding] png`, `exr`): time on one thread and bytes, per surround frame (four cameras).
//! The PNGs timed are the ones a frame writes: RGB and the previous RGB, both label images,
//! the instance image and the two motion images; the EXR is the distance.
//! Run: `cargo run --release -p svdist-bench --bin encode -- --data DATASET`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Parser;
use serde_json::json;
use svdist_datasets::codec::{self, Encoding, ExrCompression, PngCompression};
use svdist_datasets::{Dataset, LoadOptions};

#[derive(Parser)]
struct Args {
    /// A generated dataset; its first frame's four images are encoded.
    #[arg(long)]
    data: PathBuf,
    /// Repetitions (the median is reported).
    #[arg(long, default_value_t = 5)]
    repeat: usize,
    #[arg(long, default_value = "bench/results/encode.json")]
    out: PathBuf,
}

fn class(x: &svdist_datasets::reader::Sample) -> &[u8] {
    &x.semantics.as_ref().expect("loaded").data
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let args = Args::parse();
    let data = Dataset::open(&args.data)?;
    let options = LoadOptions {
        semantics: true,
        distance: true,
        instances: true,
        ..Default::default()
    };
    let first = data.entries().first().context("an empty dataset")?.frame;
    let samples = data
        .entries()
        .iter()
        .filter(|e| e.frame == first)
        .map(|e| data.load(e, &options))
        .collect::<Result<Vec<_>, _>>()?;
    let (w, h) = (samples[0].image.width, samples[0].image.height);
    println!("{} images of {w}×{h} from {}", samples.len(), args.data.display());
    let time = |f: &dyn Fn() -> usize| -> (f64, usize) {
        let mut bytes = 0;
        let t = median(
            (0..args.repeat)
                .map(|_| {
                    let s = Instant::now();
                    bytes = f();
                    s.elapsed().as_secs_f64()
                })
                .collect(),
        );
        (t, bytes)
    };
    let mut rows = Vec::new();
    for png in PngCompression::ALL {
        let e = Encoding {
            png,
            ..Encoding::default()
        };

        let (rgb_s, rgb_b) = time(&|| samples.iter().map(|x| e.rgb_png(w, h, &x.image.data).len()).sum());
        let (gray_s, gray_b) = time(&|| samples.iter().map(|x| e.gray8_png(w, h, class(x)).len()).sum());
        let (labels_s, labels_b) = time(&|| {
            samples
                .iter()
                .map(|x| e.rgb_png(w, h, &codec::rgb_labels(class(x))).len())
                .sum()
        });
        let (instance_s, instance_b) = time(&|| {
            samples
                .iter()
                .map(|x| e.gray16_png(w, h, &x.instances.as_ref().expect("loaded").data).len())
                .sum()
        });
        // The previous image costs what the RGB does, the motion pair what the label pair does.
        let total = 2.0 * (rgb_s + gray_s + labels_s) + instance_s;
        let bytes = 2 * (rgb_b + gray_b + labels_b) + instance_b;
        println!(
            "png {png:?}: {:.0} ms, {:.1} MB per surround frame (an RGB image {:.0} ms, {:.2} MB)",
            1e3 * total,
            bytes as f64 / 1e6,
            1e3 * rgb_s / samples.len() as f64,
            rgb_b as f64 / 1e6 / samples.len() as f64
        );
        rows.push(json!({"kind": "png", "setting": format!("{png:?}").to_lowercase(),
            "ms_per_frame": 1e3 * total, "mb_per_frame": bytes as f64 / 1e6,
            "rgb_ms_per_frame": 1e3 * rgb_s, "rgb_mb_per_frame": rgb_b as f64 / 1e6}));
    }
    for exr in ExrCompression::ALL {
        let e = Encoding {
            exr,
            ..Encoding::default()
        };
        let (s, bytes) = time(&|| {
            samples
                .iter()
                .map(|x| {
                    let d = x.distance.as_ref().expect("loaded");
                    e.distance_exr(w, h, &d.distance, &d.valid).len()
                })
                .sum()
        });
        println!(
            "exr {exr:?}: {:.0} ms, {:.1} MB per surround frame",
            1e3 * s,
            bytes as f64 / 1e6
        );
        rows.push(json!({"kind": "exr", "setting": format!("{exr:?}").to_lowercase(),
            "ms_per_frame": 1e3 * s, "mb_per_frame": bytes as f64 / 1e6}));
    }
    let report = json!({"data": args.data, "width": w, "height": h, "images": samples.len(), "rows": rows});
    std::fs::write(&args.out, serde_json::to_vec_pretty(&report)?)
        .with_context(|| format!("{}", args.out.display()))?;
    Ok(())
}
