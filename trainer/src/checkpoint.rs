//! Checkpoint files on disk: every file is built in memory and written atomically, byte for byte
//! the same for the same run (parameter ids are numbered in module order, the safetensors header
//! and the optimizer record are put in a canonical order), and a checkpoint folder's
//! `checksums.json` records the SHA-256 of each of its files. Every load reads the files once,
//! checks them against those sums and, where one is damaged, falls back to the previous intact
//! checkpoint, saying so on stderr.
//!
//! Checkpoints written before the sums existed (no `checksums.json`, and a `latest.json` without
//! `"checksums": true`) still load, unverified, with a note on stderr.
//!
//! `model.safetensors` carries in its `__metadata__` what rebuilds the network elsewhere
//! ([`ModelMetadata`]: the model config, the input size and normalisation, the output's range),
//! so that `bench/torch/svdistnet.py` loads it into PyTorch without the run folder. Files written
//! before it existed have none, and still load.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::module::{ModuleMapper, Param, ParamId};
use burn::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use svdist_camera::write_atomic;

use crate::camera_input::{CT_CHANNELS, SCALES};
use crate::data::normalise;
use crate::error::TrainError;
use crate::model::{CLASSES, LOGIT_OFFSET, MAX_DISTANCE, MIN_DISTANCE, ModelConfig, SIZE_MULTIPLE};

/// The weights, for other tools.
pub const MODEL_SAFETENSORS: &str = "model.safetensors";
/// The pose network's weights (`--pose net`).
pub const POSE_SAFETENSORS: &str = "pose.safetensors";
/// burn's record of everything trained, with the parameter ids the optimizer state is keyed by.
pub const MODEL_RECORD: &str = "model.bpk";
/// The Adam state.
pub const OPTIMIZER_RECORD: &str = "optimizer.bpk";
/// The SHA-256 of every other file of the folder.
pub const CHECKSUMS: &str = "checksums.json";

/// The files a checkpoint folder may hold, besides [`CHECKSUMS`].
pub const FILES: [&str; 4] = [MODEL_SAFETENSORS, POSE_SAFETENSORS, MODEL_RECORD, OPTIMIZER_RECORD];

/// Files of the run folder itself.
const RUN_FILES: [&str; 3] = ["latest.json", "config.json", "metrics.jsonl"];

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Checksums {
    algorithm: String,
    /// File name → lowercase hex SHA-256.
    files: BTreeMap<String, String>,
}

const ALGORITHM: &str = "sha256";

/// The lowercase hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

fn json<T: Serialize>(value: &T) -> Vec<u8> {
    let mut v = serde_json::to_vec_pretty(value).expect("plain data serialises");
    v.push(b'\n');
    v
}

/// Writes the files of a checkpoint into `dir`, each atomically, then their `checksums.json`
/// (also atomically), which is what makes the folder a checkpoint. A stale `checksums.json`
/// (a folder written again) is removed first, so that no moment holds new files under old sums
/// that could pass for a checkpoint of the other kind.
pub fn write_checkpoint(dir: &Path, files: &[(&str, Vec<u8>)]) -> Result<(), TrainError> {
    std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    remove_stale_temporaries(dir);
    let sums = dir.join(CHECKSUMS);
    match std::fs::remove_file(&sums) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(TrainError::io(&sums, e)),
    }
    let mut checksums = Checksums {
        algorithm: ALGORITHM.into(),
        files: BTreeMap::new(),
    };
    for (name, bytes) in files {
        let path = dir.join(name);
        write_atomic(&path, bytes).map_err(|e| TrainError::io(&path, e))?;
        checksums.files.insert((*name).to_owned(), sha256_hex(bytes));
    }
    write_atomic(&sums, &json(&checksums)).map_err(|e| TrainError::io(&sums, e))
}

/// A checkpoint as read: its step, its folder and its files' bytes, checked against
/// `checksums.json` unless it predates them.
#[derive(Debug)]
pub struct Checkpoint {
    pub step: usize,
    pub dir: PathBuf,
    /// Whether the files were checked against `checksums.json` (false: a checkpoint written
    /// before svdist recorded checksums).
    pub verified: bool,
    files: BTreeMap<String, Vec<u8>>,
}

