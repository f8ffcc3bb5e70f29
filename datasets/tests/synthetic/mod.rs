//! A small, valid svdist dataset built on the CPU, without a GPU: the manifest, split files,
//! calibrations and vehicle data the generator writes for a config (vehicle data from the scene
//! the manifest's scene config and seed give), with synthetic pixels that pass every check
//! (void sky above, road below with valid distances, no single-colour image). The tests that
//! need no renderer start from it.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use svdist_camera::CameraName;
use svdist_datasets::codec::{self, VehicleData};
use svdist_datasets::expected::SequenceEgo;
use svdist_datasets::{FileKind, GenerateConfig, Layout, Plan, Preset};

#[path = "../common/scratch.rs"]
mod scratch;
pub use scratch::scratch;

/// Three sequences (train, val, test_unseen) of two frames at 160×121, small scene textures.
pub const CONFIG: &str = "sequences = 3\nframes = 2\nresolution = [160, 121]\n\
                          [scene.parking-lot]\ntexture_size = 16\nground_texture_size = 16\n\
                          [scene.street]\ntexture_size = 16\nground_texture_size = 16\n";

pub fn config() -> GenerateConfig {
    GenerateConfig::from_toml_str(Preset::Tiny, CONFIG, "synthetic.toml").unwrap()
}

/// The files of one image, as the generator would write them with these pixels.
pub fn image_files(plan: &Plan, egos: &[SequenceEgo], frame: u64, cam: CameraName) -> Vec<(FileKind, Vec<u8>)> {
    let (seq, k) = plan.locate(frame);
    let (w, h) = (plan.config.width(), plan.config.height());
    let n = (w * h) as usize;
    let horizon = h / 2;
    let salt = (frame as u32 * 7 + cam.index() as u32 * 13) as u8;
    let mut rgb = Vec::with_capacity(n * 3);
    let mut previous = Vec::with_capacity(n * 3);
    let mut class = Vec::with_capacity(n);
    let mut distance = Vec::with_capacity(n);
    let mut valid = Vec::with_capacity(n);
    let mut instance = Vec::with_capacity(n);
    for v in 0..h {
        for u in 0..w {
            let ground = v >= horizon;
            rgb.extend([(u as u8).wrapping_add(salt), v as u8, if ground { 90 } else { 200 }]);
            previous.extend([(u as u8).wrapping_add(salt).wrapping_add(1), v as u8, 120]);
            class.push(if ground { 1 } else { 0 });
            distance.push(if ground { 1.5 + 0.25 * (h - v) as f32 } else { 0.0 });
            valid.push(ground);
            instance.push(if ground && u < 8 { 3 } else { 0 });
        }
    }
    let t = seq.time(k as i64, plan.frame_rate());
    let t_prev = seq.time(k as i64 - 1, plan.frame_rate());
    let ego = &egos[seq.index];
    let annotations = svdist_datasets::annotations::encode_files(
        &svdist_datasets::layout::image_name(frame, cam),
        (w, h),
        (&class, &instance),
        &[],
        ego.body_instance,
        codec::Encoding::default(),
    )
    .unwrap();
    let mut files = vec![
        (FileKind::Rgb, codec::encode_rgb_png(w, h, &rgb)),
        (FileKind::Previous, codec::encode_rgb_png(w, h, &previous)),
        (FileKind::GtLabels, codec::encode_gray8_png(w, h, &class)),
        (
            FileKind::RgbLabels,
            codec::encode_rgb_png(w, h, &codec::rgb_labels(&class)),
        ),
        (FileKind::Distance, codec::encode_distance_exr(w, h, &distance, &valid)),
        (FileKind::Instance, codec::encode_gray16_png(w, h, &instance)),
        (FileKind::Calibration, plan.calibration(seq, cam).to_json().into_bytes()),
        (FileKind::VehicleData, ego.vehicle_file(seq.index, frame, t)),
        (
            FileKind::VehicleDataPrevious,
            ego.vehicle_file(seq.index, frame, t_prev),
        ),
    ];
    files.extend(annotations);
    files
}

/// Every file of the synthetic dataset, relative path → bytes.
pub fn build(config: &GenerateConfig) -> BTreeMap<PathBuf, Vec<u8>> {
    let plan = Plan::new(config).unwrap();
    let manifest = plan.manifest();
    let egos: Vec<SequenceEgo> = manifest
        .sequences
        .iter()
        .map(|s| SequenceEgo::of_sequence(&manifest, s).unwrap())
        .collect();
    let layout = Layout::new("");
    let mut out = BTreeMap::new();
    out.insert(PathBuf::from("manifest.json"), manifest.to_bytes());
    for (split, text) in plan.split_files() {
        out.insert(PathBuf::from(split.file_name()), text.into_bytes());
    }
    for frame in 0..plan.frame_count() {
        for cam in CameraName::ALL {
            for (kind, bytes) in image_files(&plan, &egos, frame, cam) {
                out.insert(layout.path(kind, frame, cam), bytes);
            }
        }
    }
    out
}

/// The synthetic dataset's files, built once per test binary.
pub fn files() -> &'static BTreeMap<PathBuf, Vec<u8>> {
    static FILES: OnceLock<BTreeMap<PathBuf, Vec<u8>>> = OnceLock::new();
    FILES.get_or_init(|| build(&config()))
}

pub fn write(root: &Path, files: &BTreeMap<PathBuf, Vec<u8>>) {
    for (rel, bytes) in files {
        let p = root.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

/// A fresh copy of the synthetic dataset.
pub fn copy(name: &str) -> tempfile::TempDir {
    let dir = scratch(name);
    write(dir.path(), files());
    dir
}

pub fn parse_vehicle(bytes: &[u8]) -> VehicleData {
    VehicleData::parse(bytes, Path::new("vehicle.json")).unwrap()
}
