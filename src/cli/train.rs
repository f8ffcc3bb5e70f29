//! `svdist train`: the distance network, supervised, self-supervised or both.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use svdist_datasets::online::{OnlineConfig, OnlineSource};
use svdist_datasets::{GenerateConfig, Overrides, Preset, SampleSource};
use svdist_trainer::DeviceKind;
use svdist_trainer::model::CameraInput;
use svdist_trainer::self_supervised::Mode;
use svdist_trainer::training::{TrainConfig, latest_checkpoint, run_config, train, train_from};

use super::objective::ObjectiveArgs;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraInputArg {
    /// Zeros: the baseline.
    None,
    /// The camera geometry tensor C_t.
    Ct,
    /// C_t exactly as the paper defines it (one map at the input size, resized to each scale).
    CtPaper,
    /// The exact unit ray of each pixel.
    Rays,
}

impl From<CameraInputArg> for CameraInput {
    fn from(c: CameraInputArg) -> CameraInput {
        match c {
            CameraInputArg::None => CameraInput::None,
            CameraInputArg::Ct => CameraInput::Ct,
            CameraInputArg::CtPaper => CameraInput::CtPaper,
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

pub fn run(args: &TrainArgs) -> Result<()> {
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
                let source = OnlineSource::new(online)?;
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