impl Checkpoint {
    /// The bytes of one of its files, or an error naming the file if the checkpoint has none.
    pub fn file(&self, name: &str) -> Result<&[u8], TrainError> {
        self.files
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| TrainError::Checkpoint {
                path: self.dir.join(name),
                message: "missing from this checkpoint".into(),
            })
    }

    pub fn has(&self, name: &str) -> bool {
        self.files.contains_key(name)
    }
}

/// What is wrong with a checkpoint folder: the file, and how.
#[derive(Debug)]
struct Damage {
    path: PathBuf,
    message: String,
}

impl Damage {
    fn new(path: PathBuf, message: impl Into<String>) -> Self {
        Damage {
            path,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

/// Reads and checks the checkpoint in `dir`. `require_checksums`: a folder without
/// `checksums.json` is damaged (a run that has recorded checksums since) rather than an old one.
fn read_checkpoint(dir: &Path, step: usize, require_checksums: bool) -> Result<Checkpoint, Damage> {
    let sums_path = dir.join(CHECKSUMS);
    let sums = match std::fs::read(&sums_path) {
        Ok(bytes) => Some(parse_checksums(&bytes).map_err(|m| Damage::new(sums_path.clone(), m))?),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(Damage::new(sums_path, format!("unreadable: {e}"))),
    };
    let mut files = BTreeMap::new();
    match sums {
        Some(sums) => {
            for (name, expected) in &sums.files {
                let path = dir.join(name);
                let bytes = std::fs::read(&path).map_err(|e| {
                    let what = if e.kind() == std::io::ErrorKind::NotFound {
                        "missing, though checksums.json lists it".to_owned()
                    } else {
                        format!("unreadable: {e}")
                    };
                    Damage::new(path.clone(), what)
                })?;
                if sha256_hex(&bytes) != *expected {
                    return Err(Damage::new(
                        path,
                        "does not match its SHA-256 in checksums.json: the file is damaged",
                    ));
                }
                files.insert(name.clone(), bytes);
            }
            Ok(Checkpoint {
                step,
                dir: dir.to_owned(),
                verified: true,
                files,
            })
        }
        None if require_checksums => Err(Damage::new(
            sums_path,
            "missing (this run records checksums for every checkpoint)",
        )),
        None => {
            for name in FILES {
                let path = dir.join(name);
                match std::fs::read(&path) {
                    Ok(bytes) => {
                        files.insert(name.to_owned(), bytes);
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(Damage::new(path, format!("unreadable: {e}"))),
                }
            }
            if !files.contains_key(MODEL_SAFETENSORS) {
                return Err(Damage::new(dir.join(MODEL_SAFETENSORS), "missing"));
            }
            Ok(Checkpoint {
                step,
                dir: dir.to_owned(),
                verified: false,
                files,
            })
        }
    }
}

fn parse_checksums(bytes: &[u8]) -> Result<Checksums, String> {
    let sums: Checksums = serde_json::from_slice(bytes).map_err(|e| format!("not a valid checksum list: {e}"))?;
    if sums.algorithm != ALGORITHM {
        return Err(format!("`algorithm` is `{}`, expected `{ALGORITHM}`", sums.algorithm));
    }
    for (name, sum) in &sums.files {
        if !FILES.contains(&name.as_str()) {
            return Err(format!("`files` names `{name}`, which is not a checkpoint file"));
        }
        if sum.len() != 64 || !sum.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)) {
            return Err(format!("`files.{name}` is not a hex SHA-256"));
        }
    }
    Ok(sums)
}

/// The step of a `step-NNNNNNNN` folder name.
pub fn folder_step(name: &str) -> Option<usize> {
    let digits = name.strip_prefix("step-")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The newest intact checkpoint, starting from the one `latest.json` names (`newest`, whose
/// folder is `dir`), then each older one in `checkpoints`. Every damaged one is reported on
/// stderr, and so is the fallback; with none intact, the error names the damaged file of the
/// newest.
pub(crate) fn newest_intact(
    checkpoints: &Path,
    newest: usize,
    dir: &Path,
    require_checksums: bool,
) -> Result<Checkpoint, TrainError> {
    let mut candidates: Vec<(usize, PathBuf, bool)> = vec![(newest, dir.to_owned(), require_checksums)];
    if let Ok(list) = std::fs::read_dir(checkpoints) {
        let mut older: Vec<(usize, PathBuf)> = list
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let step = folder_step(e.file_name().to_str()?)?;
                (step < newest && e.path().is_dir()).then(|| (step, e.path()))
            })
            .collect();
        older.sort_by_key(|o| std::cmp::Reverse(o.0));
        candidates.extend(older.into_iter().map(|(s, p)| (s, p, false)));
    }
    let mut first: Option<Damage> = None;
    for (step, dir, require) in candidates {
        match read_checkpoint(&dir, step, require) {
            Ok(c) => {
                if first.is_some() {
                    eprintln!(
                        "falling back to the previous intact checkpoint, step {step} ({})",
                        dir.display()
                    );
                }
                if !c.verified {
                    eprintln!(
                        "note: {} has no checksums.json (written before svdist recorded checksums); \
                         loading it unverified",
                        dir.display()
                    );
                }
                return Ok(c);
            }
            Err(damage) => {
                eprintln!("damaged checkpoint: {damage}");
                first.get_or_insert(damage);
            }
        }
    }
    let damage = first.expect("at least the newest checkpoint was tried");
    Err(TrainError::Checkpoint {
        path: damage.path,
        message: format!("{}; no earlier intact checkpoint is left", damage.message),
    })
}

/// Checks one file against the `checksums.json` beside it, where there is one.
pub fn verify_file(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else {
        return Ok(());
    };
    let sums_path = dir.join(CHECKSUMS);
    let Ok(text) = std::fs::read(&sums_path) else {
        return Ok(());
    };
    let sums = parse_checksums(&text).map_err(|message| TrainError::Checkpoint {
        path: sums_path.clone(),
        message,
    })?;
    match sums.files.get(name) {
        Some(expected) if *expected == sha256_hex(bytes) => Ok(()),
        Some(_) => Err(TrainError::Checkpoint {
            path: path.to_owned(),
            message: "does not match its SHA-256 in checksums.json: the file is damaged".into(),
        }),
        None => Ok(()),
    }
}

/// Runs a decoder of untrusted bytes, turning a panic inside it into an error naming the file.
pub(crate) fn decode<T>(path: &Path, f: impl FnOnce() -> Result<T, String>) -> Result<T, TrainError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(message)) => Err(TrainError::Checkpoint {
            path: path.to_owned(),
            message,
        }),
        Err(_) => Err(TrainError::Checkpoint {
            path: path.to_owned(),
            message: "not a readable checkpoint file".into(),
        }),
    }
}

