//! The training loop, for every mode ([`Mode`]: supervised on exact ground truth,
//! self-supervised as the paper, or both): Adam with the paper's step schedule scaled to the run
//! length, samples from a [`SampleSource`] (a dataset on disk, or images rendered while training
//! runs) whose step s depends only on (seed, s) so that `--resume` continues exactly, the next
//! batch prepared on a thread of its own while the step runs, checkpoints written atomically,
//! and a JSON-lines metrics log.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use burn::store::{ModuleSnapshot, SafetensorsStore};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use svdist_camera::write_atomic;
use svdist_datasets::{Dataset, DiskSource, Filter, LoadOptions, SampleSource, Split};

use crate::data::{Item, batch, check_size};
use crate::error::TrainError;
use crate::model::{DistanceNet, ModelConfig};
use crate::self_supervised::{Mode, SelfSupervisedConfig, StepContext, Trainable, step_loss};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    pub model: ModelConfig,
    pub mode: Mode,
    pub self_supervised: SelfSupervisedConfig,
    pub steps: usize,
    pub batch_size: usize,
    /// The paper's 4·10⁻⁴, dropped to `final_learning_rate` after `drop_at` of the run
    /// (the paper: 10⁻⁵ after 7 of 10 epochs).
    pub learning_rate: f64,
    pub final_learning_rate: f64,
    pub drop_at: f64,
    /// The network's input size (multiples of 32); images and calibrations are scaled to it.
    pub width: u32,
    pub height: u32,
    pub seed: u64,
    pub checkpoint_every: usize,
    pub log_every: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            model: ModelConfig::new(),
            mode: Mode::Supervised,
            self_supervised: SelfSupervisedConfig::default(),
            steps: 2000,
            batch_size: 4,
            learning_rate: 4e-4,
            final_learning_rate: 1e-5,
            drop_at: 0.7,
            width: 256,
            height: 192,
            seed: 0,
            checkpoint_every: 250,
            log_every: 10,
        }
    }
}

impl TrainConfig {
    pub fn validate(&self) -> Result<(), TrainError> {
        check_size(self.width, self.height)?;
        let bad = |m: String| Err(TrainError::Config(m));
        if self.steps == 0 || self.batch_size == 0 || self.checkpoint_every == 0 || self.log_every == 0 {
            return bad("steps, batch_size, checkpoint_every and log_every must be positive".into());
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(self.learning_rate) || !positive(self.final_learning_rate) || !(0.0..=1.0).contains(&self.drop_at)
        {
            return bad("learning rates must be positive and drop_at within [0, 1]".into());
        }
        self.model.check().map_err(TrainError::Config)?;
        if self.mode != Mode::Supervised {
            self.self_supervised.check().map_err(TrainError::Config)?;
        }
        Ok(())
    }

    pub fn learning_rate_at(&self, step: usize) -> f64 {
        if (step as f64) < self.drop_at * self.steps as f64 {
            self.learning_rate
        } else {
            self.final_learning_rate
        }
    }
}

/// The run folder's files.
pub struct RunPaths {
    pub root: PathBuf,
}

impl RunPaths {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        RunPaths { root: root.into() }
    }
    pub fn config(&self) -> PathBuf {
        self.root.join("config.json")
    }
    pub fn metrics(&self) -> PathBuf {
        self.root.join("metrics.jsonl")
    }
    pub fn latest(&self) -> PathBuf {
        self.root.join("latest.json")
    }
    pub fn checkpoint(&self, step: usize) -> PathBuf {
        self.root.join("checkpoints").join(format!("step-{step:08}"))
    }
}

/// Which checkpoint is current: written last, atomically, so a kill mid-save leaves the
/// previous one in force.
#[derive(Debug, Serialize, Deserialize)]
struct Latest {
    step: usize,
    checkpoint: String,
}

#[derive(Debug, Serialize, Deserialize)]
struct RunConfig {
    /// The dataset trained on; empty for a run on samples rendered while it trained.
    data: PathBuf,
    /// The sample stream ([`SampleSource::describe`]): a resumed run must continue the same one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source: Option<String>,
    train: TrainConfig,
}

