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
        frame
            .checked_sub(self.first_frame)
            .is_some_and(|k| k < self.frames as u64)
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

    /// Parses and checks a manifest: its fields (serde), its format, and that its parts agree
    /// ([`Manifest::check_consistent`]). Floats are read exactly ([`crate::json`]), so that a
    /// manifest reads back bit for bit what the generator wrote.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Manifest> {
        // serde_json first: its errors say line and column.
        let m: Manifest = serde_json::from_slice(bytes)
            .map_err(|e| DatasetError::corrupt(path, format!("not a valid manifest: {e}")))?;
        if m.format != FORMAT {
            return Err(DatasetError::corrupt(
                path,
                format!("format `{}` is not `{FORMAT}`, which this version reads", m.format),
            ));
        }
        let m = crate::json::parse_exact(bytes)
            .ok()
            .and_then(|v| serde_json::from_value::<Manifest>(v).ok())
            .unwrap_or(m);
        m.check_consistent(path)?;
        Ok(m)
    }

    /// Checks that the parts of a manifest agree, so that every index taken from it is in range:
    /// lens sets numbered 0.., sequences numbered 0.. and tiling the frames in order, every frame
    /// numbered by its position, in the sequence that contains it, at the time the sequence's
    /// start time and the frame rate give, each camera of each sequence on a lens set of its
    /// pose, and the splits naming sequences of their split. The error names `path` (the
    /// manifest) and the field. The reader and `svdist inspect` both call this (through
    /// [`Manifest::parse`]), so they accept the same manifests.
    pub fn check_consistent(&self, path: &Path) -> Result<()> {
        let bad = |field: String, problem: String| DatasetError::corrupt(path, format!("field `{field}`: {problem}"));
        let [w, h] = self.resolution;
        if w == 0 || h == 0 || self.resolution != self.config.resolution {
            return Err(bad(
                "resolution".into(),
                format!(
                    "{w}×{h}; it must be positive and the config's ({}×{})",
                    self.config.resolution[0], self.config.resolution[1]
                ),
            ));
        }
        let rate = self.frame_rate;
        if !(rate.is_finite() && rate > 0.0) || rate.to_bits() != self.config.frame_rate.to_bits() {
            return Err(bad(
                "frame_rate".into(),
                format!(
                    "{rate}; it must be positive and the config's ({})",
                    self.config.frame_rate
                ),
            ));
        }
        if self.seed != self.config.seed {
            return Err(bad(
                "seed".into(),
                format!("{}, the config's is {}", self.seed, self.config.seed),
            ));
        }
        if self.cameras.is_empty() {
            return Err(bad("cameras".into(), "is empty".into()));
        }
        for (i, c) in self.cameras.iter().enumerate() {
            if self.cameras[..i].contains(c) {
                return Err(bad(format!("cameras[{i}]"), format!("{c} is listed twice")));
            }
        }
        for (i, l) in self.lens_sets.iter().enumerate() {
            if l.id != i {
                return Err(bad(format!("lens_sets[{i}].id"), format!("is {}, expected {i}", l.id)));
            }
        }
        let mut next_frame: u64 = 0;
        for (i, s) in self.sequences.iter().enumerate() {
            let field = |f: &str| format!("sequences[{i}].{f}");
            if s.index != i {
                return Err(bad(field("index"), format!("is {}, expected {i}", s.index)));
            }
            if s.first_frame != next_frame {
                return Err(bad(
                    field("first_frame"),
                    format!(
                        "is {}, expected {next_frame} (the frame after the sequences before it)",
                        s.first_frame
                    ),
                ));
            }
            if s.frames == 0 {
                return Err(bad(field("frames"), "is 0; a sequence has at least one frame".into()));
            }
            next_frame = u64::try_from(s.frames)
                .ok()
                .and_then(|n| next_frame.checked_add(n))
                .filter(|&end| end <= self.frames.len() as u64)
                .ok_or_else(|| {
                    bad(
                        field("frames"),
                        format!(
                            "is {}: frames {}.. of a manifest that lists {} frames",
                            s.frames,
                            s.first_frame,
                            self.frames.len()
                        ),
                    )
                })?;
            if !s.start_time.is_finite() {
                return Err(bad(
                    field("start_time"),
                    format!("must be a finite number, got {}", s.start_time),
                ));
            }
            for cam in &self.cameras {
                let id = s
                    .lens(*cam)
                    .ok_or_else(|| bad(field("lenses"), format!("has no lens set for {cam}")))?;
                match self.lens_sets.get(id) {
                    None => {
                        return Err(bad(
                            format!("{}.{cam}", field("lenses")),
                            format!("lens set {id} does not exist ({} are listed)", self.lens_sets.len()),
                        ));
                    }
                    Some(l) if l.pose != *cam => {
                        return Err(bad(
                            format!("{}.{cam}", field("lenses")),
                            format!("lens set {id} is a {} lens, not a {cam} one", l.pose),
                        ));
                    }
                    Some(_) => {}
                }
            }
        }
        if next_frame != self.frames.len() as u64 {
            return Err(bad(
                "frames".into(),
                format!("lists {} frames, its sequences hold {next_frame}", self.frames.len()),
            ));
        }
        for (j, f) in self.frames.iter().enumerate() {
            let field = |x: &str| format!("frames[{j}].{x}");
            if f.frame != j as u64 {
                return Err(bad(field("frame"), format!("is {}, expected {j}", f.frame)));
            }
            let Some(s) = self.sequences.get(f.sequence).filter(|s| s.contains(f.frame)) else {
                return Err(bad(
                    field("sequence"),
                    format!("is {}, which does not hold frame {j}", f.sequence),
                ));
            };
            // In range: `contains` above.
            let k = f.frame - s.first_frame;
            if f.index as u64 != k {
                return Err(bad(
                    field("index"),
                    format!("is {}, frame {j} is frame {k} of its sequence", f.index),
                ));
            }
            // The plan's formula (`SequencePlan::time`); the manifest reads back exactly.
            let time = |i: i64| s.start_time + i as f64 / rate;
            let k = f.index as i64;
            for (name, got, want) in [
                ("time", f.time, time(k)),
                ("previous_time", f.previous_time, time(k - 1)),
            ] {
                if got.to_bits() != want.to_bits() {
                    return Err(bad(
                        field(name),
                        format!("is {got}, its sequence's start time and the frame rate give {want}"),
                    ));
                }
            }
            if f.timestamp_us != crate::plan::timestamp_us(f.time) {
                return Err(bad(
                    field("timestamp_us"),
                    format!(
                        "is {}, its time gives {}",
                        f.timestamp_us,
                        crate::plan::timestamp_us(f.time)
                    ),
                ));
            }
            let listed = f.index + 1 < s.frames;
            if f.listed != listed {
                return Err(bad(
                    field("listed"),
                    format!(
                        "is {}; only frames with a frame after them in their sequence are listed",
                        f.listed
                    ),
                ));
            }
        }
        for split in Split::ALL {
            let entry = self.splits.get(split);
            for (i, &s) in entry.sequences.iter().enumerate() {
                if self.sequences.get(s).is_none_or(|s| s.split != split) {
                    return Err(bad(
                        format!("splits.{split}.sequences[{i}]"),
                        format!("{s} is not a {split} sequence"),
                    ));
                }
            }
        }
        Ok(())
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        crate::codec::to_json_pretty(self)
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