/// safetensors' header in a canonical form: its JSON with sorted keys (burn builds the
/// `__metadata__` map from a hash map, whose order changes from run to run), padded with spaces
/// to a multiple of 8 bytes as safetensors pads it. The tensor data is untouched.
pub fn canonical_safetensors(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let bad = || "not a safetensors file".to_owned();
    let len: [u8; 8] = bytes.get(..8).ok_or_else(bad)?.try_into().map_err(|_| bad())?;
    let n = usize::try_from(u64::from_le_bytes(len)).map_err(|_| bad())?;
    let end = 8usize.checked_add(n).ok_or_else(bad)?;
    let header = bytes.get(8..end).ok_or_else(bad)?;
    let mut map: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(header).map_err(|e| format!("a safetensors header that is not JSON: {e}"))?;
    if let Some(meta) = map.get_mut("__metadata__") {
        let sorted: BTreeMap<String, serde_json::Value> =
            serde_json::from_value(meta.take()).map_err(|e| format!("safetensors metadata: {e}"))?;
        *meta = serde_json::to_value(sorted).map_err(|e| e.to_string())?;
    }
    let mut text = serde_json::to_vec(&map).map_err(|e| e.to_string())?;
    text.resize(text.len().div_ceil(8) * 8, b' ');
    let mut out = Vec::with_capacity(8 + text.len() + bytes.len() - end);
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(&text);
    out.extend_from_slice(&bytes[end..]);
    Ok(out)
}

