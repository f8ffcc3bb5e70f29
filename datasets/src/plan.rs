//! Sequence planning: from a config, everything about a dataset except its pixels. A sequence
//! is one scene (the kinds in turn) + one rig (four lenses, one per pose, from the sets its
//! split may use) + a stretch of the ego's drive sampled at the frame rate. Frames are numbered
//! from 0 across sequences. Nothing here renders, so every shard plans the whole dataset and
//! writes the same manifest.

use std::collections::BTreeMap;

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use svdist_camera::{Calibration, CameraName, Extrinsic, LensSet, Rig};
use svdist_scenes::{SceneConfig, SceneKind};

use crate::config::GenerateConfig;
use crate::error::{DatasetError, Result};
use crate::layout::image_name;
use crate::manifest::{self, FrameEntry, LensEntry, Manifest, SequenceEntry, SplitEntry, Splits};
use crate::splits::{LensPartition, Split, sequence_splits, split_file_text};

#[derive(Clone, Debug, PartialEq)]
pub struct SequencePlan {
    pub index: usize,
    pub split: Split,
    pub kind: SceneKind,
    pub scene_seed: u64,
    pub start_time: f64,
    pub first_frame: u64,
    pub frames: usize,
    /// Lens set per camera, in CameraName::ALL order.
    pub lenses: [usize; 4],
}

impl SequencePlan {
    /// Scene time of the sequence's i-th frame; i = −1 is the first frame's previous image.
    /// Every time is computed by this one formula, so that the previous image of frame k and
    /// frame k − 1 are rendered at bit-identical times.
    pub fn time(&self, i: i64, frame_rate: f64) -> f64 {
        self.start_time + i as f64 / frame_rate
    }
}

#[derive(Clone, Debug)]
pub struct Plan {
    pub config: GenerateConfig,
    /// At the dataset's resolution.
    pub lens_sets: Vec<LensSet>,
    pub partition: LensPartition,
    pub sequences: Vec<SequencePlan>,
    pub scene_configs: Vec<(SceneKind, SceneConfig)>,
}

/// A per-sequence random stream: independent of the sequence count and of every other draw.
fn stream(seed: u64, tag: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((tag << 32) | index as u64);
    rng
}

fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

pub fn scene_kind_name(kind: SceneKind) -> &'static str {
    match kind {
        SceneKind::ParkingLot => "parking-lot",
        SceneKind::Street => "street",
    }
}

impl Plan {
    pub fn new(config: &GenerateConfig) -> Result<Plan> {
        config.validate()?;
        let spread = config.spread()?;
        let (w, h) = (config.width(), config.height());
        let lens_sets: Vec<LensSet> = config
            .draw_lens_sets(&spread)
            .map_err(|e| DatasetError::config("config", "lenses", format!("{}: {}", e.field, e.problem)))?
            .into_iter()
            .map(|s| {
                let lens = s
                    .lens
                    .resized(w, h)
                    .map_err(|e| DatasetError::config("config", "resolution", format!("lens set {}: {e}", s.id)))?;
                Ok(LensSet { lens, ..s })
            })
            .collect::<Result<_>>()?;
        let poses: Vec<CameraName> = lens_sets.iter().map(|s| s.camera).collect();
        let partition = LensPartition::new(&poses, config.splits.held_out_per_pose);
        let (train, val, test) = config.split_counts();
        let splits = sequence_splits(train, val, test);
        let mut in_split: BTreeMap<Split, usize> = BTreeMap::new();
        let mut sequences = Vec::with_capacity(config.sequences);
        for (index, &split) in splits.iter().enumerate() {
            let j = in_split.entry(split).or_insert(0);
            // Round-robin over the pool, offset per pose so that rigs mix lens combinations;
            // every seen lens appears in train once there are as many train sequences as sets.
            let lenses = CameraName::ALL.map(|cam| {
                let pool = partition.pool(split, cam);
                pool[(*j + cam.index()) % pool.len()]
            });
            *j += 1;
            let mut rng = stream(config.seed, 1, index);
            let scene_seed = rng.next_u64();
            let [t0, t1] = config.start_time;
            let start_time = t0 + (t1 - t0) * unit(&mut rng);
            sequences.push(SequencePlan {
                index,
                split,
                kind: config.scenes[index % config.scenes.len()],
                scene_seed,
                start_time,
                first_frame: (index * config.frames) as u64,
                frames: config.frames,
                lenses,
            });
        }
        let scene_configs = config
            .unique_scene_kinds()
            .into_iter()
            .map(|k| Ok((k, config.scene_config(k)?)))
            .collect::<Result<_>>()?;
        Ok(Plan {
            config: config.clone(),
            lens_sets,
            partition,
            sequences,
            scene_configs,
        })
    }

