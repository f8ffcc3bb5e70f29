//! `svdist train`, `svdist eval`, `svdist predict`, `svdist experiment`: the distance network,
//! supervised, self-supervised or both.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use burn::prelude::Device;
use svdist_datasets::Split;
use svdist_datasets::online::{OnlineConfig, OnlineSource};
use svdist_datasets::{GenerateConfig, Overrides, Preset, SampleSource};
use svdist_trainer::model::CameraInput;
use svdist_trainer::model::EncoderKind;
use svdist_trainer::self_supervised::{Mode, PoseSource};
use svdist_trainer::training::{TrainConfig, latest_checkpoint, run_config, train, train_from};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    Supervised,
    SelfSupervised,
    Hybrid,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::Supervised => Mode::Supervised,
            ModeArg::SelfSupervised => Mode::SelfSupervised,
            ModeArg::Hybrid => Mode::Hybrid,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PoseArg {
    /// The ground-truth ego poses.
    Gt,
    /// The pose network, metric through the ego speed.
    Net,
}

impl From<PoseArg> for PoseSource {
    fn from(p: PoseArg) -> PoseSource {
        match p {
            PoseArg::Gt => PoseSource::Gt,
            PoseArg::Net => PoseSource::Net,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EncoderArg {
    Resnet,
    San,
}

impl From<EncoderArg> for EncoderKind {
    fn from(e: EncoderArg) -> EncoderKind {
        match e {
            EncoderArg::Resnet => EncoderKind::Resnet,
            EncoderArg::San => EncoderKind::San,
        }
    }
}

/// The training flags `train` and `experiment` share.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ObjectiveArgs {
    /// What the distance network learns from.
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Where the relative pose of self-supervised training comes from.
    #[arg(long, value_enum)]
    pub pose: Option<PoseArg>,
    /// The multi-task network: a semantic decoder (WoodScape's ten classes) that guides the distance
    /// decoder through pixel-adaptive convolutions, with Kendall's weighting and μ_t.
    #[arg(long)]
    pub semantic: bool,
    #[arg(long, value_enum)]
    pub encoder: Option<EncoderArg>,
}

impl ObjectiveArgs {
    pub fn apply(&self, config: &mut TrainConfig) {
        if let Some(m) = self.mode {
            config.mode = m.into();
        }
        if let Some(p) = self.pose {
            config.self_supervised.pose = p.into();
        }
        if self.semantic {
            config.model.semantic = true;
            config.model.guidance = true;
        }
        if let Some(e) = self.encoder {
            config.model.encoder = e.into();
        }
    }
}

/// The device the network runs on: the CPU backend (flex) unless built with a GPU feature and asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceKind {
    Cpu,
    #[cfg(feature = "wgpu")]
    Wgpu,
    #[cfg(feature = "cuda")]
    Cuda,
}

impl DeviceKind {
    pub fn device(self) -> Device {
        match self {
            DeviceKind::Cpu => Device::flex(),
            #[cfg(feature = "wgpu")]
            DeviceKind::Wgpu => Device::wgpu(Default::default()),
            #[cfg(feature = "cuda")]
            DeviceKind::Cuda => Device::cuda(0),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraInputArg {
    /// Zeros: the baseline.
    None,
    /// The camera geometry tensor C_t.
    Ct,
    /// The exact unit ray of each pixel.
    Rays,
}

impl From<CameraInputArg> for CameraInput {
    fn from(c: CameraInputArg) -> CameraInput {
        match c {
            CameraInputArg::None => CameraInput::None,
            CameraInputArg::Ct => CameraInput::Ct,
            CameraInputArg::Rays => CameraInput::Rays,
        }
    }
}

#[derive(clap::Args)]
pub struct TrainArgs {
    /// A dataset written by `svdist generate` (its train split is used).
    #[arg(long, required_unless_present = "online", conflicts_with = "online")]
    pub data: Option<PathBuf>,
    /// Train on images rendered while training runs, a fresh lens from the training region of
    /// lens space for every image; nothing is written but the run folder.
    #[arg(long)]
    pub online: bool,
    /// With --online: the world to render (a `svdist generate` config: scenes, mounts, render
    /// settings, `lenses.space`), over --world-preset.
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// With --online: the generate preset the world starts from [default: default].
    #[arg(long, value_parser = ["default", "tiny"])]
    pub world_preset: Option<String>,
    /// With --online: scenes held at once [default: 8].
    #[arg(long)]
    pub pool: Option<usize>,
    /// With --online: the steps after which every scene of the pool is replaced [default: 25].
    #[arg(long)]
    pub renew_every: Option<usize>,
    /// What the camera channels carry (default: the config's, else ct).
    #[arg(long, value_enum, conflicts_with = "no_camera_tensor")]
    pub camera_input: Option<CameraInputArg>,
    /// The run folder: config, metrics log, checkpoints.
    #[arg(long)]
    pub out: PathBuf,
    /// A training config (JSON, the fields of TrainConfig); flags below override it. With
    /// --resume, the run's own config wins: this file's keys and the flags must agree with it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The baseline: C_t's six channels are zero.
    #[arg(long)]
    pub no_camera_tensor: bool,
    #[arg(long)]
    pub steps: Option<usize>,
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Network input size, WxH (multiples of 32).
    #[arg(long)]
    pub size: Option<String>,
    #[arg(long)]
    pub seed: Option<u64>,
    #[arg(long)]
    pub base_channels: Option<usize>,
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    /// Continue the run in --out from its newest intact checkpoint, with the run's own config
    /// (--steps may extend it).
    #[arg(long)]
    pub resume: bool,
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceKind,
}

pub fn parse_size(text: &str) -> Result<(u32, u32)> {
    let (w, h) = text
        .split_once('x')
        .with_context(|| format!("--size must be WxH, got `{text}`"))?;
    Ok((w.parse().context("--size width")?, h.parse().context("--size height")?))
}

pub fn run_train(args: &TrainArgs) -> Result<()> {
    // (clap's `requires` cannot name a plain flag: a flag is always "present" with its default.)
    let online_only =
        args.world.is_some() || args.world_preset.is_some() || args.pool.is_some() || args.renew_every.is_some();
    if online_only && !args.online {
        bail!(
            "--world, --world-preset, --pool and --renew-every describe the images of --online training; pass --online"
        );
    }
    let resuming = args.resume && args.out.join("latest.json").exists();
    let config = if resuming {
        resumed_config(args)?
    } else {
        let mut config = match &args.config {
            Some(path) => TrainConfig::load(path)?,
            None => TrainConfig::default(),
        };
        apply_flags(args, &mut config)?;
        config
    };
    let device = args.device.device();
    let summary = match &args.data {
        Some(data) => train(data, &args.out, &config, args.resume, &device)?,
        None => {
            let preset: Preset = args.world_preset.as_deref().unwrap_or("default").parse()?;
            let world = GenerateConfig::load(preset, args.world.as_deref(), &Overrides::default())?;
            let (pool, renew_every) = (args.pool, args.renew_every);
            let open = move |c: &TrainConfig| {
                let mut online = OnlineConfig::new(world, c.width, c.height, c.seed);
                online.neighbours = c.mode != Mode::Supervised;
                online.pool = pool.unwrap_or(online.pool);
                online.renew_every = renew_every.unwrap_or(online.renew_every);
                let source = OnlineSource::new(online).map_err(|e| svdist_trainer::TrainError::Data(e.to_string()))?;
                Ok(Box::new(source) as Box<dyn SampleSource>)
            };
            let bars = indicatif::MultiProgress::new();
            train_from(
                &args.out,
                &config,
                args.resume,
                &device,
                std::path::Path::new(""),
                open,
                &bars,
            )?
        }
    };
    if summary.trained == 0 {
        let loss = if summary.final_loss.is_finite() {
            format!("; final loss {:.4}", summary.final_loss)
        } else {
            String::new()
        };
        println!(
            "{} already has all its {} steps{loss}; nothing to train (pass --steps N, more than {}, to extend it)",
            args.out.display(),
            summary.steps,
            summary.steps
        );
    } else {
        println!(
            "trained {} steps in {:.0} s; final loss {:.4}; run in {}",
            summary.steps,
            summary.seconds,
            summary.final_loss,
            args.out.display()
        );
    }
    Ok(())
}

/// The flags that set a training config's fields, over `config`.
fn apply_flags(args: &TrainArgs, config: &mut TrainConfig) -> Result<()> {
    if args.no_camera_tensor {
        config.model = config.model.clone().with_camera_input(CameraInput::None);
    }
    if let Some(c) = args.camera_input {
        config.model = config.model.clone().with_camera_input(c.into());
    }
    if let Some(s) = args.steps {
        config.steps = s;
    }
    if let Some(b) = args.batch_size {
        config.batch_size = b;
    }
    if let Some(size) = &args.size {
        (config.width, config.height) = parse_size(size)?;
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(c) = args.base_channels {
        config.model.base_channels = c;
    }
    args.objective.apply(config);
    Ok(())
}

/// The config a resumed run continues with: its own (`RUN/config.json`), whatever the defaults
/// say. `--steps` may extend it (never shorten it: the run has those steps, or is scheduled for
/// them); every other flag, and every key of `--config`, must agree with it, or the run is
/// refused before anything is written.
fn resumed_config(args: &TrainArgs) -> Result<TrainConfig> {
    let (_, stored) = run_config(&args.out)?;
    let (done, _) = latest_checkpoint(&args.out)?;
    let config_path = args.out.join("config.json");
    let mut asked = stored.clone();
    let mut file_steps = None;
    if let Some(path) = &args.config {
        // Validate the file as a config of its own, then lay the keys it sets over the stored
        // config: keys it leaves out are not a request for their defaults.
        let file = TrainConfig::load(path)?;
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let keys: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not a valid training config", path.display()))?;
        let mut merged = serde_json::to_value(&stored)?;
        merge(&mut merged, &keys);
        asked = serde_json::from_value(merged)
            .with_context(|| format!("{}: not a valid training config", path.display()))?;
        if keys.get("steps").is_some() {
            file_steps = Some(file.steps);
        }
    }
    apply_flags(args, &mut asked)?;
    let steps = args.steps.or(file_steps);
    asked.steps = stored.steps;
    let changed = differences(&serde_json::to_value(&stored)?, &serde_json::to_value(&asked)?, "");
    if !changed.is_empty() {
        bail!(
            "{}: --resume continues the run with its own config, and this command asks for another: {}. \
             Leave those flags out (or make them agree), or train into another folder",
            config_path.display(),
            changed.join(", ")
        );
    }
    if let Some(steps) = steps
        && steps < stored.steps
    {
        let have = if done >= stored.steps {
            format!("already has {} steps", stored.steps)
        } else {
            format!("is scheduled for {} steps ({done} done)", stored.steps)
        };
        bail!(
            "{} {have}; --steps {steps} cannot shorten it (its learning-rate schedule is set by its steps). \
             Leave --steps out to finish it, or pass more than {} to extend it",
            args.out.display(),
            stored.steps
        );
    }
    asked.steps = steps.unwrap_or(stored.steps);
    Ok(asked)
}

/// `over`'s keys written into `base`, recursively into objects.
fn merge(base: &mut serde_json::Value, over: &serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, o) => *b = o.clone(),
    }
}

/// The keys whose values differ, as `key stored → asked`.
fn differences(stored: &serde_json::Value, asked: &serde_json::Value, prefix: &str) -> Vec<String> {
    match (stored, asked) {
        (serde_json::Value::Object(s), serde_json::Value::Object(a)) => {
            let mut keys: Vec<&String> = s.keys().chain(a.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter()
                .flat_map(|k| {
                    let null = serde_json::Value::Null;
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    differences(s.get(k).unwrap_or(&null), a.get(k).unwrap_or(&null), &key)
                })
                .collect()
        }
        (s, a) if s == a => Vec::new(),
        (s, a) => vec![format!("`{prefix}` {s} → {a}")],
    }
}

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

pub fn run_eval(args: &EvalArgs) -> Result<()> {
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

#[derive(clap::Args)]
pub struct PredictArgs {
    #[arg(long)]
    pub run: PathBuf,
    /// An RGB PNG.
    #[arg(long)]
    pub image: PathBuf,
    /// Its WoodScape calibration JSON (same size as the image).
    #[arg(long)]
    pub calib: PathBuf,
    /// Output prefix: writes PREFIX.exr (metres) and PREFIX.png (colour-mapped, 0–40 m).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceKind,
}

pub fn run_predict(args: &PredictArgs) -> Result<()> {
    let p = svdist_trainer::inference::predict(&args.run, &args.image, &args.calib, &args.device.device())?;
    let valid = vec![true; p.distance.len()];
    let exr = args.out.with_extension("exr");
    let png = args.out.with_extension("png");
    let bytes = svdist_datasets::writer::encode_distance_exr(p.width, p.height, &p.distance, &valid);
    svdist_camera::write_atomic(&exr, &bytes).with_context(|| format!("writing {}", exr.display()))?;
    let rgb: Vec<u8> = p
        .distance
        .iter()
        .flat_map(|&d| svdist_datasets::preview::distance_colour(d, 40.0))
        .collect();
    let bytes = svdist_datasets::writer::encode_rgb_png(p.width, p.height, &rgb);
    svdist_camera::write_atomic(&png, &bytes).with_context(|| format!("writing {}", png.display()))?;
    println!("{} and {} ({}×{})", exr.display(), png.display(), p.width, p.height);
    Ok(())
}

#[derive(clap::Subcommand)]
pub enum ExperimentCommand {
    /// Train with and without C_t on the train lenses, test on seen and unseen lenses, report.
    Generalisation(GeneralisationArgs),
    /// Camera input (none, ct, rays) × number of training lenses (N, and online) × seeds, tested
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
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceKind,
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

pub fn run_experiment(command: &ExperimentCommand) -> Result<()> {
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
