//! Dataset generation throughput: surround frames per second end to end (render + encode +
//! write) at each resolution, against encoding and writing the same frames alone (the floor on
//! this machine, what generation would cost with an infinitely fast renderer), and peak memory as
//! the number of sequences grows (it should stay flat: one scene is resident at a time).
//! Run: `cargo run --release -p svdist-bench --bin generate -- --out bench/results/generate.json`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use rayon::prelude::*;
use serde_json::json;
use svdist_camera::{CameraName, write_atomic};
use svdist_datasets::codec::{self, VehicleData};
use svdist_datasets::layout::FileKind;
use svdist_datasets::{Dataset, Filter, GenerateConfig, GenerateOptions, Layout, LoadOptions, Overrides, Preset};

#[derive(Parser)]
struct Args {
    /// Frames per measured sequence.
    #[arg(long, default_value_t = 6)]
    frames: i64,
    #[arg(long, value_delimiter = ',', default_values_t = ["1280x966".to_string(), "640x483".to_string()])]
    resolutions: Vec<String>,
    /// Sequence counts for the memory curve (2 frames each, at the last resolution).
    #[arg(long, value_delimiter = ',', default_values_t = [1, 2, 4, 8])]
    sequences: Vec<i64>,
    #[arg(long, default_value = "bench/results/generate.json")]
    out: PathBuf,
    /// Internal: generate this many sequences and print the peak resident memory.
    #[arg(long, hide = true)]
    child: Option<i64>,
    #[arg(long, hide = true, default_value = "640x483")]
    child_resolution: String,
}

fn config(sequences: i64, frames: i64, resolution: &str) -> Result<GenerateConfig> {
    let overrides = Overrides {
        sequences: Some(sequences),
        frames: Some(frames),
        resolution: Some(resolution.to_owned()),
        ..Default::default()
    };
    Ok(GenerateConfig::load(Preset::Default, None, &overrides)?)
}

/// Peak resident set of this process so far, in MiB (Linux: VmHWM).
fn peak_rss_mib() -> Result<f64> {
    let status = std::fs::read_to_string("/proc/self/status").context("reading /proc/self/status")?;
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .context("no VmHWM in /proc/self/status")?;
    Ok(kb / 1024.0)
}

/// Re-encodes and writes every file of the dataset's frames as the generator does, in parallel
/// over frames on the same number of threads; returns seconds.
fn encode_alone(data: &Path, out: &Path) -> Result<(f64, usize)> {
    let dataset = Dataset::open(data)?;
    let entries = dataset.select(&Filter::default());
    let options = LoadOptions {
        instances: true,
        ..Default::default()
    };
    // Decoded first, so that only encoding and writing is timed.
    let samples: Vec<_> = entries
        .iter()
        .map(|e| dataset.load(e, &options))
        .collect::<Result<_, _>>()?;
    let layout = Layout::new(out);
    for dir in layout.folders() {
        std::fs::create_dir_all(&dir)?;
    }
    let vehicle = std::fs::read(
        dataset
            .layout
            .path(FileKind::VehicleData, entries[0].frame, CameraName::FV),
    )?;
    let vehicle = VehicleData::parse(&vehicle, Path::new("vehicle"))?;
    let started = Instant::now();
    samples.par_iter().try_for_each(|s| -> Result<()> {
        let (w, h) = (s.image.width, s.image.height);
        let (frame, cam) = (s.entry.frame, s.entry.camera);
        let path = |kind| layout.path(kind, frame, cam);
        let class = &s.semantics.as_ref().context("labels")?.data;
        let d = s.distance.as_ref().context("distance")?;
        write_atomic(&path(FileKind::Rgb), &codec::encode_rgb_png(w, h, &s.image.data))?;
        let previous = s.previous.as_ref().unwrap_or(&s.image);
        write_atomic(&path(FileKind::Previous), &codec::encode_rgb_png(w, h, &previous.data))?;
        write_atomic(&path(FileKind::GtLabels), &codec::encode_gray8_png(w, h, class))?;
        write_atomic(
            &path(FileKind::RgbLabels),
            &codec::encode_rgb_png(w, h, &codec::rgb_labels(class)),
        )?;
        write_atomic(
            &path(FileKind::Distance),
            &codec::encode_distance_exr(w, h, &d.distance, &d.valid),
        )?;
        let instances = &s.instances.as_ref().context("instances")?.data;
        write_atomic(&path(FileKind::Instance), &codec::encode_gray16_png(w, h, instances))?;
        // Motion is not in the decoded samples: no instance moves (the encoding costs the same).
        svdist_datasets::annotations::write_annotations(
            &layout,
            (frame, cam),
            (w, h),
            (class, instances),
            &[],
            vehicle.ego_body_instance,
            codec::Encoding::default(),
        )?;
        write_atomic(&path(FileKind::Calibration), s.calibration.to_json().as_bytes())?;
        write_atomic(&path(FileKind::VehicleData), &codec::to_json_pretty(&vehicle))?;
        write_atomic(&path(FileKind::VehicleDataPrevious), &codec::to_json_pretty(&vehicle))?;
        Ok(())
    })?;
    Ok((started.elapsed().as_secs_f64(), samples.len() / 4))
}

