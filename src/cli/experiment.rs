//! `svdist experiment`: the generalisation and lens-diversity studies, each resumable.

use std::path::PathBuf;

use anyhow::Result;
use svdist_trainer::DeviceKind;

use super::objective::ObjectiveArgs;

#[derive(clap::Subcommand)]
pub enum ExperimentCommand {
    /// Train with and without C_t on the train lenses, test on seen and unseen lenses, report.
    Generalisation(GeneralisationArgs),
    /// Camera input (none, ct, ct-paper, rays) × number of training lenses (N, and online) × seeds, tested
    /// on the training region, an interpolation band and an extrapolation shell of lens space.
    LensDiversity(LensDiversityArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DiversityPresetArg {
    /// Seconds: a smoke run.
    Tiny,
    /// About an hour on two CPU cores.
    Cpu,
    /// For a GPU machine.
    Full,
}

#[derive(clap::Args)]
pub struct LensDiversityArgs {
    #[arg(long, value_enum, default_value = "cpu")]
    pub preset: DiversityPresetArg,
    /// Where the datasets, the runs and the report go (everything is resumable).
    #[arg(long, default_value = "experiments/lens-diversity")]
    pub out: PathBuf,
    #[arg(long)]
    pub steps: Option<usize>,
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Only these of the preset's training-lens counts, e.g. `--lenses 16,online`.
    #[arg(long, value_delimiter = ',')]
    pub lenses: Vec<String>,
    /// Only these of the camera inputs, e.g. `--inputs none,ct,ct-paper`.
    #[arg(long, value_delimiter = ',')]
    pub inputs: Vec<String>,
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceKind,
}

/// The part of `all` that `wanted` names (all of it when `wanted` is empty), in `all`'s order;
/// a name outside `all` is an error naming the flag.
fn subset<T: Copy + PartialEq>(
    flag: &str,
    wanted: &[String],
    all: &[T],
    parse: impl Fn(&str) -> Option<T>,
) -> Result<Vec<T>> {
    if wanted.is_empty() {
        return Ok(all.to_vec());
    }
    let picked = wanted
        .iter()
        .map(|w| {
            parse(w)
                .filter(|v| all.contains(v))
                .ok_or_else(|| anyhow::anyhow!("{flag} {w}: not one of this preset's"))
        })
        .collect::<Result<Vec<T>>>()?;
    Ok(all.iter().copied().filter(|v| picked.contains(v)).collect())
}

fn run_lens_diversity(args: &LensDiversityArgs) -> Result<()> {
    use crate::experiment::lens_diversity::{DiversityPreset, run_lens_diversity};
    let mut settings = match args.preset {
        DiversityPresetArg::Tiny => DiversityPreset::Tiny,
        DiversityPresetArg::Cpu => DiversityPreset::Cpu,
        DiversityPresetArg::Full => DiversityPreset::Full,
    }
    .settings();
    if let Some(s) = args.steps {
        settings.train.steps = s;
        settings.train.checkpoint_every = settings.train.checkpoint_every.min(s);
    }
    if let Some(n) = args.seeds {
        settings.seeds = n;
    }
    settings.lenses = subset("--lenses", &args.lenses, &settings.lenses, |w| match w {
        "online" => Some(None),
        n => n.parse().ok().map(Some),
    })?;
    settings.inputs = subset("--inputs", &args.inputs, &settings.inputs, |w| w.parse().ok())?;
    let report = run_lens_diversity(&args.out, &settings, &args.device.device())?;
    print_report(&report.markdown, &report.report_path, report.seconds);
    Ok(())
}

/// An experiment's report, where it was written, and how long the invocation took.
fn print_report(markdown: &str, path: &std::path::Path, seconds: f64) {
    println!("{markdown}\nreport: {} ({seconds:.0} s)", path.display());
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PresetArg {
    Cpu,
    Full,
}

#[derive(clap::Args)]
pub struct GeneralisationArgs {
    /// `cpu`: about an hour or less on two cores; `full`: the real study (three seeds).
    #[arg(long, value_enum, default_value = "cpu")]
    pub preset: PresetArg,
    /// The lens spread of the generated dataset.
    #[arg(long, default_value = "woodscape", value_parser = ["woodscape", "wide"])]
    pub spread: String,
    /// Where the dataset, the runs and the report go (everything is resumable).
    #[arg(long, default_value = "experiments/generalisation")]
    pub out: PathBuf,
    /// Use this dataset instead of generating one.
    #[arg(long)]
    pub data: Option<PathBuf>,
    #[arg(long)]
    pub steps: Option<usize>,
    #[arg(long)]
    pub seeds: Option<usize>,
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceKind,
}

pub fn run(command: &ExperimentCommand) -> Result<()> {
    let args = match command {
        ExperimentCommand::Generalisation(args) => args,
        ExperimentCommand::LensDiversity(args) => return run_lens_diversity(args),
    };
    use crate::experiment::generalisation::{ExperimentOptions, ExperimentPreset, run_generalisation};
    let mut settings = match args.preset {
        PresetArg::Cpu => ExperimentPreset::Cpu,
        PresetArg::Full => ExperimentPreset::Full,
    }
    .settings();
    if let Some(s) = args.steps {
        settings.train.steps = s;
    }
    if let Some(n) = args.seeds {
        settings.seeds = n;
    }
    args.objective.apply(&mut settings.train);
    let options = ExperimentOptions {
        out: args.out.clone(),
        spread: args.spread.clone(),
        data: args.data.clone(),
        settings,
    };
    let report = run_generalisation(&options, &args.device.device())?;
    print_report(&report.markdown, &report.report_path, report.seconds);
    Ok(())
}