fn json<T: Serialize>(value: &T) -> Vec<u8> {
    let mut v = serde_json::to_vec_pretty(value).expect("plain data serialises");
    v.push(b'\n');
    v
}

fn save_checkpoint(
    run: &RunPaths,
    step: usize,
    trainable: &Trainable,
    optimizer: &burn::optim::ModuleOptimizer,
) -> Result<(), TrainError> {
    let dir = run.checkpoint(step);
    std::fs::create_dir_all(&dir).map_err(|e| TrainError::io(&dir, e))?;
    let safetensors = |module: &dyn Fn(&mut SafetensorsStore) -> Result<(), String>, name: &str| {
        let path = dir.join(name);
        module(&mut SafetensorsStore::from_file(&path).overwrite(true))
            .map_err(|message| TrainError::Checkpoint { path, message })
    };
    safetensors(
        &|store| trainable.net.save_into(store).map_err(|e| e.to_string()),
        "model.safetensors",
    )?;
    if let Some(pose) = &trainable.pose {
        safetensors(
            &|store| pose.save_into(store).map_err(|e| e.to_string()),
            "pose.safetensors",
        )?;
    }
    // burn's own format as well, of everything trained: it keeps the parameter ids that the
    // optimizer state is keyed by, so that a resumed run continues with its Adam moments
    // (safetensors has no place for them).
    let record = dir.join("model.bpk");
    trainable
        .clone()
        .save_file(&record)
        .map_err(|e| TrainError::Checkpoint {
            path: record.clone(),
            message: e.to_string(),
        })?;
    let optim = dir.join("optimizer.bpk");
    let bytes = optimizer.into_bytes().map_err(|e| TrainError::Checkpoint {
        path: optim.clone(),
        message: e.to_string(),
    })?;
    write_atomic(&optim, &bytes).map_err(|e| TrainError::io(&optim, e))?;
    let latest = Latest {
        step,
        checkpoint: format!("checkpoints/step-{step:08}"),
    };
    write_atomic(&run.latest(), &json(&latest)).map_err(|e| TrainError::io(run.latest(), e))?;
    // Keep the two newest checkpoints: the current one and its predecessor.
    if let Ok(list) = std::fs::read_dir(run.root.join("checkpoints")) {
        let mut dirs: Vec<PathBuf> = list.filter_map(|e| e.ok().map(|e| e.path())).collect();
        dirs.sort();
        for old in dirs.iter().rev().skip(2) {
            let _ = std::fs::remove_dir_all(old);
        }
    }
    Ok(())
}

/// Loads the weights of a checkpoint into a freshly built model, refusing one of another
/// architecture.
pub fn load_weights(model: &mut DistanceNet, weights: &Path) -> Result<(), TrainError> {
    if !weights.exists() {
        return Err(TrainError::Checkpoint {
            path: weights.to_owned(),
            message: "no such checkpoint".into(),
        });
    }
    let result = model
        .load_from(&mut legacy_names(SafetensorsStore::from_file(weights)))
        .map_err(|e| TrainError::Checkpoint {
            path: weights.to_owned(),
            message: e.to_string(),
        })?;
    if !result.is_success() || !result.missing.is_empty() || !result.unused.is_empty() {
        return Err(TrainError::Checkpoint {
            path: weights.to_owned(),
            message: format!("a checkpoint of another architecture (or another model config): {result}"),
        });
    }
    Ok(())
}

/// Reads weights written before the encoder and decoders became modules of their own (svdist
/// 0.1's single-decoder network), whose names had no `encoder.` / `distance.` prefix. The
/// patterns match only those old names.
fn legacy_names(store: SafetensorsStore) -> SafetensorsStore {
    store
        .with_key_remapping(r"^stem\.", "encoder.Resnet.stem.")
        .with_key_remapping(r"^stages\.", "encoder.Resnet.stages.")
        .with_key_remapping(r"^decoder\.(\d+)\.up\.", "distance.blocks.$1.up.")
        .with_key_remapping(r"^decoder\.(\d+)\.fuse\.", "distance.blocks.$1.fuse.Conv.")
        .with_key_remapping(r"^head\.", "distance.head.")
}

