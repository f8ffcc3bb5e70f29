//! Validation (`svdist inspect`): every file present and decodable, sizes agree with the
//! calibration, distances finite and ≥ 0 where valid (0 elsewhere), classes in range and the
//! colour labels matching them, calibration JSON valid and equal to the lens the manifest names,
//! vehicle data matching the frame times, split files matching the manifest and disjoint by lens
//! (judged from the calibration files themselves). Every problem names its file.
//!
//! Beyond decoding: an image without a single valid distance pixel, or an RGB image of one
//! colour, is a degenerate render (what a GPU adapter that draws nothing gives) and a problem;
//! vehicle data must be byte for byte what the generator writes for the frame (the ego of the
//! scene that the manifest's scene config and seed give, [`crate::expected`]); and a manifest
//! whose parts disagree is refused before anything is indexed with it
//! ([`Manifest::check_consistent`]).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use rayon::prelude::*;
use svdist_camera::{Calibration, CameraName, Extrinsic};
use svdist_scenes::SemanticClass;

use crate::codec::{self, VehicleData};
use crate::expected::{SequenceEgo, first_difference};
use crate::fs;
use crate::layout::{FileKind, Layout, image_name};
use crate::manifest::{GENERATOR, Manifest, intrinsic_json};
use crate::splits::{Split, parse_split_file};

pub const CLASS_COUNT: usize = SemanticClass::ALL.len();

/// Per-image numbers that the summary adds up.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageStats {
    pub classes: [u64; CLASS_COUNT],
    pub pixels: u64,
    pub valid: u64,
    pub distance_min: f32,
    pub distance_max: f32,
    /// The lens set whose intrinsics the calibration file holds.
    pub lens: Option<usize>,
}

impl Default for ImageStats {
    fn default() -> Self {
        ImageStats {
            classes: [0; CLASS_COUNT],
            pixels: 0,
            valid: 0,
            distance_min: f32::INFINITY,
            distance_max: f32::NEG_INFINITY,
            lens: None,
        }
    }
}

impl ImageStats {
    fn add(&mut self, o: &ImageStats) {
        for (a, b) in self.classes.iter_mut().zip(o.classes) {
            *a += b;
        }
        self.pixels += o.pixels;
        self.valid += o.valid;
        self.distance_min = self.distance_min.min(o.distance_min);
        self.distance_max = self.distance_max.max(o.distance_max);
    }
}

#[derive(Clone, Debug, Default)]
pub struct ImageCheck {
    /// Each starts with the path of the file it concerns.
    pub problems: Vec<String>,
    pub stats: ImageStats,
}

/// Checks the files of one image against a manifest.
pub struct ImageChecker {
    layout: Layout,
    manifest: Manifest,
    extrinsics: Vec<Extrinsic>,
    /// Each sequence's ego, built on first use (its scene is generated once).
    egos: Vec<OnceLock<Result<SequenceEgo, String>>>,
}

fn at(path: &Path, problem: impl fmt::Display) -> String {
    format!("{}: {problem}", path.display())
}

impl ImageChecker {
    pub fn new(layout: Layout, manifest: Manifest) -> ImageChecker {
        let extrinsics = CameraName::ALL
            .iter()
            .map(|&c| Extrinsic::from_pose(&manifest.config.mounts.get(c).pose()))
            .collect();
        let egos = manifest.sequences.iter().map(|_| OnceLock::new()).collect();
        ImageChecker {
            layout,
            manifest,
            extrinsics,
            egos,
        }
    }

    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The ego of sequence `index`, or why it cannot be rebuilt (naming the manifest field).
    fn ego(&self, index: usize) -> Result<&SequenceEgo, String> {
        let (Some(cell), Some(seq)) = (self.egos.get(index), self.manifest.sequences.get(index)) else {
            return Err(format!("has no sequence {index}"));
        };
        // Not `get_or_init`: that blocks the other threads' checks of the sequence while one builds
        // it, and a rayon worker waiting there could be handed a check that waits on itself. Two
        // threads may build the same ego at the start; the first one stored wins.
        if cell.get().is_none() {
            let _ = cell.set(SequenceEgo::of_sequence(&self.manifest, seq));
        }
        match cell.get() {
            Some(Ok(ego)) => Ok(ego),
            Some(Err(e)) => Err(e.clone()),
            None => Err(format!("has no sequence {index}")),
        }
    }

