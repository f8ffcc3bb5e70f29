//! Reading datasets into samples: svdist's layout (a `manifest.json` in the root) and the real
//! WoodScape release (`rgb_images`, `previous_images`, `calibration_data/calibration`,
//! `semantic_annotations/gtLabels`, `vehicle_data`; no distance, no sequences).
//!
//! A sample is one image with what a self-supervised or supervised distance network needs: the
//! neighbours t − 1 (the previous image) and t + 1 (the next frame of the sequence, svdist only),
//! the calibration, the semantics, the distance where the dataset has it, the ego motion between
//! the frames, the lens set and the split. Resizing to a network's size scales the calibration
//! exactly (`Camera::resized`) and uses the rules in [`crate::resize`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use svdist_camera::{Calibration, CameraName, Pose};

use crate::codec::{self, VehicleData};
use crate::error::{DatasetError, Result};
use crate::fs;
use crate::layout::{FileKind, Layout, image_name, parse_image_name};
use crate::manifest::Manifest;
use crate::resize::{resize_nearest, resize_u8};
use crate::splits::{Split, parse_split_file};

/// Which layout a dataset has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DatasetKind {
    /// Written by `svdist generate`.
    Svdist,
    /// WoodScape's release layout.
    WoodScape,
}

/// One image of a dataset, before its files are read.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// `00012_FV`.
    pub name: String,
    pub frame: u64,
    pub camera: CameraName,
    pub sequence: Option<usize>,
    /// The lens set (svdist datasets).
    pub lens_set: Option<usize>,
    /// The split whose file lists the image; None when no split file lists it.
    pub split: Option<Split>,
    /// Frame t + 1 of the same sequence (svdist datasets).
    pub next: Option<u64>,
}

/// Which entries to read; an empty list means "any".
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Filter {
    pub splits: Vec<Split>,
    pub cameras: Vec<CameraName>,
    pub lenses: Vec<usize>,
}

impl Filter {
    pub fn split(split: Split) -> Filter {
        Filter {
            splits: vec![split],
            ..Default::default()
        }
    }

