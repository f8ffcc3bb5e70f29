//! View synthesis against a rendered dataset's exact ground truth: the previous and next frames,
//! warped into frame t with the true distance and the dataset's ego poses, reproduce it, and
//! wrong poses do not.

#[path = "../trainer/tests/common/mod.rs"]
mod trainer_common;

use std::path::Path;
use std::sync::OnceLock;

use burn::prelude::*;
use svdist_camera::{CameraName, Pose};
use svdist_datasets::reader::{RgbImage, Sample};
use svdist_datasets::{Dataset, GenerateConfig, GenerateOptions, LoadOptions, Preset, generate};
use svdist_trainer::dynamic_mask::{S_DC, in_classes, labels_tensor, mu_t};
use svdist_trainer::projection::{LensTensor, rays};
use svdist_trainer::view_synthesis::{Synthesis, pose_tensors, synthesise, warp_nearest};
use trainer_common::values;

/// A tiny dataset rendered once for this binary: one sequence of two frames at 256×194.
fn dataset() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let mut config = GenerateConfig::preset(Preset::Tiny);
        config.sequences = 1;
        config.frames = 2;
        config.resolution = [256, 194];
        generate(&config, &GenerateOptions::new(dir.path())).expect("the renderer (lavapipe) generates a dataset");
        dir
    })
    .path()
}

fn rgb_tensor(image: &RgbImage, device: &Device) -> Tensor<4> {
    let n = (image.width * image.height) as usize;
    let mut data = vec![0.0f32; 3 * n];
    for i in 0..n {
        for c in 0..3 {
            data[c * n + i] = image.data[3 * i + c] as f32 / 255.0;
        }
    }
    Tensor::from_data(
        TensorData::new(data, [1, 3, image.height as usize, image.width as usize]),
        device,
    )
}

/// Mean |Î − I| over the three channels on `mask` (0/1 per pixel), and the pixel count.
fn photometric_error(synthesised: Tensor<4>, target: Tensor<4>, mask: &[f32]) -> (f64, usize) {
    let n = mask.len();
    let diff = values((synthesised - target).abs());
    let (mut sum, mut count) = (0.0f64, 0usize);
    for (i, &m) in mask.iter().enumerate() {
        if m > 0.0 {
            sum += (0..3).map(|c| diff[c * n + i] as f64).sum::<f64>() / 3.0;
            count += 1;
        }
    }
    (sum / count.max(1) as f64, count)
}

struct Warped {
    synthesis: Synthesis,
    distance_valid: Tensor<4>,
}

fn warp_with(sample: &Sample, source: &RgbImage, pose: &Pose, device: &Device) -> Warped {
    let camera = sample.calibration.camera;
    let (w, h) = camera.size();
    let (ray, ray_valid) = rays(&camera, device);
    let d = sample.distance.as_ref().unwrap();
    let shape = [1, 1, h as usize, w as usize];
    let distance = Tensor::from_data(TensorData::new(d.distance.clone(), shape), device);
    let distance_valid = Tensor::from_data(
        TensorData::new(d.valid.iter().map(|&v| v as u8 as f32).collect::<Vec<_>>(), shape),
        device,
    );
    let (rotation, translation) = pose_tensors(&[*pose], device);
    let synthesis = synthesise(
        rgb_tensor(source, device),
        &[LensTensor::new(&camera)],
        ray,
        ray_valid,
        distance,
        rotation,
        translation,
    )
    .unwrap();
    Warped {
        synthesis,
        distance_valid,
    }
}