    pub fn check(&self, frame: u64, cam: CameraName) -> ImageCheck {
        let mut out = ImageCheck::default();
        let p = &mut out.problems;
        let m = &self.manifest;
        let path = |k: FileKind| self.layout.path(k, frame, cam);
        let Some(entry) = m.frame(frame) else {
            p.push(at(&self.layout.manifest(), format!("has no frame {frame}")));
            return out;
        };

        // An image none of whose files exist is one problem, not nine (a shard not run yet).
        if FileKind::ALL.iter().all(|&k| !path(k).exists()) {
            p.push(format!(
                "{}: image {} has no files (not generated yet)",
                self.layout.root.display(),
                image_name(frame, cam)
            ));
            return out;
        }

        // Calibration: valid, this camera, this lens, the dataset's size.
        let mut size = (m.resolution[0], m.resolution[1]);
        let cal_path = path(FileKind::Calibration);
        match Calibration::load(&cal_path) {
            Err(_) if !cal_path.exists() => p.push(at(&cal_path, "missing")),
            Err(e) => p.push(e.to_string()),
            Ok(c) => {
                if c.name != cam.as_str() {
                    p.push(at(&cal_path, format!("name `{}` is not `{cam}`", c.name)));
                }
                if c.camera.size() != size {
                    p.push(at(
                        &cal_path,
                        format!(
                            "calibration is for {}×{}, the dataset's images are {}×{}",
                            c.camera.size().0,
                            c.camera.size().1,
                            size.0,
                            size.1
                        ),
                    ));
                }
                size = c.camera.size();
                let intrinsic = intrinsic_json(&c);
                out.stats.lens = m
                    .lens_sets
                    .iter()
                    .find(|l| l.intrinsic == intrinsic && l.pose == cam)
                    .map(|l| l.id);
                let expected = m.lens_of(frame, cam);
                if out.stats.lens != expected || expected.is_none() {
                    p.push(at(
                        &cal_path,
                        format!(
                            "intrinsics are not those of lens set {expected:?}, which the manifest gives {cam} here"
                        ),
                    ));
                }
                // serde_json's float parsing may differ from the written value by an ulp.
                let e = &self.extrinsics[cam.index()];
                let close =
                    |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-12 * x.abs().max(1.0));
                if !close(&c.extrinsic.quaternion, &e.quaternion) || !close(&c.extrinsic.translation, &e.translation) {
                    p.push(at(
                        &cal_path,
                        format!("extrinsic is not the {cam} mount of the manifest's config"),
                    ));
                }
            }
        }
        let (w, h) = size;
        let n = (w as usize) * (h as usize);