/// The newest checkpoint of a run: (step, folder).
pub fn latest_checkpoint(run: &Path) -> Result<(usize, PathBuf), TrainError> {
    let paths = RunPaths::new(run);
    let text = std::fs::read(paths.latest()).map_err(|_| TrainError::Checkpoint {
        path: run.to_owned(),
        message: "no checkpoint in this run folder (latest.json is missing); train first".into(),
    })?;
    let latest: Latest = serde_json::from_slice(&text).map_err(|e| TrainError::Checkpoint {
        path: paths.latest(),
        message: e.to_string(),
    })?;
    Ok((latest.step, run.join(latest.checkpoint)))
}

/// The training configuration a run was started with.
pub fn run_config(run: &Path) -> Result<(PathBuf, TrainConfig), TrainError> {
    let rc = read_run_config(run)?;
    Ok((rc.data, rc.train))
}

fn read_run_config(run: &Path) -> Result<RunConfig, TrainError> {
    let path = RunPaths::new(run).config();
    let text = std::fs::read(&path).map_err(|e| TrainError::io(&path, e))?;
    serde_json::from_slice(&text).map_err(|e| TrainError::Checkpoint {
        path: path.clone(),
        message: e.to_string(),
    })
}

pub struct TrainSummary {
    pub steps: usize,
    pub final_loss: f32,
    pub seconds: f64,
}

/// Trains on the train split of `data` into the run folder `run`. With `resume`, continues the
/// run from its newest checkpoint with its stored configuration; without, refuses a folder that
/// already holds a run.
pub fn train(
    data: &Path,
    run: &Path,
    config: &TrainConfig,
    resume: bool,
    device: &Device,
) -> Result<TrainSummary, TrainError> {
    let open = |config: &TrainConfig| Ok(Box::new(disk_source(data, config)?) as Box<dyn SampleSource>);
    train_from(run, config, resume, device, data, open, &MultiProgress::new())
}

/// The train split of a dataset, read at the network's size with what the mode needs.
pub fn disk_source(data: &Path, config: &TrainConfig) -> Result<DiskSource, TrainError> {
    let dataset = Dataset::open(data).map_err(|e| TrainError::Data(e.to_string()))?;
    let entries = dataset.select(&Filter::split(Split::Train));
    if entries.is_empty() {
        return Err(TrainError::Data(format!(
            "{}: no images in the train split",
            data.display()
        )));
    }
    let svdist = dataset.kind == svdist_datasets::DatasetKind::Svdist;
    if config.mode != Mode::SelfSupervised && !svdist {
        return Err(TrainError::Data(format!(
            "{}: a WoodScape layout has no distance ground truth; train it with --mode self-supervised",
            data.display()
        )));
    }
    let options = LoadOptions {
        size: Some((config.width, config.height)),
        neighbours: config.mode != Mode::Supervised,
        semantics: config.model.semantic,
        distance: svdist,
        // The instance map is only needed to find the own car's body (the ego mask).
        instances: svdist,
    };
    let mut source =
        DiskSource::load(&dataset, &entries, &options, config.seed).map_err(|e| TrainError::Data(e.to_string()))?;
    if config.mode != Mode::Supervised {
        // View synthesis needs a neighbouring frame; WoodScape's release has a previous image for
        // some images only.
        let before = source.len();
        let dropped = source.retain(|s| s.previous.is_some() || s.next.is_some());
        if source.is_empty() {
            return Err(TrainError::Data(format!(
                "{}: no train image has a previous or next frame, so there is nothing to synthesise views from",
                data.display()
            )));
        }
        if dropped > 0 {
            eprintln!("{dropped} of {before} train images have no neighbouring frame and are left out");
        }
    }
    Ok(source)
}