    pub fn matches(&self, e: &Entry) -> bool {
        (self.splits.is_empty() || e.split.is_some_and(|s| self.splits.contains(&s)))
            && (self.cameras.is_empty() || self.cameras.contains(&e.camera))
            && (self.lenses.is_empty() || e.lens_set.is_some_and(|l| self.lenses.contains(&l)))
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Resize everything (and the calibration) to this width and height.
    pub size: Option<(u32, u32)>,
    /// Read t − 1 and t + 1.
    pub neighbours: bool,
    pub semantics: bool,
    pub distance: bool,
    pub instances: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            size: None,
            neighbours: true,
            semantics: true,
            distance: true,
            instances: false,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    /// sRGB, 3 bytes a pixel, row-major.
    pub data: Vec<u8>,
}

impl RgbImage {
    pub fn pixel(&self, u: u32, v: u32) -> [u8; 3] {
        let i = ((v * self.width + u) * 3) as usize;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct LabelMap<T> {
    pub width: u32,
    pub height: u32,
    pub data: Vec<T>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct DistanceMap {
    pub width: u32,
    pub height: u32,
    /// Metres from the optical centre; 0 where not valid.
    pub distance: Vec<f32>,
    pub valid: Vec<bool>,
}

/// The ego vehicle at a neighbour frame, relative to the target frame.
#[derive(Clone, Debug, PartialEq)]
pub struct NeighbourMotion {
    pub timestamp_us: i64,
    /// Neighbour time − target time, seconds (negative for t − 1).
    pub dt: f64,
    pub speed_kmh: f64,
    /// Vehicle → world at the neighbour, where the dataset has poses (svdist).
    pub vehicle_pose: Option<Pose>,
    /// Maps points of the target camera frame into the neighbour's camera frame.
    pub camera_to_neighbour: Option<Pose>,
    /// Distance the vehicle moved: from the poses where known, else WoodScape's rule
    /// (mean speed × |dt|).
    pub displacement: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct EgoMotion {
    pub timestamp_us: i64,
    pub speed_kmh: f64,
    /// Vehicle → world at the target frame (svdist).
    pub vehicle_pose: Option<Pose>,
    pub previous: Option<NeighbourMotion>,
    pub next: Option<NeighbourMotion>,
    /// The ego body's id in the instance map (svdist datasets).
    pub body_instance: Option<u16>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub entry: Entry,
    pub image: RgbImage,
    pub previous: Option<RgbImage>,
    pub next: Option<RgbImage>,
    /// At the sample's size.
    pub calibration: Calibration,
    pub semantics: Option<LabelMap<u8>>,
    pub instances: Option<LabelMap<u16>>,
    pub distance: Option<DistanceMap>,
    pub ego: Option<EgoMotion>,
}

pub struct Dataset {
    pub kind: DatasetKind,
    pub layout: Layout,
    pub manifest: Option<Manifest>,
    entries: Vec<Entry>,
}

fn read_split_files(layout: &Layout, required: bool) -> Result<BTreeMap<String, Split>> {
    let mut out = BTreeMap::new();
    for split in Split::ALL {
        let path = layout.root.join(split.file_name());
        if !required && !path.exists() {
            continue;
        }
        for name in parse_split_file(&fs::read_to_string(&path)?, &path)? {
            out.insert(name, split);
        }
    }
    Ok(out)
}

impl Dataset {
    /// Opens a dataset: svdist's layout if the root has a `manifest.json`, else WoodScape's.
    pub fn open(root: impl AsRef<Path>) -> Result<Dataset> {
        let layout = Layout::new(root.as_ref());
        if layout.manifest().exists() {
            Self::open_svdist(layout)
        } else if layout.folder(FileKind::Rgb).is_dir() {
            Self::open_woodscape(layout)
        } else {
            Err(DatasetError::Invalid(format!(
                "{}: not a dataset: no manifest.json (svdist) and no rgb_images/ (WoodScape)",
                layout.root.display()
            )))
        }
    }

    fn open_svdist(layout: Layout) -> Result<Dataset> {
        // Also checks that the manifest's parts agree (the same check `svdist inspect` makes), so
        // that every index below is in range.
        let manifest = Manifest::load(&layout.manifest())?;
        let listed = read_split_files(&layout, true)?;
        let mut entries = Vec::with_capacity(manifest.frames.len() * 4);
        for f in &manifest.frames {
            let seq = manifest.sequences.get(f.sequence).ok_or_else(|| {
                DatasetError::corrupt(
                    layout.manifest(),
                    format!("frame {} names sequence {}, which it lacks", f.frame, f.sequence),
                )
            })?;
            for &cam in &manifest.cameras {
                let name = image_name(f.frame, cam);
                entries.push(Entry {
                    split: listed.get(&name).copied(),
                    name,
                    frame: f.frame,
                    camera: cam,
                    sequence: Some(f.sequence),
                    lens_set: seq.lens(cam),
                    next: f.frame.checked_add(1).filter(|&n| seq.contains(n)),
                });
            }
        }
        Ok(Dataset {
            kind: DatasetKind::Svdist,
            layout,
            manifest: Some(manifest),
            entries,
        })
    }

    fn open_woodscape(layout: Layout) -> Result<Dataset> {
        let listed = read_split_files(&layout, false)?;
        let dir = layout.folder(FileKind::Rgb);
        let mut entries = Vec::new();
        for e in std::fs::read_dir(&dir).map_err(|e| DatasetError::read(&dir, e))? {
            let e = e.map_err(|e| DatasetError::read(&dir, e))?;
            let file = e.file_name();
            let Some(file) = file.to_str() else { continue };
            if !file.ends_with(".png") {
                continue;
            }
            let Some((frame, camera)) = parse_image_name(file) else {
                continue;
            };
            let name = image_name(frame, camera);
            entries.push(Entry {
                split: listed.get(&name).copied(),
                name,
                frame,
                camera,
                sequence: None,
                lens_set: None,
                next: None,
            });
        }
        entries.sort_by_key(|a| (a.frame, a.camera));
        Ok(Dataset {
            kind: DatasetKind::WoodScape,
            layout,
            manifest: None,
            entries,
        })
    }

    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    pub fn select(&self, filter: &Filter) -> Vec<&Entry> {
        self.entries.iter().filter(|e| filter.matches(e)).collect()
    }

    pub fn entry(&self, name: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.name == name)
    }

    fn path(&self, kind: FileKind, frame: u64, cam: CameraName) -> PathBuf {
        self.layout.path(kind, frame, cam)
    }

    fn rgb(&self, path: &Path, size: (u32, u32)) -> Result<RgbImage> {
        let img = decode_png_sized(path, size)?;
        Ok(RgbImage {
            width: img.width(),
            height: img.height(),
            data: img.into_rgb8().into_raw(),
        })
    }

    fn vehicle(&self, path: &Path) -> Result<VehicleData> {
        VehicleData::parse(&fs::read(path)?, path)
    }

    /// Reads one sample.
    pub fn load(&self, entry: &Entry, options: &LoadOptions) -> Result<Sample> {
        let (frame, cam) = (entry.frame, entry.camera);
        let calibration = Calibration::load(self.path(FileKind::Calibration, frame, cam))?;
        let size = calibration.camera.size();
        let image = self.rgb(&self.path(FileKind::Rgb, frame, cam), size)?;
        let mut previous = None;
        let mut next = None;
        if options.neighbours {
            let p = self.path(FileKind::Previous, frame, cam);
            if self.kind == DatasetKind::Svdist || p.exists() {
                previous = Some(self.rgb(&p, size)?);
            }
            if let Some(n) = entry.next {
                next = Some(self.rgb(&self.path(FileKind::Rgb, n, cam), size)?);
            }
        }
        let semantics = if options.semantics {
            let p = self.path(FileKind::GtLabels, frame, cam);
            let img = decode_png_sized(&p, size)?;
            if img.color() != image::ColorType::L8 {
                return Err(DatasetError::corrupt(
                    &p,
                    format!("is {:?}, expected 8-bit class ids (L8)", img.color()),
                ));
            }
            Some(LabelMap {
                width: size.0,
                height: size.1,
                data: img.into_luma8().into_raw(),
            })
        } else {
            None
        };
        let instances = if options.instances {
            let p = self.path(FileKind::Instance, frame, cam);
            let img = decode_png_sized(&p, size)?;
            Some(LabelMap {
                width: size.0,
                height: size.1,
                data: img.into_luma16().into_raw(),
            })
        } else {
            None
        };
        let distance = match (options.distance, self.kind) {
            (true, DatasetKind::Svdist) => {
                let p = self.path(FileKind::Distance, frame, cam);
                let bytes = fs::read(&p)?;
                // The header first: a file that declares another size is not decoded.
                check_size(&p, codec::exr_size(&bytes, &p)?, size, CALIBRATED)?;
                let d = codec::decode_distance_exr(&bytes, &p)?;
                check_size(&p, (d.width, d.height), size, CALIBRATED)?;
                let n = size.0 as usize * size.1 as usize;
                if d.distance.len() != n || d.valid.len() != n {
                    return Err(DatasetError::corrupt(
                        &p,
                        format!(
                            "channels hold {} and {} samples, a {}×{} image has {n}",
                            d.distance.len(),
                            d.valid.len(),
                            size.0,
                            size.1
                        ),
                    ));
                }
                Some(DistanceMap {
                    width: d.width,
                    height: d.height,
                    distance: d.distance,
                    valid: d.valid,
                })
            }
            _ => None,
        };
        let ego = self.ego_motion(entry, &calibration)?;
        let sample = Sample {
            entry: entry.clone(),
            image,
            previous,
            next,
            calibration,
            semantics,
            instances,
            distance,
            ego,
        };
        match options.size {
            Some((w, h)) if (w, h) != size => resized(sample, w, h),
            _ => Ok(sample),
        }
    }

    /// The instance polygons of an image (`instance_annotations/*.json`, svdist's or WoodScape's).
    pub fn load_polygons(&self, entry: &Entry) -> Result<crate::annotations::InstancePolygons> {
        let p = self.path(FileKind::InstancePolygons, entry.frame, entry.camera);
        crate::annotations::parse_instance_json(&fs::read(&p)?, &p)
    }

    /// The 2D boxes of an image (`box_2d_annotations/*.txt`), in file order.
    pub fn load_boxes(&self, entry: &Entry) -> Result<Vec<crate::annotations::Box2d>> {
        let p = self.path(FileKind::Boxes2d, entry.frame, entry.camera);
        crate::annotations::parse_boxes(&fs::read(&p)?, &p)
    }

    /// The motion labels of an image (`motion_annotations/gtLabels`): 0 static, above 0 moving.
    pub fn load_motion(&self, entry: &Entry) -> Result<LabelMap<u8>> {
        let p = self.path(FileKind::MotionGtLabels, entry.frame, entry.camera);
        let img = codec::decode_png(&fs::read(&p)?, &p)?;
        if img.color() != image::ColorType::L8 {
            return Err(DatasetError::corrupt(
                &p,
                format!("is {:?}, expected 8-bit motion labels (L8)", img.color()),
            ));
        }
        Ok(LabelMap {
            width: img.width(),
            height: img.height(),
            data: img.into_luma8().into_raw(),
        })
    }

    /// Ego motion from vehicle_data: svdist's files carry poses; WoodScape's carry timestamp and
    /// speed only (then only the displacement is known). None where the dataset has no vehicle
    /// data for the image.
    fn ego_motion(&self, entry: &Entry, calibration: &Calibration) -> Result<Option<EgoMotion>> {
        let (frame, cam) = (entry.frame, entry.camera);
        let here_path = self.path(FileKind::VehicleData, frame, cam);
        if self.kind == DatasetKind::WoodScape && !here_path.exists() {
            return Ok(None);
        }
        let here = self.vehicle(&here_path)?;
        let extrinsic = calibration.extrinsic.pose();
        let relative = |n: &VehicleData| neighbour_motion(&here, n, extrinsic);
        let prev_path = self.path(FileKind::VehicleDataPrevious, frame, cam);
        let previous = if self.kind == DatasetKind::Svdist || prev_path.exists() {
            Some(relative(&self.vehicle(&prev_path)?))
        } else {
            None
        };
        let next = match entry.next {
            Some(n) => Some(relative(&self.vehicle(&self.path(FileKind::VehicleData, n, cam))?)),
            None => None,
        };
        Ok(Some(EgoMotion::new(&here, previous, next)))
    }
}

impl EgoMotion {
    pub fn new(here: &VehicleData, previous: Option<NeighbourMotion>, next: Option<NeighbourMotion>) -> EgoMotion {
        EgoMotion {
            timestamp_us: here.timestamp,
            speed_kmh: here.ego_speed,
            vehicle_pose: here.ego_pose.map(|p| p.pose()),
            previous,
            next,
            body_instance: here.ego_body_instance,
        }
    }
}

/// The ego motion from the vehicle data `here` to a neighbour's, `n`, seen from a camera mounted
/// at `extrinsic` (camera → vehicle).
pub fn neighbour_motion(here: &VehicleData, n: &VehicleData, extrinsic: Pose) -> NeighbourMotion {
    // In i128: timestamps come from files, and their difference may not fit an i64.
    let dt = (n.timestamp as i128 - here.timestamp as i128) as f64 * 1e-6;
    let poses = here.ego_pose.zip(n.ego_pose).map(|(a, b)| (a.pose(), b.pose()));
    let camera_to_neighbour = poses.map(|(a, b)| (b * extrinsic).inverse() * (a * extrinsic));
    let displacement = match poses {
        Some((a, b)) => (b.translation - a.translation).length(),
        None => 0.5 * (here.ego_speed + n.ego_speed) / 3.6 * dt.abs(),
    };
    NeighbourMotion {
        timestamp_us: n.timestamp,
        dt,
        speed_kmh: n.ego_speed,
        vehicle_pose: n.ego_pose.map(|p| p.pose()),
        camera_to_neighbour,
        displacement,
    }
}

/// Decodes a PNG whose header declares `size` (a file that declares another size is not decoded,
/// nor its pixels allocated).
fn decode_png_sized(path: &Path, size: (u32, u32)) -> Result<image::DynamicImage> {
    let bytes = fs::read(path)?;
    let (w, h, _) = codec::png_header(&bytes, path)?;
    check_size(path, (w, h), size, CALIBRATED)?;
    let img = codec::decode_png(&bytes, path)?;
    check_size(path, (img.width(), img.height()), size, CALIBRATED)?;
    Ok(img)
}

/// The reader takes an image's size from its calibration.
const CALIBRATED: &str = "its calibration says";

/// Refuses a file whose size is not `want`; `source` says where `want` comes from.
pub(crate) fn check_size(path: &Path, got: (u32, u32), want: (u32, u32), source: &str) -> Result<()> {
    if got != want {
        return Err(DatasetError::corrupt(
            path,
            format!("is {}×{}, {source} {}×{}", got.0, got.1, want.0, want.1),
        ));
    }
    Ok(())
}

fn resize_rgb(img: &RgbImage, w: u32, h: u32) -> RgbImage {
    RgbImage {
        width: w,
        height: h,
        data: resize_u8(&img.data, img.width, img.height, 3, w, h),
    }
}

fn resized(s: Sample, w: u32, h: u32) -> Result<Sample> {
    let camera = s.calibration.camera.resized(w, h).map_err(|e| {
        DatasetError::Invalid(format!(
            "{}: cannot resize its calibration to {w}×{h}: {e}",
            s.entry.name
        ))
    })?;
    Ok(Sample {
        image: resize_rgb(&s.image, w, h),
        previous: s.previous.as_ref().map(|i| resize_rgb(i, w, h)),
        next: s.next.as_ref().map(|i| resize_rgb(i, w, h)),
        semantics: s.semantics.map(|l| LabelMap {
            width: w,
            height: h,
            data: resize_nearest(&l.data, l.width, l.height, w, h),
        }),
        instances: s.instances.map(|l| LabelMap {
            width: w,
            height: h,
            data: resize_nearest(&l.data, l.width, l.height, w, h),
        }),
        distance: s.distance.map(|d| DistanceMap {
            width: w,
            height: h,
            distance: resize_nearest(&d.distance, d.width, d.height, w, h),
            valid: resize_nearest(&d.valid, d.width, d.height, w, h),
        }),
        calibration: Calibration {
            camera,
            ..s.calibration
        },
        entry: s.entry,
        ego: s.ego,
    })
}