/// safetensors `__metadata__` key: the model config as JSON, in the form of `config.json`'s
/// `train.model` (`ModelConfig`'s serde form).
pub const META_MODEL_CONFIG: &str = "svdist.model_config";
/// safetensors `__metadata__` key: the input the network was trained at ([`InputSpec`], JSON).
pub const META_INPUT: &str = "svdist.input";
/// safetensors `__metadata__` key: what the network returns ([`OutputSpec`], JSON).
pub const META_OUTPUT: &str = "svdist.output";
/// safetensors `__metadata__` key: the version of svdist's keys ([`METADATA_VERSION`]).
pub const META_VERSION: &str = "svdist.metadata_version";
pub const METADATA_VERSION: &str = "1";

/// The network's input: the size it was trained at (any multiple of `size_multiple` runs), the
/// image's normalisation (`(rgb / 255 − mean) / std`, channels R, G, B, layout NCHW) and the camera
/// input: `camera_channels` channels at `camera_scales` scales, scale k at 1/2^k of the size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    pub width: u32,
    pub height: u32,
    pub size_multiple: u32,
    pub image_channels: usize,
    pub image_mean: f32,
    pub image_std: f32,
    pub camera_channels: usize,
    pub camera_scales: usize,
}

/// The network's output: distance in metres, `min + (max − min)·sigmoid(logit + logit_offset)`,
/// upsampled bilinearly to the input size; and `semantic_classes` class logits where the network
/// has a semantic decoder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    pub min_distance: f32,
    pub max_distance: f32,
    pub logit_offset: f64,
    pub semantic_classes: Option<usize>,
}

/// What `model.safetensors` says about the network in its metadata: enough to rebuild it.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelMetadata {
    pub model: ModelConfig,
    pub input: InputSpec,
    pub output: OutputSpec,
}

impl ModelMetadata {
    /// The metadata of a network of config `model` trained at `width`×`height`.
    pub fn new(model: &ModelConfig, width: u32, height: u32) -> Self {
        // The normalisation as the data loader applies it: black and white give −mean/std and
        // (1 − mean)/std.
        let [black, white] = [0u8, 255].map(|v| normalise(&[v; 3], 1, 1)[0]);
        let image_std = 1.0 / (white - black);
        ModelMetadata {
            model: model.clone(),
            input: InputSpec {
                width,
                height,
                size_multiple: SIZE_MULTIPLE,
                image_channels: 3,
                image_mean: -black * image_std,
                image_std,
                camera_channels: CT_CHANNELS,
                camera_scales: SCALES,
            },
            output: OutputSpec {
                min_distance: MIN_DISTANCE,
                max_distance: MAX_DISTANCE,
                logit_offset: LOGIT_OFFSET,
                semantic_classes: model.semantic.then_some(CLASSES),
            },
        }
    }

    /// The `__metadata__` entries (key, JSON text).
    pub fn entries(&self) -> Vec<(&'static str, String)> {
        fn text<T: Serialize>(v: &T) -> String {
            serde_json::to_string(v).expect("plain data serialises")
        }
        vec![
            (META_MODEL_CONFIG, text(&self.model)),
            (META_INPUT, text(&self.input)),
            (META_OUTPUT, text(&self.output)),
            (META_VERSION, METADATA_VERSION.to_owned()),
        ]
    }