fn child(sequences: i64, resolution: &str) -> Result<()> {
    let dir = tempfile::tempdir()?;
    generate_into(&config(sequences, 2, resolution)?, dir.path())?;
    println!("{}", json!({"sequences": sequences, "peak_rss_mib": peak_rss_mib()?}));
    Ok(())
}

fn generate_into(config: &GenerateConfig, out: &Path) -> Result<f64> {
    let started = Instant::now();
    svdist_datasets::generate(config, &GenerateOptions::new(out))?;
    Ok(started.elapsed().as_secs_f64())
}

fn main() -> Result<()> {
    let args = Args::parse();
    if let Some(n) = args.child {
        return child(n, &args.child_resolution);
    }
    let threads = rayon::current_num_threads();
    let mut throughput = Vec::new();
    for res in &args.resolutions {
        let work = tempfile::tempdir()?;
        let data = work.path().join("data");
        let seconds = generate_into(&config(1, args.frames, res)?, &data)?;
        let (encode_seconds, frames) = encode_alone(&data, &work.path().join("encoded"))?;
        let row = json!({
            "resolution": res,
            "frames": frames,
            "end_to_end_s": seconds,
            "end_to_end_frames_per_s": frames as f64 / seconds,
            "encode_alone_s": encode_seconds,
            "encode_alone_frames_per_s": frames as f64 / encode_seconds,
            "end_to_end_over_encode": seconds / encode_seconds,
        });
        println!(
            "{res}: {frames} surround frames in {seconds:.1} s end to end ({:.3} frames/s); encoding and writing \
             alone {encode_seconds:.2} s ({:.2} frames/s); ratio {:.1}",
            frames as f64 / seconds,
            frames as f64 / encode_seconds,
            seconds / encode_seconds
        );
        throughput.push(row);
    }
    let me = std::env::current_exe()?;
    let resolution = args.resolutions.last().cloned().unwrap_or_else(|| "640x483".into());
    let mut memory = Vec::new();
    for &n in &args.sequences {
        let out = Command::new(&me)
            .args(["--child", &n.to_string(), "--child-resolution", &resolution])
            .output()?;
        if !out.status.success() {
            bail!(
                "the child for {n} sequences failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let line: serde_json::Value = serde_json::from_slice(&out.stdout).context("the child's report")?;
        println!(
            "{n} sequence(s) × 2 frames at {resolution}: peak {:.0} MiB",
            line["peak_rss_mib"].as_f64().unwrap_or(f64::NAN)
        );
        memory.push(line);
    }
    let report = json!({
        "threads": threads,
        "throughput": throughput,
        "memory_resolution": resolution,
        "memory": memory,
    });
    let mut bytes = serde_json::to_vec_pretty(&report)?;
    bytes.push(b'\n');
    write_atomic(&args.out, &bytes).with_context(|| format!("writing {}", args.out.display()))?;
    println!("written to {}", args.out.display());
    Ok(())
}