        let decode = |kind: FileKind, color: image::ColorType, p: &mut Vec<String>| -> Option<image::DynamicImage> {
            let file = path(kind);
            // The header first: a file that declares another size is not decoded (nor allocated).
            let img = fs::read(&file).and_then(|b| {
                let (hw, hh, _) = codec::png_header(&b, &file)?;
                // A decoder stops after the last pixel; a file cut after that is still cut.
                if !b.ends_with(&PNG_END) {
                    return Err(crate::DatasetError::corrupt(
                        &file,
                        "not a readable PNG: truncated (it does not end with an IEND chunk)",
                    ));
                }
                if (hw, hh) != (w, h) {
                    return Err(crate::DatasetError::corrupt(
                        &file,
                        format!("is {hw}×{hh}, its calibration says {w}×{h}"),
                    ));
                }
                codec::decode_png(&b, &file)
            });
            match img {
                Err(e) => {
                    p.push(e.to_string());
                    None
                }
                Ok(img) if img.color() != color => {
                    p.push(at(&file, format!("is {:?}, expected {color:?}", img.color())));
                    None
                }
                Ok(img) if (img.width(), img.height()) != (w, h) => {
                    p.push(at(
                        &file,
                        format!("is {}×{}, its calibration says {w}×{h}", img.width(), img.height()),
                    ));
                    None
                }
                Ok(img) => Some(img),
            }
        };
        for kind in [FileKind::Rgb, FileKind::Previous] {
            if let Some(img) = decode(kind, image::ColorType::Rgb8, p)
                && let Some(colour) = single_colour(img.as_bytes())
            {
                p.push(at(
                    &path(kind),
                    format!(
                        "every pixel is the colour {colour:?}: a degenerate render (a GPU adapter that draws \
                         nothing?); render it again on a working adapter"
                    ),
                ));
            }
        }
        let classes = decode(FileKind::GtLabels, image::ColorType::L8, p).map(|i| i.into_luma8().into_raw());
        if let Some(c) = &classes {
            let mut bad = None;
            for (i, &id) in c.iter().enumerate() {
                if (id as usize) < CLASS_COUNT {
                    out.stats.classes[id as usize] += 1;
                } else if bad.is_none() {
                    bad = Some((i, id));
                }
            }
            if let Some((i, id)) = bad {
                p.push(at(
                    &path(FileKind::GtLabels),
                    format!(
                        "class id {id} at pixel ({}, {}) is not a WoodScape class (0–9)",
                        i % w as usize,
                        i / w as usize
                    ),
                ));
            }
        }
        if let Some(colours) = decode(FileKind::RgbLabels, image::ColorType::Rgb8, p)
            && let Some(c) = &classes
        {
            let expected = codec::rgb_labels(c);
            if let Some(i) = colours
                .as_bytes()
                .chunks_exact(3)
                .zip(expected.chunks_exact(3))
                .position(|(a, b)| a != b)
            {
                p.push(at(
                    &path(FileKind::RgbLabels),
                    format!(
                        "colour at pixel ({}, {}) is not WoodScape's colour of its gtLabels class",
                        i % w as usize,
                        i / w as usize
                    ),
                ));
            }
        }
        let instances = decode(FileKind::Instance, image::ColorType::L16, p);
        p.extend(crate::annotations::check_files(
            &self.layout,
            frame,
            cam,
            (w, h),
            classes.as_deref(),
            instances
                .as_ref()
                .and_then(|i| i.as_luma16())
                .map(|b| b.as_raw().as_slice()),
        ));

        let dist_path = path(FileKind::Distance);
        let distance = fs::read(&dist_path).and_then(|b| {
            // The header first: a file that declares another size is not decoded.
            let (dw, dh) = codec::exr_size(&b, &dist_path)?;
            if (dw, dh) != (w, h) {
                return Ok(Err((dw, dh)));
            }
            codec::decode_distance_exr(&b, &dist_path).map(Ok)
        });
        // The motion files' checks want the distance's validity.
        let distance_valid: Option<Vec<bool>> = match &distance {
            Ok(Ok(d)) if m.config.outputs.flow && d.valid.len() == n => Some(d.valid.clone()),
            _ => None,
        };
        match distance {
            Err(e) => p.push(e.to_string()),
            Ok(Err((dw, dh))) => {
                p.push(at(&dist_path, format!("is {dw}×{dh}, its calibration says {w}×{h}")));
            }
            Ok(Ok(d)) if (d.width, d.height) != (w, h) => {
                p.push(at(
                    &dist_path,
                    format!("is {}×{}, its calibration says {w}×{h}", d.width, d.height),
                ));
            }
            Ok(Ok(d)) if d.distance.len() != n || d.valid.len() != n => {
                p.push(at(
                    &dist_path,
                    format!(
                        "channels hold {} and {} samples, a {w}×{h} image has {n}",
                        d.distance.len(),
                        d.valid.len()
                    ),
                ));
            }
            Ok(Ok(d)) => {
                out.stats.pixels = n as u64;
                let mut first_bad: Option<(usize, String)> = None;
                for i in 0..n {
                    let (v, ok) = (d.distance[i], d.valid[i]);
                    if ok {
                        if v.is_finite() && v >= 0.0 {
                            out.stats.valid += 1;
                            out.stats.distance_min = out.stats.distance_min.min(v);
                            out.stats.distance_max = out.stats.distance_max.max(v);
                        } else if first_bad.is_none() {
                            first_bad = Some((i, format!("distance {v} where valid (must be finite and ≥ 0)")));
                        }
                    } else if v != 0.0 && first_bad.is_none() {
                        first_bad = Some((i, format!("distance {v} where invalid (must be 0)")));
                    } else if !ok
                        && first_bad.is_none()
                        && (classes.as_ref().is_some_and(|c| c[i] != 0)
                            || instances
                                .as_ref()
                                .is_some_and(|im| im.as_luma16().is_some_and(|b| b.as_raw()[i] != 0)))
                    {
                        first_bad = Some((i, "an invalid pixel has a class or an instance (must be 0)".into()));
                    }
                }
                if let Some((i, problem)) = first_bad {
                    p.push(at(
                        &dist_path,
                        format!("pixel ({}, {}): {problem}", i % w as usize, i / w as usize),
                    ));
                } else if out.stats.valid == 0 {
                    p.push(at(
                        &dist_path,
                        "no valid pixel: the render saw nothing, a degenerate image (a GPU adapter that \
                         draws nothing?); render it again on a working adapter",
                    ));
                }
            }
        }

