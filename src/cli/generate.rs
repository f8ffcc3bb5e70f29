//! `svdist generate`: render a WoodScape-compatible dataset. The work is in `svdist-datasets`.

use std::path::PathBuf;

use anyhow::Result;
use svdist_datasets::{GenerateConfig, GenerateOptions, Overrides, Preset, Shard};

#[derive(clap::Args)]
pub struct GenerateArgs {
    /// Dataset folder (created if missing; an interrupted run in it is continued).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// TOML config over the preset (every key: datasets/configs/default.toml).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Starting point: `default` (both scene kinds, twelve lens sets, 1280×966) or `tiny`
    /// (seconds, for tests).
    #[arg(long, default_value = "default")]
    pub preset: String,
    /// Seed of everything: lens sets, scenes, start times.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Number of driving sequences.
    #[arg(long, allow_hyphen_values = true)]
    pub sequences: Option<i64>,
    /// Frames per sequence (at least 2).
    #[arg(long, allow_hyphen_values = true)]
    pub frames: Option<i64>,
    /// Image size, e.g. 640x483.
    #[arg(long, value_name = "WxH", allow_hyphen_values = true)]
    pub resolution: Option<String>,
    /// Lens spread: `woodscape`, `wide`, or `omnidet` (woodscape with aspect ratio exactly 1, as OmniDet needs).
    #[arg(long)]
    pub spread: Option<String>,
    /// Render only the i-th of n disjoint parts (0-based), e.g. 3/8.
    #[arg(long, value_name = "i/n", default_value = "0/1")]
    pub shard: String,
    /// Encoder threads (0: one per core, at most 8).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print the resolved config as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
}

pub fn run(args: &GenerateArgs) -> Result<()> {
    let preset: Preset = args.preset.parse()?;
    let overrides = Overrides {
        seed: args.seed,
        sequences: args.sequences,
        frames: args.frames,
        resolution: args.resolution.clone(),
        spread: args.spread.clone(),
    };
    let config = GenerateConfig::load(preset, args.config.as_deref(), &overrides)?;
    if args.print_config {
        print!("{}", config.to_toml());
        return Ok(());
    }
    let Some(out) = &args.out else {
        anyhow::bail!("--out DIR is required (the folder to write the dataset into)");
    };
    let shard: Shard = args.shard.parse()?;
    let options = GenerateOptions {
        out: out.clone(),
        shard,
        jobs: args.jobs,
        progress: !args.quiet,
    };
    let report = svdist_datasets::generate(&config, &options)?;
    for p in report.damaged.iter().take(20) {
        eprintln!("rewrote a damaged file: {p}");
    }
    if report.damaged.len() > 20 {
        eprintln!("... and {} more damaged files rewritten", report.damaged.len() - 20);
    }
    let part = if shard.count > 1 {
        format!(" (shard {shard})")
    } else {
        String::new()
    };
    let shares = if report.rendered > 0 {
        format!(
            "; rendering {:.1} s, encoding and writing {:.1} s over the encoder threads ({:.0} % of the two)",
            report.rendering.as_secs_f64(),
            report.encoding.as_secs_f64(),
            100.0 * report.encoding_share(),
        )
    } else {
        String::new()
    };
    eprintln!(
        "{}: {} frames{part}: {} rendered, {} already complete, in {:.1} s ({:.2} frames/s{}){shares}",
        out.display(),
        report.frames,
        report.rendered,
        report.skipped,
        report.elapsed.as_secs_f64(),
        report.frames_per_second(),
        report.adapter.as_deref().map(|a| format!(", {a}")).unwrap_or_default(),
    );
    Ok(())
}