    pub fn frame_count(&self) -> u64 {
        (self.config.sequences * self.config.frames) as u64
    }

    pub fn frame_rate(&self) -> f64 {
        self.config.frame_rate
    }

    /// (sequence, index in the sequence) of a frame.
    pub fn locate(&self, frame: u64) -> (&SequencePlan, usize) {
        let f = self.config.frames as u64;
        let s = &self.sequences[(frame / f) as usize];
        (s, (frame % f) as usize)
    }

    pub fn scene_config(&self, kind: SceneKind) -> &SceneConfig {
        &self
            .scene_configs
            .iter()
            .find(|(k, _)| *k == kind)
            .expect("every kind in use has a config")
            .1
    }

    pub fn rig(&self, seq: &SequencePlan) -> Rig {
        Rig::new(&self.config.mounts, seq.lenses.map(|id| self.lens_sets[id].lens))
    }

    /// The calibration file of a camera of a sequence.
    pub fn calibration(&self, seq: &SequencePlan, cam: CameraName) -> Calibration {
        Calibration {
            name: cam.as_str().to_owned(),
            extrinsic: Extrinsic::from_pose(&self.config.mounts.get(cam).pose()),
            camera: self.lens_sets[seq.lenses[cam.index()]].lens,
        }
    }

    /// Frames of a sequence that its split file lists: all but the last, which has no t + 1.
    pub fn listed(&self, index_in_sequence: usize) -> bool {
        index_in_sequence + 1 < self.config.frames
    }

    /// The split files' text, in Split::ALL order.
    pub fn split_files(&self) -> Vec<(Split, String)> {
        Split::ALL
            .into_iter()
            .map(|split| {
                let names: Vec<String> = self
                    .sequences
                    .iter()
                    .filter(|s| s.split == split)
                    .flat_map(|s| {
                        (0..s.frames)
                            .filter(|&k| self.listed(k))
                            .flat_map(move |k| CameraName::ALL.map(|cam| image_name(s.first_frame + k as u64, cam)))
                    })
                    .collect();
                (split, split_file_text(names.iter().map(String::as_str)))
            })
            .collect()
    }