        if m.config.outputs.flow {
            p.extend(crate::flow::check_files(
                &self.layout,
                frame,
                cam,
                (w, h),
                distance_valid.as_deref(),
            ));
        }

        // Vehicle data: byte for byte what the generator writes for this frame.
        let exact = m.generator == GENERATOR;
        for (kind, time) in [
            (FileKind::VehicleData, entry.time),
            (FileKind::VehicleDataPrevious, entry.previous_time),
        ] {
            let file = path(kind);
            let bytes = match fs::read(&file) {
                Ok(b) => b,
                Err(e) => {
                    p.push(e.to_string());
                    continue;
                }
            };
            let v = match VehicleData::parse(&bytes, &file) {
                Ok(v) => v,
                Err(e) => {
                    p.push(e.to_string());
                    continue;
                }
            };
            let expected_ts = crate::plan::timestamp_us(time);
            if v.timestamp != expected_ts {
                p.push(at(
                    &file,
                    format!(
                        "timestamp {} µs, the manifest's frame time is {expected_ts} µs",
                        v.timestamp
                    ),
                ));
                continue;
            }
            if v.ego_pose.is_none() {
                p.push(at(&file, "field `ego_pose`: missing"));
                continue;
            }
            if !exact {
                // Another generator's trajectories may differ: only what the manifest says.
                if v.sequence != Some(entry.sequence) || v.frame != Some(frame) {
                    p.push(at(
                        &file,
                        format!(
                            "fields `sequence`, `frame` are {:?}, {:?}; the manifest gives {}, {frame}",
                            v.sequence, v.frame, entry.sequence
                        ),
                    ));
                }
                continue;
            }
            let ego = match self.ego(entry.sequence) {
                Ok(e) => e,
                Err(e) => {
                    p.push(format!(
                        "{}: {e} (so vehicle data cannot be checked)",
                        self.layout.manifest().display()
                    ));
                    continue;
                }
            };
            let want = ego.vehicle_data(entry.sequence, frame, time);
            if bytes == codec::to_json_pretty(&want) {
                continue;
            }
            let problem = match first_difference(&v, &want) {
                Some((field, got, want)) => {
                    format!("field `{field}`: {got}, the generator writes {want} for this frame (edited or damaged)")
                }
                None => "not the file the generator writes for this frame (other formatting or fields)".to_owned(),
            };
            p.push(at(&file, problem));
        }
        out
    }
}

/// The IEND chunk that ends every PNG: length 0, type, CRC.
const PNG_END: [u8; 12] = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xae, 0x42, 0x60, 0x82];

/// The colour of an RGB8 image whose pixels all have one colour.
fn single_colour(rgb: &[u8]) -> Option<[u8; 3]> {
    let mut px = rgb.chunks_exact(3);
    let first = px.next()?;
    px.all(|p| p == first).then(|| [first[0], first[1], first[2]])
}