    /// The metadata of a safetensors file's bytes: `None` for a file without svdist's keys (one
    /// written before they existed), an error for keys that do not parse.
    pub fn from_safetensors(bytes: &[u8]) -> Result<Option<ModelMetadata>, String> {
        let meta = safetensors_metadata(bytes)?;
        let Some(model) = meta.get(META_MODEL_CONFIG) else {
            return Ok(None);
        };
        let get = |key: &str| {
            meta.get(key)
                .ok_or_else(|| format!("`{key}` is missing from the metadata"))
        };
        let bad = |key: &str, e: serde_json::Error| format!("metadata `{key}`: {e}");
        let model: ModelConfig = serde_json::from_str(model).map_err(|e| bad(META_MODEL_CONFIG, e))?;
        model
            .check()
            .map_err(|e| format!("metadata `{META_MODEL_CONFIG}`: {e}"))?;
        Ok(Some(ModelMetadata {
            model,
            input: serde_json::from_str(get(META_INPUT)?).map_err(|e| bad(META_INPUT, e))?,
            output: serde_json::from_str(get(META_OUTPUT)?).map_err(|e| bad(META_OUTPUT, e))?,
        }))
    }
}

/// The `__metadata__` map of a safetensors file's bytes (empty where it has none).
pub fn safetensors_metadata(bytes: &[u8]) -> Result<BTreeMap<String, String>, String> {
    let bad = || "not a safetensors file".to_owned();
    let len: [u8; 8] = bytes.get(..8).ok_or_else(bad)?.try_into().map_err(|_| bad())?;
    let n = usize::try_from(u64::from_le_bytes(len)).map_err(|_| bad())?;
    let header = bytes.get(8..8usize.checked_add(n).ok_or_else(bad)?).ok_or_else(bad)?;
    let mut map: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(header).map_err(|e| format!("a safetensors header that is not JSON: {e}"))?;
    match map.remove("__metadata__") {
        Some(meta) => serde_json::from_value(meta).map_err(|e| format!("safetensors metadata: {e}")),
        None => Ok(BTreeMap::new()),
    }
}

/// A burnpack file (burn's records) in a canonical form: tensors in name order (the optimizer
/// keeps its state in a hash map, whose order changes from run to run), and no parameter id on
/// batch norm's running statistics (`running_mean`, `running_var`): burn draws those ids at
/// random, [`SequentialIds`] cannot reach them, and nothing reads them (loading a record matches
/// running statistics by name and keeps the module's own id; they have no optimizer state).
pub fn canonical_pack(bytes: Vec<u8>) -> Result<Vec<u8>, String> {
    use burn::store::burn_pack::{Reader, Writer};
    let reader = Reader::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes)).map_err(|e| e.to_string())?;
    let metadata = reader.metadata().clone();
    let scalars = reader.scalars().clone();
    let mut tensors = reader.into_tensors().map_err(|e| e.to_string())?;
    tensors.sort_by(|a, b| a.name.cmp(&b.name));
    for t in &mut tensors {
        if t.name.ends_with(".running_mean") || t.name.ends_with(".running_var") {
            t.param_id = None;
        }
    }
    let mut writer = Writer::new(tensors);
    for (k, v) in &metadata {
        writer = writer.with_metadata(k, v);
    }
    for (k, v) in &scalars {
        writer = writer.with_scalar(k, *v);
    }
    Ok(writer.into_bytes().map_err(|e| e.to_string())?.to_vec())
}

/// Numbers every parameter in module order. burn draws parameter ids at random, and both burn
/// records store them (the optimizer state is keyed by them), so without this no two runs write
/// the same bytes. Nothing else depends on an id's value.
#[derive(Default)]
pub struct SequentialIds {
    next: u64,
}

impl SequentialIds {
    fn id(&mut self) -> ParamId {
        self.next += 1;
        ParamId::from(self.next)
    }
}

impl ModuleMapper for SequentialIds {
    fn map_float<const D: usize>(&mut self, mut param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.id = self.id();
        param
    }

    fn map_int<const D: usize>(&mut self, mut param: Param<Tensor<D, Int>>) -> Param<Tensor<D, Int>> {
        param.id = self.id();
        param
    }

    fn map_bool<const D: usize>(&mut self, mut param: Param<Tensor<D, Bool>>) -> Param<Tensor<D, Bool>> {
        param.id = self.id();
        param
    }