    pub fn manifest(&self) -> Manifest {
        let c = &self.config;
        let held_out = self.partition.held_out_ids();
        let lens_sets = self
            .lens_sets
            .iter()
            .map(|s| LensEntry {
                id: s.id,
                pose: s.camera,
                held_out: held_out.contains(&s.id),
                intrinsic: manifest::intrinsic_json(&Calibration {
                    name: s.camera.as_str().into(),
                    extrinsic: Extrinsic::from_pose(&c.mounts.get(s.camera).pose()),
                    camera: s.lens,
                }),
            })
            .collect();
        let sequences: Vec<SequenceEntry> = self
            .sequences
            .iter()
            .map(|s| SequenceEntry {
                index: s.index,
                split: s.split,
                scene: s.kind,
                scene_seed: s.scene_seed,
                start_time: s.start_time,
                first_frame: s.first_frame,
                frames: s.frames,
                lenses: CameraName::ALL
                    .into_iter()
                    .map(|cam| (cam.as_str().to_owned(), s.lenses[cam.index()]))
                    .collect(),
            })
            .collect();
        let frames = self
            .sequences
            .iter()
            .flat_map(|s| {
                (0..s.frames).map(move |k| {
                    let time = s.time(k as i64, c.frame_rate);
                    FrameEntry {
                        frame: s.first_frame + k as u64,
                        sequence: s.index,
                        index: k,
                        time,
                        timestamp_us: timestamp_us(time),
                        previous_time: s.time(k as i64 - 1, c.frame_rate),
                        listed: self.listed(k),
                    }
                })
            })
            .collect();
        let split_entry = |split: Split| {
            let seqs: Vec<&SequencePlan> = self.sequences.iter().filter(|s| s.split == split).collect();
            let mut lens_sets: Vec<usize> = seqs.iter().flat_map(|s| s.lenses).collect();
            lens_sets.sort_unstable();
            lens_sets.dedup();
            SplitEntry {
                file: split.file_name(),
                lens_sets,
                sequences: seqs.iter().map(|s| s.index).collect(),
                images: seqs
                    .iter()
                    .map(|s| (0..s.frames).filter(|&k| self.listed(k)).count() * 4)
                    .sum(),
            }
        };
        Manifest {
            format: manifest::FORMAT.into(),
            generator: manifest::GENERATOR.into(),
            seed: c.seed,
            resolution: c.resolution,
            frame_rate: c.frame_rate,
            cameras: CameraName::ALL.to_vec(),
            config: c.clone(),
            scene_configs: self
                .scene_configs
                .iter()
                .map(|(k, sc)| {
                    (
                        scene_kind_name(*k).to_owned(),
                        serde_json::to_value(sc).expect("scene configs serialise"),
                    )
                })
                .collect(),
            lens_sets,
            sequences,
            frames,
            splits: Splits {
                train: split_entry(Split::Train),
                val: split_entry(Split::Val),
                test_unseen: split_entry(Split::TestUnseen),
            },
        }
    }
}

/// Scene time in whole microseconds.
pub fn timestamp_us(t: f64) -> i64 {
    (t * 1e6).round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Overrides, Preset, nominal_lens};
    use svdist_camera::{Intrinsics, LensRegion};

    fn region_of(set: &LensSet, config: &GenerateConfig) -> Option<LensRegion> {
        let Intrinsics::RadialPoly(lens) = set.lens.intrinsics() else {
            panic!("lens sets are radial polynomials")
        };
        config.lens_space().region_of(&nominal_lens(), lens)
    }

    #[test]
    fn lens_sets_come_from_the_region_the_config_names() {
        let toml = "[lenses]\ncount = 16\nregion = \"interpolation\"\nspace = { extrapolation = [1.2, 1.5] }\n";
        let config = GenerateConfig::from_toml_str(Preset::Tiny, toml, "test.toml").unwrap();
        assert_eq!(config.lens_space().extrapolation, [1.2, 1.5]);
        assert_eq!(config.lens_space().focal_scale, 0.2, "unset keys keep their defaults");
        let plan = Plan::new(&config).unwrap();
        assert_eq!(plan.lens_sets.len(), 16);
        for set in &plan.lens_sets {
            // Scaled to the dataset's size, the lens keeps its region.
            assert_eq!(set.lens.size(), (320, 242));
            assert_eq!(
                region_of(set, &config),
                Some(LensRegion::Interpolation),
                "set {}",
                set.id
            );
        }
        // The manifest records the region, so every reader knows what the lenses are.
        let manifest = String::from_utf8(plan.manifest().to_bytes()).unwrap();
        assert!(manifest.contains("\"region\": \"interpolation\""));

        // Without `region` the sets are the spread's, and the manifest says nothing of regions.
        let plain = GenerateConfig::load(Preset::Tiny, None, &Overrides::default()).unwrap();
        let manifest = String::from_utf8(Plan::new(&plain).unwrap().manifest().to_bytes()).unwrap();
        assert!(!manifest.contains("region") && !manifest.contains("\"space\""));

        let bad = "[lenses]\nregion = \"interpolation\"\nspace = { interpolation = [0.7, 0.5] }\n";
        let e = GenerateConfig::from_toml_str(Preset::Tiny, bad, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.toml") && e.contains("lenses.space"), "{e}");
    }
}
