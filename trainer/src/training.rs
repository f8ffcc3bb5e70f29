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

use crate::checkpoint::{
    Checkpoint, MODEL_RECORD, MODEL_SAFETENSORS, ModelMetadata, OPTIMIZER_RECORD, POSE_SAFETENSORS, SequentialIds,
    canonical_pack, canonical_safetensors, decode, newest_intact, remove_stale_temporaries, verify_file,
    write_checkpoint,
};
use crate::data::{Item, batch, check_size};
use crate::error::TrainError;
use crate::model::{DistanceNet, ModelConfig, SIZE_MULTIPLE};
use crate::runtime;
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

/// Bounds on a training config's numbers: far beyond any sensible run, and small enough that
/// nothing overflows or asks for absurd memory.
pub const MAX_STEPS: usize = 100_000_000;
pub const MAX_BATCH_SIZE: usize = 4096;
/// The network's input size, per side.
pub const MAX_SIZE: u32 = 8192;
/// Pixels in one batch (batch_size × width × height).
pub const MAX_BATCH_PIXELS: u64 = 1 << 27;

impl TrainConfig {
    /// Refuses a config that cannot train, naming the key at fault.
    pub fn validate(&self) -> Result<(), TrainError> {
        self.check().map_err(TrainError::Config)
    }

    fn check(&self) -> Result<(), String> {
        let count = |key: &str, v: usize, max: usize| {
            if v == 0 || v > max {
                Err(format!("`{key}` = {v}: must be between 1 and {max}"))
            } else {
                Ok(())
            }
        };
        count("steps", self.steps, MAX_STEPS)?;
        count("batch_size", self.batch_size, MAX_BATCH_SIZE)?;
        for (key, v) in [
            ("checkpoint_every", self.checkpoint_every),
            ("log_every", self.log_every),
        ] {
            if v == 0 {
                return Err(format!("`{key}` = 0: must be at least 1"));
            }
        }
        for (key, v) in [
            ("learning_rate", self.learning_rate),
            ("final_learning_rate", self.final_learning_rate),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err(format!("`{key}` = {v}: must be a number in (0, 1]"));
            }
        }
        if !(0.0..=1.0).contains(&self.drop_at) {
            return Err(format!("`drop_at` = {}: must lie within [0, 1]", self.drop_at));
        }
        for (key, v) in [("width", self.width), ("height", self.height)] {
            if v == 0 || !v.is_multiple_of(SIZE_MULTIPLE) || v > MAX_SIZE {
                return Err(format!(
                    "`{key}` = {v}: the network size must be a positive multiple of {SIZE_MULTIPLE}, at most {MAX_SIZE}"
                ));
            }
        }
        check_size(self.width, self.height).map_err(|e| e.to_string())?;
        let pixels = self.batch_size as u64 * u64::from(self.width) * u64::from(self.height);
        if pixels > MAX_BATCH_PIXELS {
            return Err(format!(
                "`batch_size` × `width` × `height` = {} × {} × {} = {pixels} pixels per batch, more than {MAX_BATCH_PIXELS}",
                self.batch_size, self.width, self.height
            ));
        }
        self.model.check()?;
        if self.mode != Mode::Supervised {
            self.self_supervised.check()?;
        }
        Ok(())
    }

    /// A training config from JSON text (the fields of `TrainConfig`, each optional), checked by
    /// [`validate`](Self::validate). Every error starts with `origin` (the file it came from) and
    /// names the key at fault.
    pub fn from_json(text: &str, origin: &Path) -> Result<TrainConfig, TrainError> {
        let config: TrainConfig =
            parse_json(text).map_err(|m| TrainError::Config(format!("{}: {m}", origin.display())))?;
        config
            .check()
            .map_err(|m| TrainError::Config(format!("{}: {m}", origin.display())))?;
        Ok(config)
    }

    /// [`from_json`](Self::from_json) of a file.
    pub fn load(path: &Path) -> Result<TrainConfig, TrainError> {
        let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
        TrainConfig::from_json(&text, path)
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
    /// Every checkpoint of the run written since has a `checksums.json`, so one without is
    /// damaged. Absent (false) in runs written before checksums existed.
    #[serde(default)]
    checksums: bool,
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

/// Reads JSON into `T`; an error names the key at fault where one is (`model.base_channels`),
/// found by reading each key alone: every level of a training config has defaults, so a key that
/// fails alone is the one that fails the whole.
pub(crate) fn parse_json<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    let e = match serde_json::from_str::<T>(text) {
        Ok(v) => return Ok(v),
        Err(e) => e,
    };
    let key = serde_json::from_str::<serde_json::Value>(text)
        .ok()
        .and_then(|root| culprit::<T>(&root, &mut Vec::new()));
    Err(match key {
        Some(key) => format!("`{key}`: {e}"),
        None => e.to_string(),
    })
}