/// The pose moved 0.3 m along the camera's x axis, or turned 2° about its y axis.
fn wrong_poses(pose: &Pose) -> [(&'static str, Pose); 2] {
    let turn = Pose::looking(
        Pose::IDENTITY.translation,
        [2f64.to_radians().sin(), 0.0, 2f64.to_radians().cos()].into(),
        [1.0, 0.0, 0.0].into(),
    );
    let shift = Pose::new(Pose::IDENTITY.rotation, [0.3, 0.0, 0.0].into());
    [("0.3 m off", shift * *pose), ("2° off", turn * *pose)]
}

/// The rendered previous and next frames, warped into frame t with the exact distance and
/// the dataset's ego poses, reproduce frame t on static pixels (mean absolute error < 0.02 of full
/// scale; measured 0.009–0.012) and a pose 0.3 m or 2° off gives at least twice that on the same
/// pixels (measured 2.4–3.8×: the tiny preset's textures are smooth at 256×194).
/// Static: valid distance, in view of the source, neither void nor a dynamic class in the target,
/// and not landing on void or a dynamic class in the source. The ego body is void and moves with
/// the camera, so it covers the same pixels in every frame: ground near the car that the body
/// hides in the source must be left out. The next frame's labels are on disk (μ_t proper); the
/// previous frame has only its image, so the target's own void pixels stand for the source's
/// body there.
#[test]
fn exact_distance_and_pose_warp_rendered_neighbours_onto_the_target() {
    let data = Dataset::open(dataset()).unwrap();
    let device = Device::flex();
    let options = LoadOptions {
        neighbours: true,
        semantics: true,
        distance: true,
        ..Default::default()
    };
    let void = [0u8];
    let void_and_dynamic: Vec<u8> = std::iter::once(0).chain(S_DC).collect();
    let keep = |labels: Tensor<4>, classes: &[u8]| in_classes(labels, classes).neg().add_scalar(1.0);
    for cam in CameraName::ALL {
        let entry = data
            .entries()
            .iter()
            .find(|e| e.camera == cam && e.next.is_some())
            .unwrap();
        let sample = data.load(entry, &options).unwrap();
        let next_entry = data
            .entries()
            .iter()
            .find(|e| e.camera == cam && Some(e.frame) == entry.next)
            .unwrap();
        let next_labels = data.load(next_entry, &options).unwrap().semantics.unwrap();
        let ego = sample.ego.as_ref().unwrap();
        let target = rgb_tensor(&sample.image, &device);
        let target_labels = labels_tensor(sample.semantics.as_ref().unwrap(), &device);
        let target_static = keep(target_labels.clone(), &void_and_dynamic);
        let neighbours = [
            (
                "previous",
                ego.previous.as_ref().unwrap(),
                sample.previous.as_ref().unwrap(),
            ),
            ("next", ego.next.as_ref().unwrap(), sample.next.as_ref().unwrap()),
        ];
        for (which, motion, source) in neighbours {
            let pose = motion.camera_to_neighbour.unwrap();
            let right = warp_with(&sample, source, &pose, &device);
            let grid = right.synthesis.grid.clone();
            let source_ok = if which == "next" {
                let warped = warp_nearest(labels_tensor(&next_labels, &device), grid);
                mu_t(target_labels.clone(), warped.clone(), &S_DC) * keep(warped, &void)
            } else {
                keep(warp_nearest(target_labels.clone(), grid), &void)
            };
            let mask = right.distance_valid.clone() * right.synthesis.valid.clone() * target_static.clone() * source_ok;
            let (err, count) = photometric_error(right.synthesis.image.clone(), target.clone(), &values(mask.clone()));
            let total = (sample.image.width * sample.image.height) as usize;
            let mut report = format!(
                "{cam} {which} (moved {:.3} m): exact {err:.4} on {count} px",
                motion.displacement
            );
            assert!(count > total / 10, "{cam} {which}: only {count} static pixels");
            assert!(
                err < 0.02,
                "{cam} {which}: mean photometric error {err} with the exact pose"
            );
            for (how, wrong) in wrong_poses(&pose) {
                let off = warp_with(&sample, source, &wrong, &device);
                let both = values(mask.clone() * off.synthesis.valid);
                let (err_off, _) = photometric_error(off.synthesis.image, target.clone(), &both);
                let (err_here, _) = photometric_error(right.synthesis.image.clone(), target.clone(), &both);
                report += &format!("; {how} {err_off:.4} ({:.1}×)", err_off / err_here);
                assert!(
                    err_off > 2.0 * err_here,
                    "{cam} {which}: {how} gives {err_off}, the exact pose {err_here} on the same pixels"
                );
            }
            eprintln!("{report}");
        }
    }
}