#[derive(Clone, Debug, PartialEq)]
pub struct SplitSummary {
    pub split: Split,
    pub sequences: usize,
    pub images: usize,
    pub lens_sets: Vec<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub root: PathBuf,
    pub generator: String,
    pub seed: u64,
    pub resolution: [u32; 2],
    pub sequences: usize,
    pub frames: u64,
    pub images: u64,
    /// (id, pose, held out)
    pub lens_sets: Vec<(usize, CameraName, bool)>,
    pub splits: Vec<SplitSummary>,
    pub stats: ImageStats,
}

#[derive(Clone, Debug)]
pub struct Report {
    /// None when there is no readable manifest.
    pub summary: Option<Summary>,
    pub problems: Vec<String>,
}

impl Report {
    pub fn is_ok(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Validates the dataset at `root`. Never fails: what cannot be read is a problem in the report.
pub fn validate(root: &Path) -> Report {
    let layout = Layout::new(root);
    let manifest = match Manifest::load(&layout.manifest()) {
        Ok(m) => m,
        Err(e) => {
            return Report {
                summary: None,
                problems: vec![format!("{e} (not an svdist dataset, or its manifest is damaged)")],
            };
        }
    };
    let mut problems = Vec::new();
    let images: Vec<(u64, CameraName)> = manifest
        .frames
        .iter()
        .flat_map(|f| manifest.cameras.iter().map(move |&c| (f.frame, c)))
        .collect();
    let checker = ImageChecker::new(layout.clone(), manifest);
    let checks: Vec<ImageCheck> = images.par_iter().map(|&(f, c)| checker.check(f, c)).collect();
    let manifest = checker.manifest();
    let mut stats = ImageStats::default();
    let mut lens_of: BTreeMap<String, Option<usize>> = BTreeMap::new();
    let mut seen = BTreeSet::new();
    for ((f, c), check) in images.iter().zip(&checks) {
        // A problem of the manifest (a scene it cannot rebuild) is reported once, not per image.
        problems.extend(check.problems.iter().filter(|p| seen.insert(p.as_str())).cloned());
        stats.add(&check.stats);
        lens_of.insert(image_name(*f, *c), check.stats.lens);
    }

    // Split files: as the manifest gives them, no image in two, no lens in train and test_unseen.
    let mut split_of: BTreeMap<String, Split> = BTreeMap::new();
    let mut lenses_in: BTreeMap<Split, BTreeSet<usize>> = BTreeMap::new();
    let mut splits = Vec::new();
    for split in Split::ALL {
        let file = layout.root.join(split.file_name());
        let expected: Vec<String> = manifest
            .sequences
            .iter()
            .filter(|s| s.split == split)
            .flat_map(|s| {
                // In range: the manifest's sequences tile its frames (`Manifest::check_consistent`).
                let frames = usize::try_from(s.first_frame)
                    .ok()
                    .and_then(|a| Some(a..a.checked_add(s.frames)?))
                    .and_then(|r| manifest.frames.get(r))
                    .unwrap_or_default();
                frames
                    .iter()
                    .filter(|f| f.listed)
                    .flat_map(|f| manifest.cameras.iter().map(move |&c| image_name(f.frame, c)))
            })
            .collect();
        let listed = match fs::read_to_string(&file).and_then(|t| parse_split_file(&t, &file)) {
            Ok(l) => l,
            Err(e) => {
                problems.push(e.to_string());
                Vec::new()
            }
        };
        if listed != expected && file.exists() {
            let first = listed
                .iter()
                .zip(&expected)
                .position(|(a, b)| a != b)
                .unwrap_or(listed.len().min(expected.len()));
            problems.push(at(
                &file,
                format!(
                    "lists {} images, the manifest's {split} split has {} (first difference at line {})",
                    listed.len(),
                    expected.len(),
                    first + 1
                ),
            ));
        }
        for name in &listed {
            if let Some(other) = split_of.insert(name.clone(), split) {
                problems.push(at(&file, format!("{name} is also in {}", other.file_name())));
            }
            match lens_of.get(name) {
                None => problems.push(at(&file, format!("{name} is not an image of this dataset"))),
                Some(Some(lens)) => {
                    lenses_in.entry(split).or_default().insert(*lens);
                }
                Some(None) => {}
            }
        }
        let entry = manifest.splits.get(split);
        splits.push(SplitSummary {
            split,
            sequences: entry.sequences.len(),
            images: listed.len(),
            lens_sets: lenses_in
                .get(&split)
                .map(|s| s.iter().copied().collect())
                .unwrap_or_default(),
        });
    }
    let unseen = lenses_in.get(&Split::TestUnseen).cloned().unwrap_or_default();
    for split in [Split::Train, Split::Val] {
        let shared: Vec<usize> = lenses_in
            .get(&split)
            .map(|s| s.intersection(&unseen).copied().collect())
            .unwrap_or_default();
        if !shared.is_empty() {
            problems.push(format!(
                "{}: splits are not disjoint by lens: lens sets {shared:?} appear in {split} and in test_unseen",
                layout.root.display()
            ));
        }
    }
    let held_out: BTreeSet<usize> = manifest.lens_sets.iter().filter(|l| l.held_out).map(|l| l.id).collect();
    if let Some(train) = lenses_in.get(&Split::Train)
        && let Some(l) = train.intersection(&held_out).next()
    {
        problems.push(format!(
            "{}: held-out lens set {l} appears in train",
            layout.root.display()
        ));
    }

    // Leftovers of an interrupted run.
    let mut dirs = vec![layout.root.clone()];
    dirs.extend(layout.all_folders());
    for dir in dirs {
        for t in fs::temp_files(&dir) {
            problems.push(at(
                &t.path,
                "temporary file of an interrupted run; run the same `svdist generate` again to finish",
            ));
        }
    }

    let summary = Summary {
        root: layout.root.clone(),
        generator: manifest.generator.clone(),
        seed: manifest.seed,
        resolution: manifest.resolution,
        sequences: manifest.sequences.len(),
        frames: manifest.frames.len() as u64,
        images: images.len() as u64,
        lens_sets: manifest.lens_sets.iter().map(|l| (l.id, l.pose, l.held_out)).collect(),
        splits,
        stats,
    };
    Report {
        summary: Some(summary),
        problems,
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "  dataset    {} ({}, seed {})",
            self.root.display(),
            self.generator,
            self.seed
        )?;
        writeln!(
            f,
            "  frames     {} in {} sequences, 4 cameras: {} images of {}×{}",
            self.frames, self.sequences, self.images, self.resolution[0], self.resolution[1]
        )?;
        let poses: Vec<String> = CameraName::ALL
            .iter()
            .map(|&cam| {
                let ids: Vec<String> = self
                    .lens_sets
                    .iter()
                    .filter(|l| l.1 == cam)
                    .map(|l| if l.2 { format!("{}*", l.0) } else { l.0.to_string() })
                    .collect();
                format!("{cam} {}", ids.join(" "))
            })
            .collect();
        writeln!(
            f,
            "  lenses     {} sets over {} poses: {}  (* held out: test_unseen only)",
            self.lens_sets.len(),
            CameraName::ALL.len(),
            poses.join(" · ")
        )?;
        for s in &self.splits {
            writeln!(
                f,
                "  {:<10} {} sequences, {} images, lens sets {:?}",
                s.split.as_str(),
                s.sequences,
                s.images,
                s.lens_sets
            )?;
        }
        let total: u64 = self.stats.classes.iter().sum();
        let hist: Vec<String> = SemanticClass::ALL
            .iter()
            .zip(self.stats.classes)
            .map(|(c, n)| format!("{} {:.1}%", c.name(), 100.0 * n as f64 / total.max(1) as f64))
            .collect();
        writeln!(f, "  classes    {}", hist.join(", "))?;
        if self.stats.valid > 0 {
            writeln!(
                f,
                "  distance   {:.3} – {:.3} m over the valid pixels ({:.1}% of all)",
                self.stats.distance_min,
                self.stats.distance_max,
                100.0 * self.stats.valid as f64 / self.stats.pixels.max(1) as f64
            )?;
        } else {
            writeln!(f, "  distance   no valid pixels")?;
        }
        Ok(())
    }
}