fn culprit<T: serde::de::DeserializeOwned>(root: &serde_json::Value, path: &mut Vec<String>) -> Option<String> {
    let node = path.iter().try_fold(root, |n, k| n.get(k))?;
    for (key, value) in node.as_object()? {
        path.push(key.clone());
        let alone = path
            .iter()
            .rev()
            .fold(value.clone(), |inner, k| serde_json::json!({ k.as_str(): inner }));
        // A probe that only lacks a required sibling (`data` beside `train`) is not this key's fault.
        let fails = serde_json::from_value::<T>(alone).is_err_and(|e| !e.to_string().starts_with("missing field"));
        if fails {
            let deeper = if value.is_object() {
                culprit::<T>(root, path)
            } else {
                None
            };
            return Some(deeper.unwrap_or_else(|| path.join(".")));
        }
        path.pop();
    }
    None
}

/// The bytes of a module as safetensors with `metadata` added to burn's, in canonical order.
fn safetensors_bytes<M: ModuleSnapshot>(
    module: &M,
    metadata: &[(&str, String)],
    path: &Path,
) -> Result<Vec<u8>, TrainError> {
    let failed = |message: String| TrainError::Checkpoint {
        path: path.to_owned(),
        message,
    };
    let mut store = SafetensorsStore::from_bytes(None);
    for (key, value) in metadata {
        store = store.metadata(*key, value.as_str());
    }
    module.save_into(&mut store).map_err(|e| failed(e.to_string()))?;
    let bytes = store.get_bytes().map_err(|e| failed(e.to_string()))?;
    canonical_safetensors(&bytes).map_err(failed)
}

/// `model.safetensors`' bytes: the distance network's weights under burn's names, with the
/// [`ModelMetadata`] of `config` (the network's config and input size) in `__metadata__`, in
/// canonical order (the same network gives the same bytes). `path` names the file in errors.
pub fn model_safetensors(net: &DistanceNet, config: &TrainConfig, path: &Path) -> Result<Vec<u8>, TrainError> {
    let meta = ModelMetadata::new(&config.model, config.width, config.height);
    safetensors_bytes(net, &meta.entries(), path)
}

