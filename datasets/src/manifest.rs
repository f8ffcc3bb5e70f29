//! `manifest.json`: what a dataset is. Written identically by every shard of a run: generator
//! version, seed, the full resolved config (scene configs included), the lens sets, which set
//! each camera of each sequence uses, every frame's sequence and time, and the splits.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use svdist_camera::{Calibration, CameraName};
use svdist_scenes::SceneKind;

use crate::config::GenerateConfig;
use crate::error::{DatasetError, Result};
use crate::splits::Split;

/// The format this crate writes and reads.
pub const FORMAT: &str = "svdist-dataset/1";

/// The generator that wrote a dataset.
pub const GENERATOR: &str = concat!("svdist-datasets ", env!("CARGO_PKG_VERSION"));

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub generator: String,
    pub seed: u64,
    /// Width and height of every image.
    pub resolution: [u32; 2],
    pub frame_rate: f64,
    pub cameras: Vec<CameraName>,
    pub config: GenerateConfig,
    /// The scene config each kind resolved to (built-in defaults, files and overrides applied).
    pub scene_configs: BTreeMap<String, serde_json::Value>,
    pub lens_sets: Vec<LensEntry>,
    pub sequences: Vec<SequenceEntry>,
    pub frames: Vec<FrameEntry>,
    pub splits: Splits,
}

/// One randomised lens: its pose, whether it is held out of training, and its intrinsics as in
/// a calibration file (at the dataset's resolution).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LensEntry {
    pub id: usize,
    pub pose: CameraName,
    pub held_out: bool,
    pub intrinsic: serde_json::Value,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SequenceEntry {
    pub index: usize,
    pub split: Split,
    pub scene: SceneKind,
    pub scene_seed: u64,
    /// Scene time of the first frame, seconds.
    pub start_time: f64,
    pub first_frame: u64,
    pub frames: usize,
    /// Lens set of each camera, by camera name.
    pub lenses: BTreeMap<String, usize>,
}

impl SequenceEntry {
    pub fn lens(&self, cam: CameraName) -> Option<usize> {
        self.lenses.get(cam.as_str()).copied()
    }

    pub fn contains(&self, frame: u64) -> bool {
        frame >= self.first_frame && frame < self.first_frame + self.frames as u64
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameEntry {
    pub frame: u64,
    pub sequence: usize,
    /// Position in its sequence, from 0.
    pub index: usize,
    /// Scene time, seconds.
    pub time: f64,
    pub timestamp_us: i64,
    /// Scene time of its previous image (the frame before), seconds.
    pub previous_time: f64,
    /// In its split's file: it has a frame after it in its sequence (and one before, always).
    pub listed: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Splits {
    pub train: SplitEntry,
    pub val: SplitEntry,
    pub test_unseen: SplitEntry,
}

impl Splits {
    pub fn get(&self, s: Split) -> &SplitEntry {
        match s {
            Split::Train => &self.train,
            Split::Val => &self.val,
            Split::TestUnseen => &self.test_unseen,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SplitEntry {
    /// The split file, relative to the dataset root.
    pub file: String,
    pub lens_sets: Vec<usize>,
    pub sequences: Vec<usize>,
    /// Images listed in the split file.
    pub images: usize,
}

/// The `intrinsic` object of a calibration file.
pub fn intrinsic_json(calibration: &Calibration) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(&calibration.to_json()).expect("calibration JSON parses");
    v["intrinsic"].clone()
}

impl Manifest {
    pub fn load(path: &Path) -> Result<Manifest> {
        let bytes = crate::fs::read(path)?;
        Self::parse(&bytes, path)
    }

    pub fn parse(bytes: &[u8], path: &Path) -> Result<Manifest> {
        let m: Manifest = serde_json::from_slice(bytes)
            .map_err(|e| DatasetError::corrupt(path, format!("not a valid manifest: {e}")))?;
        if m.format != FORMAT {
            return Err(DatasetError::corrupt(
                path,
                format!("format `{}` is not `{FORMAT}`, which this version reads", m.format),
            ));
        }
        Ok(m)
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        crate::writer::to_json_pretty(self)
    }

    pub fn frame(&self, frame: u64) -> Option<&FrameEntry> {
        // Frames are numbered from 0 without gaps.
        self.frames.get(frame as usize).filter(|f| f.frame == frame)
    }

    pub fn sequence_of(&self, frame: u64) -> Option<&SequenceEntry> {
        self.frame(frame).and_then(|f| self.sequences.get(f.sequence))
    }

    /// The lens set of a camera in a frame.
    pub fn lens_of(&self, frame: u64, cam: CameraName) -> Option<usize> {
        self.sequence_of(frame).and_then(|s| s.lens(cam))
    }
}