/// Trains on the samples of any source into the run folder `run`. `open` builds the source for
/// the configuration in force (a resumed run's stored one); `data` is recorded in the run's
/// config as the dataset trained on (empty for none). The progress bar joins `bars`, so that a
/// caller's own bar (an experiment's) stays above it.
pub fn train_from(
    run: &Path,
    config: &TrainConfig,
    resume: bool,
    device: &Device,
    data: &Path,
    open: impl FnOnce(&TrainConfig) -> Result<Box<dyn SampleSource>, TrainError>,
    bars: &MultiProgress,
) -> Result<TrainSummary, TrainError> {
    let paths = RunPaths::new(run);
    let (config, start) = if resume && paths.latest().exists() {
        let (_, stored) = run_config(run)?;
        let (step, _) = latest_checkpoint(run)?;
        (
            TrainConfig {
                steps: config.steps.max(stored.steps),
                ..stored
            },
            step,
        )
    } else {
        if paths.latest().exists() {
            return Err(TrainError::Config(format!(
                "{} already holds a run; pass --resume to continue it, or choose another folder",
                run.display()
            )));
        }
        (config.clone(), 0)
    };
    config.validate()?;
    let mut source = open(&config)?;
    source.end_at(config.steps);
    let described = source.describe();
    if start > 0 {
        // A dataset may be reached by another path on resume; a rendered stream must be the same.
        let stored = stored_source(run)?;
        let online = |s: &str| s.starts_with("online");
        if stored
            .as_ref()
            .is_some_and(|s| *s != described && (online(s) || online(&described)))
        {
            return Err(TrainError::Config(format!(
                "{}: this run trained on `{}`, not `{described}`; resume it with the same data",
                paths.config().display(),
                stored.unwrap_or_default()
            )));
        }
    }
    std::fs::create_dir_all(run).map_err(|e| TrainError::io(run, e))?;
    write_atomic(
        &paths.config(),
        &json(&RunConfig {
            data: data.to_owned(),
            source: Some(described),
            train: config.clone(),
        }),
    )
    .map_err(|e| TrainError::io(paths.config(), e))?;

    let device = device.clone().autodiff();
    // burn's CPU backend keeps one global generator: the initial weights are reproducible as long
    // as nothing else in the process draws from it while the model is built.
    device.seed(config.seed);
    let mut model = Trainable::new(&config.model, config.mode, &config.self_supervised, &device);
    let mut optimizer = AdamConfig::new().init();
    if start > 0 {
        let dir = run.join(format!("checkpoints/step-{start:08}"));
        let record = dir.join("model.bpk");
        model = model.try_load_file(&record).map_err(|e| TrainError::Checkpoint {
            path: record.clone(),
            message: e.to_string(),
        })?;
        let optim = dir.join("optimizer.bpk");
        let bytes = std::fs::read(&optim).map_err(|e| TrainError::io(&optim, e))?;
        optimizer = optimizer
            .from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
            .map_err(|e| TrainError::Checkpoint {
                path: optim.clone(),
                message: e.to_string(),
            })?;
        truncate_log(&paths.metrics(), start)?;
    }

    let bar = bars.add(ProgressBar::new(config.steps as u64).with_position(start as u64));
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {msg}  [{elapsed_precise} < {eta_precise}]")
            .expect("a valid template"),
    );
    let started = Instant::now();
    let mut final_loss = f32::NAN;
    let mut window = Instant::now();
    // Time the step spent waiting for its batch, over the log window.
    let mut waited = Duration::ZERO;
    let mut log = Vec::new();
    let input = config.model.input();
    // One batch ahead: the next step's samples are read or rendered, and turned into items, while
    // this step trains.
    let (tx, rx) = mpsc::sync_channel::<Result<Vec<Item>, TrainError>>(1);
    let (steps, batch_size) = (config.steps, config.batch_size);
    std::thread::scope(|scope| -> Result<(), TrainError> {
        // Owned here, so that leaving early (an error) closes the queue and the producer ends.
        let rx = rx;
        scope.spawn(move || {
            for step in start..steps {
                let items = source
                    .batch(step, batch_size)
                    .map_err(|e| TrainError::Data(e.to_string()))
                    .and_then(|samples| {
                        samples
                            .into_par_iter()
                            .map(|s| Item::from_sample(s, input))
                            .collect::<Result<Vec<Item>, TrainError>>()
                    });
                let failed = items.is_err();
                if tx.send(items).is_err() || failed {
                    break;
                }
            }
        });
        for step in start..config.steps {
            let asked = Instant::now();
            let items = rx
                .recv()
                .map_err(|_| TrainError::Data(format!("the sample source stopped before step {step}")))??;
            waited += asked.elapsed();
            let picked: Vec<&Item> = items.iter().collect();
            let b = batch(&picked, &device);
            let context = StepContext {
                mode: config.mode,
                ss: &config.self_supervised,
                seed: config.seed,
                step,
            };
            let step_loss = step_loss(&model, &picked, b, &context, &device)?;
            let loss = step_loss.total;
            let value = scalar(loss.clone())?;
            if !value.is_finite() {
                return Err(TrainError::Data(format!("the loss became {value} at step {step}")));
            }
            final_loss = value;
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optimizer.step(config.learning_rate_at(step), model, grads);
            let done = step + 1;
            if done % config.log_every == 0 || done == config.steps {
                let elapsed = window.elapsed().as_secs_f64();
                let per_s = (config.log_every * config.batch_size) as f64 / elapsed;
                let wait_share = waited.as_secs_f64() / elapsed;
                window = Instant::now();
                waited = Duration::ZERO;
                bar.set_message(format!("loss {value:.4}  {per_s:.1} img/s"));
                let mut line = serde_json::json!({
                    "step": done,
                    "loss": value,
                    "lr": config.learning_rate_at(step),
                    "images_per_s": per_s,
                    "data_wait_share": wait_share,
                });
                for (name, part) in &step_loss.parts {
                    line[*name] = serde_json::json!(scalar(part.clone())?);
                }
                log.push(line);
            }
            if done % config.checkpoint_every == 0 || done == config.steps {
                append_log(&paths.metrics(), &log)?;
                log.clear();
                save_checkpoint(&paths, done, &model, &optimizer)?;
            }
            bar.set_position(done as u64);
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    bars.remove(&bar);
    Ok(TrainSummary {
        steps: config.steps,
        final_loss,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The sample stream a run was started on, where its config records one.
fn stored_source(run: &Path) -> Result<Option<String>, TrainError> {
    Ok(read_run_config(run)?.source)
}

fn scalar(t: Tensor<1>) -> Result<f32, TrainError> {
    t.into_data()
        .try_to_vec::<f32>()
        .map_err(|e| TrainError::Data(format!("{e:?}")))
        .map(|v| v[0])
}

fn append_log(path: &Path, lines: &[serde_json::Value]) -> Result<(), TrainError> {
    let mut text = std::fs::read_to_string(path).unwrap_or_default();
    for l in lines {
        text.push_str(&l.to_string());
        text.push('\n');
    }
    write_atomic(path, text.as_bytes()).map_err(|e| TrainError::io(path, e))
}

/// Drops log lines past the checkpoint a resumed run continues from.
fn truncate_log(path: &Path, step: usize) -> Result<(), TrainError> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let kept: String = text
        .lines()
        .filter(|l| {
            serde_json::from_str::<serde_json::Value>(l)
                .ok()
                .and_then(|v| v["step"].as_u64())
                .is_some_and(|s| s as usize <= step)
        })
        .flat_map(|l| [l, "\n"])
        .collect();
    write_atomic(path, kept.as_bytes()).map_err(|e| TrainError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_drops_once() {
        let c = TrainConfig {
            steps: 100,
            ..Default::default()
        };
        assert_eq!(c.learning_rate_at(69), 4e-4);
        assert_eq!(c.learning_rate_at(70), 1e-5);
    }
}