fn save_checkpoint(
    run: &RunPaths,
    step: usize,
    config: &TrainConfig,
    trainable: &Trainable,
    optimizer: &burn::optim::ModuleOptimizer,
) -> Result<(), TrainError> {
    let dir = run.checkpoint(step);
    let mut files = vec![(
        MODEL_SAFETENSORS,
        model_safetensors(&trainable.net, config, &dir.join(MODEL_SAFETENSORS))?,
    )];
    if let Some(pose) = &trainable.pose {
        files.push((
            POSE_SAFETENSORS,
            safetensors_bytes(pose, &[], &dir.join(POSE_SAFETENSORS))?,
        ));
    }
    // burn's own format as well, of everything trained: it keeps the parameter ids that the
    // optimizer state is keyed by, so that a resumed run continues with its Adam moments
    // (safetensors has no place for them).
    let pack = |name: &str, bytes: Result<burn::tensor::Bytes, burn::store::RecordError>| {
        bytes
            .map_err(|e| e.to_string())
            .and_then(|b| canonical_pack(b.to_vec()))
            .map_err(|message| TrainError::Checkpoint {
                path: dir.join(name),
                message,
            })
    };
    let record = pack(MODEL_RECORD, trainable.clone().into_record().into_bytes())?;
    files.push((MODEL_RECORD, record));
    files.push((OPTIMIZER_RECORD, pack(OPTIMIZER_RECORD, optimizer.into_bytes())?));
    write_checkpoint(&dir, &files)?;
    remove_stale_temporaries(&run.root);
    let latest = Latest {
        step,
        checkpoint: format!("checkpoints/step-{step:08}"),
        checksums: true,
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
/// architecture, and one that does not match its SHA-256 in the `checksums.json` beside it.
pub fn load_weights(model: &mut DistanceNet, weights: &Path) -> Result<(), TrainError> {
    let bytes = match std::fs::read(weights) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(TrainError::Checkpoint {
                path: weights.to_owned(),
                message: "no such checkpoint".into(),
            });
        }
        Err(e) => return Err(TrainError::io(weights, e)),
    };
    verify_file(weights, &bytes)?;
    load_weights_from(model, bytes, weights)
}