    fn map_flag(&mut self, mut flag: Param<burn::module::Flag>) -> Param<burn::module::Flag> {
        flag.id = self.id();
        flag
    }
}

/// Whether a file name is a temporary name of one of the run's own files, as the atomic writers
/// make them: `.{file}.{pid}.tmp` (svdist-camera), `.{file}.{host}-{pid}-{n}.tmp`
/// (svdist-datasets) and `{file}.{pid}-{n}.tmp` (burn's stores, which earlier versions saved
/// through). Returns the writer's process id.
pub fn temporary_of_ours(name: &str) -> Option<u32> {
    let inner = name.strip_suffix(".tmp")?;
    let known = FILES.iter().chain(&[CHECKSUMS]).chain(&RUN_FILES);
    for file in known {
        let rest = inner
            .strip_prefix('.')
            .and_then(|r| r.strip_prefix(file))
            .or_else(|| inner.strip_prefix(file))
            .and_then(|r| r.strip_prefix('.'));
        let Some(tag) = rest else { continue };
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        let hidden = inner.starts_with('.');
        let parts: Vec<&str> = tag.rsplitn(3, '-').collect();
        let pid = match (hidden, parts.as_slice()) {
            // .{file}.{pid}.tmp
            (true, [pid]) if digits(pid) => pid,
            // .{file}.{host}-{pid}-{n}.tmp
            (true, [n, pid, _host]) if digits(n) && digits(pid) => pid,
            // {file}.{pid}-{n}.tmp
            (false, [n, pid]) if digits(n) && digits(pid) => pid,
            _ => continue,
        };
        return pid.parse().ok();
    }
    None
}

/// Deletes the leftovers of a killed save in `dir`: temporary files of the run's own files
/// ([`temporary_of_ours`]) whose writer is gone (or is this process, which has no write in
/// flight when this runs). Nothing else is touched.
pub fn remove_stale_temporaries(dir: &Path) {
    let Ok(list) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in list.filter_map(|e| e.ok()) {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temporary_of_ours) else {
            continue;
        };
        let ours = pid == std::process::id();
        let alive = !ours && (Path::new(&format!("/proc/{pid}")).exists() || !Path::new("/proc/self").exists());
        if !alive && entry.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_of_our_files_only() {
        assert_eq!(temporary_of_ours("model.safetensors.4242-2.tmp"), Some(4242));
        assert_eq!(temporary_of_ours(".optimizer.bpk.77.tmp"), Some(77));
        assert_eq!(temporary_of_ours(".latest.json.my_host-9-3.tmp"), Some(9));
        assert_eq!(temporary_of_ours(".checksums.json.12.tmp"), Some(12));
        for other in [
            "model.safetensors",
            "notes.tmp",
            "model.safetensors.tmp",
            ".model.safetensors.x.tmp",
            "my-model.safetensors.1-2.tmp",
            "model.safetensors.12.tmp",
            ".eval-val.json.12.tmp",
        ] {
            assert_eq!(temporary_of_ours(other), None, "{other}");
        }
    }

    #[test]
    fn canonical_safetensors_sorts_the_metadata_only() {
        let header = br#"{"__metadata__":{"producer":"burn","format":"safetensors"},"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}}"#;
        let mut file = (header.len() as u64).to_le_bytes().to_vec();
        file.extend_from_slice(header);
        file.extend_from_slice(&1.5f32.to_le_bytes());
        let out = canonical_safetensors(&file).unwrap();
        let n = u64::from_le_bytes(out[..8].try_into().unwrap()) as usize;
        assert_eq!(n % 8, 0);
        let text = std::str::from_utf8(&out[8..8 + n]).unwrap();
        assert!(text.find("format").unwrap() < text.find("producer").unwrap(), "{text}");
        assert_eq!(&out[8 + n..], &1.5f32.to_le_bytes());
        assert_eq!(canonical_safetensors(&out).unwrap(), out, "idempotent");
        assert!(canonical_safetensors(b"\xff\xff\xff\xff\xff\xff\xff\xff{}").is_err());
        assert!(canonical_safetensors(b"abc").is_err());
    }
}
