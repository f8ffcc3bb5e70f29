//! `svdist inspect DIR`: validate a dataset and summarise it; optionally a contact sheet.

use std::path::PathBuf;

use anyhow::Result;

#[derive(clap::Args)]
pub struct InspectArgs {
    /// Dataset folder written by `svdist generate`.
    pub dir: PathBuf,
    /// Write a contact sheet of one frame: four cameras × (RGB, distance, semantics).
    #[arg(long, value_name = "OUT.png")]
    pub preview: Option<PathBuf>,
    /// The frame the contact sheet shows.
    #[arg(long, default_value_t = 0)]
    pub frame: u64,
    /// Print at most this many problems.
    #[arg(long, default_value_t = 50)]
    pub max_problems: usize,
}

pub fn run(args: &InspectArgs) -> Result<()> {
    let report = svdist_datasets::validate(&args.dir);
    if let Some(summary) = &report.summary {
        print!("{summary}");
    }
    if let Some(out) = &args.preview {
        svdist_datasets::preview::write_contact_sheet(&args.dir, args.frame, out)?;
        println!("  preview    {} (frame {})", out.display(), args.frame);
    }
    if report.is_ok() {
        println!("  ok         every file present and valid");
        return Ok(());
    }
    for p in report.problems.iter().take(args.max_problems) {
        eprintln!("problem: {p}");
    }
    if report.problems.len() > args.max_problems {
        eprintln!("... and {} more", report.problems.len() - args.max_problems);
    }
    if report.summary.is_some() {
        // The frames named above (damaged, edited, degenerate or missing files) are not complete
        // to `generate`, which renders exactly those again.
        eprintln!(
            "to repair: run the same `svdist generate` (config, seed, --out {}) again; it rewrites the frames named above",
            args.dir.display()
        );
    }
    anyhow::bail!("{}: {} problems", args.dir.display(), report.problems.len())
}
