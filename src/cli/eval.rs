//! `svdist eval`: a run's metrics on a split of a dataset, as a table and JSON.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use svdist_datasets::Split;
use svdist_trainer::DeviceKind;

#[derive(clap::Args)]
pub struct EvalArgs {
    #[arg(long)]
    pub run: PathBuf,
    #[arg(long)]
    pub data: PathBuf,
    /// train, val or test_unseen.
    #[arg(long, default_value = "test_unseen")]
    pub split: String,
    /// Scale each prediction by median(gt)/median(pred) first (for self-supervised runs).
    #[arg(long)]
    pub median_scaling: bool,
    /// Where to write the JSON report (default: RUN/eval-SPLIT.json).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceKind,
}

pub fn parse_split(text: &str) -> Result<Split> {
    match Split::ALL.into_iter().find(|s| s.as_str() == text) {
        Some(s) => Ok(s),
        None => bail!("unknown split `{text}`; expected train, val or test_unseen"),
    }
}

pub fn run(args: &EvalArgs) -> Result<()> {
    let split = parse_split(&args.split)?;
    let report =
        svdist_trainer::eval::evaluate(&args.run, &args.data, split, args.median_scaling, &args.device.device())?;
    println!(
        "{} on {} ({}):\n{}",
        args.run.display(),
        args.data.display(),
        split.as_str(),
        report.table()
    );
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run.join(format!("eval-{}.json", split.as_str())));
    let json = serde_json::to_vec_pretty(&report)?;
    svdist_camera::write_atomic(&out, &json).with_context(|| format!("writing {}", out.display()))?;
    println!("written to {}", out.display());
    Ok(())
}