/// [`load_weights`] of bytes already read (and checked); `path` names them in errors.
pub(crate) fn load_weights_from(model: &mut DistanceNet, bytes: Vec<u8>, path: &Path) -> Result<(), TrainError> {
    let result = decode(path, || {
        model
            .load_from(&mut legacy_names(SafetensorsStore::from_bytes(Some(bytes))))
            .map_err(|e| e.to_string())
    })?;
    if !result.is_success() || !result.missing.is_empty() || !result.unused.is_empty() {
        return Err(TrainError::Checkpoint {
            path: path.to_owned(),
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

fn read_latest(run: &Path) -> Result<Latest, TrainError> {
    let paths = RunPaths::new(run);
    let text = std::fs::read(paths.latest()).map_err(|_| TrainError::Checkpoint {
        path: run.to_owned(),
        message: "no checkpoint in this run folder (latest.json is missing); train first".into(),
    })?;
    let failed = |message: String| TrainError::Checkpoint {
        path: paths.latest(),
        message,
    };
    let text = std::str::from_utf8(&text).map_err(|_| failed("not UTF-8 text".into()))?;
    let latest: Latest = parse_json(text).map_err(failed)?;
    let expected = format!("checkpoints/step-{:08}", latest.step);
    if latest.step == 0 || latest.checkpoint != expected {
        return Err(failed(format!(
            "`checkpoint` is `{}` for `step` {}; expected `{expected}` (a step of at least 1)",
            latest.checkpoint, latest.step
        )));
    }
    Ok(latest)
}

/// The checkpoint `latest.json` names: (step, folder). It is not read; loads go through
/// [`intact_checkpoint`].
pub fn latest_checkpoint(run: &Path) -> Result<(usize, PathBuf), TrainError> {
    let latest = read_latest(run)?;
    Ok((latest.step, run.join(latest.checkpoint)))
}

/// The newest intact checkpoint of a run, read: the one `latest.json` names if every file of it
/// matches its SHA-256, otherwise the newest earlier one that does (each damaged file and the
/// fallback are reported on stderr). With none intact, the error names the damaged file.
pub fn intact_checkpoint(run: &Path) -> Result<Checkpoint, TrainError> {
    let latest = read_latest(run)?;
    newest_intact(
        &run.join("checkpoints"),
        latest.step,
        &run.join(&latest.checkpoint),
        latest.checksums,
    )
}

/// A checkpoint's distance network, on `device`.
pub fn checkpoint_model(
    checkpoint: &Checkpoint,
    config: &ModelConfig,
    device: &Device,
) -> Result<DistanceNet, TrainError> {
    let mut model = config.init(device);
    let bytes = checkpoint.file(MODEL_SAFETENSORS)?.to_vec();
    load_weights_from(&mut model, bytes, &checkpoint.dir.join(MODEL_SAFETENSORS))?;
    Ok(model)
}

/// The training configuration a run was started with, checked ([`TrainConfig::validate`]);
/// errors name `config.json`.
pub fn run_config(run: &Path) -> Result<(PathBuf, TrainConfig), TrainError> {
    let rc = read_run_config(run)?;
    Ok((rc.data, rc.train))
}

fn read_run_config(run: &Path) -> Result<RunConfig, TrainError> {
    let path = RunPaths::new(run).config();
    let text = std::fs::read(&path).map_err(|e| TrainError::io(&path, e))?;
    let failed = |message: String| TrainError::Checkpoint {
        path: path.clone(),
        message,
    };
    let text = std::str::from_utf8(&text).map_err(|_| failed("not UTF-8 text".into()))?;
    // An error is reported against the file as written, not the filled-in text.
    let rc: RunConfig =
        parse_json(&with_legacy_keys(text)).map_err(|e| failed(parse_json::<RunConfig>(text).err().unwrap_or(e)))?;
    rc.train.check().map_err(|m| failed(format!("in `train`: {m}")))?;
    Ok(rc)
}

/// A stored run config with the keys added since it was written filled in as they were then
/// ([`crate::self_supervised::legacy_run_config`]); text that needs none, or is not JSON, as it is.
fn with_legacy_keys(text: &str) -> std::borrow::Cow<'_, str> {
    let Ok(mut root) = serde_json::from_str::<serde_json::Value>(text) else {
        return text.into();
    };
    let filled = root
        .get_mut("train")
        .and_then(|t| t.get_mut("self_supervised"))
        .and_then(|s| s.as_object_mut())
        .is_some_and(crate::self_supervised::legacy_run_config);
    if filled {
        serde_json::to_string_pretty(&root)
            .expect("plain data serialises")
            .into()
    } else {
        text.into()
    }
}

pub struct TrainSummary {
    /// The run's steps, all told.
    pub steps: usize,
    /// The steps this call trained (0: the run was complete already).
    pub trained: usize,
    /// The loss at the last step (for a complete run, as logged).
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
    let dataset = Dataset::open(data)?;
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
    let mut source = DiskSource::load(&dataset, &entries, &options, config.seed)?;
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
    runtime::retain_freed_memory();
    let paths = RunPaths::new(run);
    let (config, checkpoint) = if resume && paths.latest().exists() {
        let (_, stored) = run_config(run)?;
        remove_stale_temporaries(run);
        if let Ok(list) = std::fs::read_dir(run.join("checkpoints")) {
            for entry in list.filter_map(|e| e.ok()) {
                remove_stale_temporaries(&entry.path());
            }
        }
        let checkpoint = intact_checkpoint(run)?;
        (
            TrainConfig {
                steps: config.steps.max(stored.steps),
                ..stored
            },
            Some(checkpoint),
        )
    } else {
        if paths.latest().exists() {
            return Err(TrainError::Config(format!(
                "{} already holds a run; pass --resume to continue it, or choose another folder",
                run.display()
            )));
        }
        (config.clone(), None)
    };
    config.validate()?;
    let start = checkpoint.as_ref().map_or(0, |c| c.step);
    if start >= config.steps {
        // Nothing left to train: the run is complete. Nothing is written.
        return Ok(TrainSummary {
            steps: start,
            trained: 0,
            final_loss: logged_loss(&paths.metrics(), start).unwrap_or(f32::NAN),
            seconds: 0.0,
        });
    }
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
    let run_config = json(&RunConfig {
        data: data.to_owned(),
        source: Some(described),
        train: config.clone(),
    });
    // A resumed run's config is rewritten only where it changed (more steps asked for).
    if std::fs::read(paths.config()).ok().as_deref() != Some(run_config.as_slice()) {
        write_atomic(&paths.config(), &run_config).map_err(|e| TrainError::io(paths.config(), e))?;
    }

    let device = device.clone().autodiff();
    // burn's CPU backend keeps one global generator: the initial weights are reproducible as long
    // as nothing else in the process draws from it while the model is built.
    device.seed(config.seed);
    let mut model =
        Trainable::new(&config.model, config.mode, &config.self_supervised, &device).map(&mut SequentialIds::default());
    let mut optimizer = AdamConfig::new().init();
    if let Some(checkpoint) = &checkpoint {
        let record_path = checkpoint.dir.join(MODEL_RECORD);
        let record = checkpoint.file(MODEL_RECORD)?.to_vec();
        model = decode(&record_path, || {
            burn::store::ModuleRecord::from_bytes(burn::tensor::Bytes::from_bytes_vec(record))
                .and_then(|r| model.try_load_record(r))
                .map_err(|e| e.to_string())
        })?;
        let optim_path = checkpoint.dir.join(OPTIMIZER_RECORD);
        let bytes = checkpoint.file(OPTIMIZER_RECORD)?.to_vec();
        optimizer = decode(&optim_path, || {
            optimizer
                .from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
                .map_err(|e| e.to_string())
        })?;
        truncate_log(&paths.metrics(), start)?;
    }
    drop(checkpoint);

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
                    .map_err(TrainError::from)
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
            let lr = config.learning_rate_at(step);
            let current = model;
            let (trained, step_loss, value) = runtime::on_workers(|| -> Result<_, TrainError> {
                let step_loss = step_loss(&current, &picked, b, &context, &device)?;
                let value = scalar(step_loss.total.clone())?;
                if !value.is_finite() {
                    return Err(TrainError::Data(format!("the loss became {value} at step {step}")));
                }
                let grads = GradientsParams::from_grads(step_loss.total.backward(), &current);
                Ok((optimizer.step(lr, current, grads), step_loss, value))
            })?;
            model = trained;
            final_loss = value;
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
                save_checkpoint(&paths, done, &config, &model, &optimizer)?;
            }
            bar.set_position(done as u64);
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    bars.remove(&bar);
    Ok(TrainSummary {
        steps: config.steps,
        trained: config.steps - start,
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

/// The loss the metrics log holds for `step`.
fn logged_loss(path: &Path, step: usize) -> Option<f32> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["step"].as_u64() == Some(step as u64))
        .find_map(|v| v["loss"].as_f64())
        .map(|l| l as f32)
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

    #[test]
    fn a_run_config_from_before_the_pyramid_resumes_with_one_level() {
        let dir = tempfile::tempdir().unwrap();
        let mut stored = serde_json::to_value(RunConfig {
            data: "data".into(),
            source: None,
            train: TrainConfig::default(),
        })
        .unwrap();
        stored["train"]["self_supervised"]
            .as_object_mut()
            .unwrap()
            .remove("pyramid");
        let text = serde_json::to_string_pretty(&stored).unwrap();
        std::fs::write(dir.path().join("config.json"), &text).unwrap();
        let (_, config) = run_config(dir.path()).unwrap();
        assert_eq!(config.self_supervised.pyramid, 1);
        assert_eq!(TrainConfig::default().self_supervised.pyramid, 3);
        assert!(matches!(
            with_legacy_keys("{\"train\": 1"),
            std::borrow::Cow::Borrowed(_)
        ));
        // A bad value in a legacy file is named as the file has it.
        stored["train"]["steps"] = "many".into();
        let text = serde_json::to_string_pretty(&stored).unwrap();
        std::fs::write(dir.path().join("config.json"), &text).unwrap();
        let line = 1 + text.lines().position(|l| l.contains("\"steps\"")).unwrap();
        let e = run_config(dir.path()).unwrap_err().to_string();
        assert!(e.contains("`train.steps`") && e.contains("config.json"), "{e}");
        assert!(e.contains(&format!("line {line} ")), "not the file's line {line}: {e}");
    }
}
