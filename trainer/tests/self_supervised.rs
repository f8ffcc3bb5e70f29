//! Self-supervised training without rendering: the photometric loss's gradient with respect to
//! distance against finite differences, and the WoodScape-shaped fixture one flag away from real
//! data. Training on rendered datasets is in the workspace's `tests/train_self_supervised.rs`.

mod common;

use burn::prelude::*;
use common::{log, self_supervised, serial, values, woodscape_fixture};
use svdist_camera::{Camera, Pose, RadialPoly};
use svdist_trainer::losses::{ReconstructionConfig, RobustLossConfig, Source, reconstruction_loss};
use svdist_trainer::projection::{LensTensor, grid_to_pixel, rays};
use svdist_trainer::self_supervised::{Mode, PoseSource, SelfSupervisedConfig};
use svdist_trainer::training::{TrainConfig, latest_checkpoint, train};
use svdist_trainer::view_synthesis::{pose_tensors, synthesise};

/// A texture of a few sinusoids per channel in [0.1, 0.9], with periods of 5–9 px: sharp enough
/// that a tenth of a pixel changes the sampled colour clearly.
fn texture(h: usize, w: usize, device: &Device) -> Tensor<4> {
    let mut data = vec![0.0f32; 3 * h * w];
    for c in 0..3 {
        for y in 0..h {
            for x in 0..w {
                let (xf, yf, cf) = (x as f64, y as f64, c as f64);
                let v = 0.5
                    + 0.2 * (0.9 * xf + 0.4 * yf + cf).sin()
                    + 0.1 * (0.3 * xf - 1.1 * yf + 2.0 * cf).sin()
                    + 0.1 * (0.7 * yf + 0.2 * xf * (1.0 + cf)).cos();
                data[(c * h + y) * w + x] = v as f32;
            }
        }
    }
    Tensor::from_data(TensorData::new(data, [1, 3, h, w]), device)
}

/// The case of the gradient check, on one device: a WoodScape front lens at 128×96, a textured
/// source frame, the camera moved 0.5 m sideways and 0.3 m forward and turned 3°, the target
/// synthesised from the source at a smooth "true" distance of 3–5 m, and a pixel patch that
/// alone counts in the loss.
struct Case {
    camera: Camera,
    pose: Pose,
    truth: Vec<f32>,
    patch: Vec<f32>,
}

const W: usize = 128;
const H: usize = 96;

impl Case {
    fn new() -> Case {
        let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
            .unwrap()
            .resized(W as u32, H as u32)
            .unwrap();
        let turn = 3f64.to_radians();
        let pose = Pose::new(
            Pose::looking(
                [0.0, 0.0, 0.0].into(),
                [turn.sin(), 0.0, turn.cos()].into(),
                [1.0, 0.0, 0.0].into(),
            )
            .rotation,
            [-0.5, 0.0, -0.3].into(),
        );
        let truth = (0..W * H)
            .map(|i| {
                let (u, v) = ((i % W) as f64, (i / W) as f64);
                (3.0 + 2.0 * v / H as f64 + 0.3 * (u / 9.0).sin()) as f32
            })
            .collect();
        // f32 holds the mean over the counted pixels to ~1e-7 of its value; over the whole image
        // (≈ 10⁴ pixels) one pixel's share of the loss would drown in that rounding, over a
        // 20×16 patch it is far above it. The masks are part of the loss's definition, so
        // restricting them is still the loss that training differentiates.
        let patch = (0..W * H)
            .map(|i| ((54..74).contains(&(i % W)) && (40..56).contains(&(i / W))) as u8 as f32)
            .collect();
        Case {
            camera,
            pose,
            truth,
            patch,
        }
    }

    fn image(&self, distance: Vec<f32>, device: &Device) -> Tensor<4> {
        Tensor::from_data(TensorData::new(distance, [1, 1, H, W]), device)
    }

    /// Where every target pixel samples the source, in source pixels `[1, 2, h, w]`, and L_r, for
    /// `distance` (a leaf tensor on `device`).
    fn loss(&self, distance: Tensor<4>, device: &Device) -> (Tensor<4>, Tensor<1>) {
        let lens = [LensTensor::new(&self.camera)];
        let (ray, ray_valid) = rays(&self.camera, device);
        let (rotation, translation) = pose_tensors(&[self.pose], device);
        let source = texture(H, W, device);
        let target = synthesise(
            source.clone(),
            &lens,
            ray.clone(),
            ray_valid.clone(),
            self.image(self.truth.clone(), device),
            rotation.clone(),
            translation.clone(),
        )
        .unwrap()
        .image;
        let synth = synthesise(source.clone(), &lens, ray, ray_valid, distance, rotation, translation).unwrap();
        let pixels = grid_to_pixel(synth.grid.clone(), W as u32, H as u32);
        let robust = RobustLossConfig::new().init(device);
        let rec = reconstruction_loss(
            // Auto-masking off: its mask is piecewise constant in the distance, so a finite
            // difference could step across one of its jumps.
            &ReconstructionConfig::new().with_auto_mask(false),
            &robust,
            target,
            &[Source {
                warped: synth.image,
                unwarped: source,
                valid: synth.valid * self.image(self.patch.clone(), device),
            }],
        );
        (pixels, rec.loss)
    }
}

/// Test 1: ∂L_r/∂D from autodiff (through the rays, the pose, the lens's projection, bilinear
/// sampling, SSIM and the robust loss) equals central finite differences of the same loss on the
/// plain device. Bilinear sampling is only piecewise smooth: the checked pixels are those whose
/// sample point stays ≥ 0.1 px from every source pixel-centre line over the whole step, and the
/// step (h = 0.04 m) moves it 0.05–0.11 px. Tolerance: |autodiff − fd| ≤ 1% of |fd| + 0.5% of
/// the largest |fd| of the checked pixels (the second part for pixels whose gradient is a near
/// cancellation of their own and their SSIM neighbours' terms). Measured: gradients 3e-5 to
/// 1e-3, worst error 0.19% of the largest (1.4e-6 absolute), the others within 0.5% of their own.
#[test]
fn photometric_gradient_with_respect_to_distance_matches_finite_differences() {
    let case = Case::new();
    let ad = Device::flex().autodiff();
    // The distance under test: 0–20% too far in a smooth pattern, so that the residuals are
    // neither zero (where the loss's gradient vanishes) nor saturated.
    let off: Vec<f32> = case
        .truth
        .iter()
        .enumerate()
        .map(|(i, &t)| t * (1.0 + 0.2 * (0.5 + 0.5 * ((i % W) as f32 / 5.0).sin())))
        .collect();
    let d = case.image(off.clone(), &ad).require_grad();
    let (_, loss) = case.loss(d.clone(), &ad);
    let grads = loss.backward();
    let autodiff = values(d.grad(&grads).unwrap());

    let plain = Device::flex();
    let h = 0.04f32;
    let (pixels, loss0) = case.loss(case.image(off.clone(), &plain), &plain);
    let (pixels, loss0) = (values(pixels), values(loss0)[0]);
    let n = W * H;
    let with = |i: usize, delta: f32| {
        let mut d = off.clone();
        d[i] += delta;
        let (p, l) = case.loss(case.image(d, &plain), &plain);
        (values(p), values(l)[0])
    };
    // Candidates: the patch's interior, every seventh pixel (spread over it), until eight pass
    // the smoothness test.
    let mut checked = Vec::new();
    for i in (0..n).step_by(7) {
        let (u, v) = (i % W, i / W);
        if !((56..72).contains(&u) && (42..54).contains(&v)) || checked.len() == 8 {
            continue;
        }
        let (plus, l_plus) = with(i, h);
        let (minus, l_minus) = with(i, -h);
        let smooth = [0, n].iter().all(|&axis| {
            let (a, b) = (plus[axis + i], minus[axis + i]);
            a.floor() == b.floor() && [a, b].iter().all(|x| (0.1..0.9).contains(&(x - x.floor())))
        });
        if smooth {
            let moved = (plus[i] - minus[i]).hypot(plus[n + i] - minus[n + i]);
            checked.push((i, (l_plus - l_minus) / (2.0 * h), pixels[i], pixels[n + i], moved));
        }
    }
    assert_eq!(
        checked.len(),
        8,
        "too few pixels sample the source away from centre lines"
    );
    let largest = checked.iter().map(|c| c.1.abs()).fold(0.0f32, f32::max);
    assert!(
        largest > 0.0,
        "the loss does not depend on distance at all (L_r = {loss0})"
    );
    let mut worst = 0.0f32;
    for (i, fd, su, sv, moved) in checked {
        let got = autodiff[i];
        let err = (got - fd).abs();
        eprintln!(
            "pixel ({}, {}) samples ({su:.2}, {sv:.2}), the step moves it {moved:.3} px: autodiff {got:.4e}, fd {fd:.4e}",
            i % W,
            i / W
        );
        assert!(
            err <= 0.01 * fd.abs() + 0.005 * largest,
            "∂L_r/∂D at ({}, {}): autodiff {got}, finite differences {fd}",
            i % W,
            i / W
        );
        worst = worst.max(err / largest);
    }
    eprintln!("L_r {loss0:.4}; worst |autodiff − fd| / max |fd| = {worst:.2e}");
    // Outside the counted patch and its 3×3 SSIM neighbourhood nothing depends on distance.
    assert!(autodiff.iter().enumerate().all(|(i, &g)| {
        let (u, v) = (i % W, i / W);
        ((52..76).contains(&u) && (38..58).contains(&v)) || g == 0.0
    }));
}

/// Test 2: the WoodScape-shaped fixture trains self-supervised with `--pose net` (WoodScape has
/// no ego poses, only speed and timestamps for the translation's length): of its two train
/// images only 00000_FV has a previous frame, and training goes on with that one. `--pose gt`
/// and the supervised mode fail, each saying why.
#[test]
fn woodscape_fixture_trains_with_the_pose_network_and_refuses_what_it_cannot() {
    let data = woodscape_fixture();
    let _serial = serial();
    let device = Device::flex();
    let started = std::time::Instant::now();
    let run = tempfile::tempdir().unwrap();
    let summary = train(data, run.path(), &self_supervised(2, PoseSource::Net), false, &device).unwrap();
    assert!(summary.final_loss.is_finite());
    let (step, dir) = latest_checkpoint(run.path()).unwrap();
    assert_eq!(step, 2);
    for file in ["model.safetensors", "pose.safetensors", "model.bpk", "optimizer.bpk"] {
        assert!(dir.join(file).is_file(), "{} is missing", dir.join(file).display());
    }
    assert_eq!(log(run.path()).len(), 2);

    let gt = tempfile::tempdir().unwrap();
    let err = train(data, gt.path(), &self_supervised(2, PoseSource::Gt), false, &device)
        .err()
        .expect("--pose gt on WoodScape")
        .to_string();
    assert!(
        err.contains("ground-truth ego poses") && err.contains("--pose net"),
        "{err}"
    );

    let supervised = tempfile::tempdir().unwrap();
    let config = TrainConfig {
        mode: Mode::Supervised,
        ..self_supervised(2, PoseSource::Net)
    };
    let err = train(data, supervised.path(), &config, false, &device)
        .err()
        .expect("supervised training on WoodScape")
        .to_string();
    assert!(err.contains("WoodScape") && err.contains("no distance"), "{err}");
    eprintln!("WoodScape fixture: {:.1} s", started.elapsed().as_secs_f64());
}

/// The photometric image pyramid: the same first step (same seed, data, weights) gives another,
/// finite photometric loss with three levels than with the image alone, and training goes on.
#[test]
fn a_photometric_pyramid_trains_and_changes_the_loss() {
    let data = woodscape_fixture();
    let _serial = serial();
    let device = Device::flex();
    let first_photometric = |pyramid: usize| {
        let run = tempfile::tempdir().unwrap();
        let mut config = self_supervised(2, PoseSource::Net);
        config.self_supervised.pyramid = pyramid;
        train(data, run.path(), &config, false, &device).unwrap();
        let lines = log(run.path());
        assert_eq!(lines.len(), 2);
        lines[0]["photometric"].as_f64().expect("a photometric term")
    };
    let (one, three) = (first_photometric(1), first_photometric(3));
    eprintln!("first-step photometric loss: {one} alone, {three} with three levels");
    assert!(one.is_finite() && three.is_finite() && three > 0.0);
    assert!((one - three).abs() > 1e-6 * one, "the pyramid changed nothing: {one}");
}

/// A learned robust scale c: the log records it from the first step, it starts at
/// `robust_scale` and moves, and a fixed c is not logged.
#[test]
fn a_learned_robust_scale_is_logged_and_moves() {
    let data = woodscape_fixture();
    let _serial = serial();
    let device = Device::flex();
    let scales = |learn: bool| {
        let run = tempfile::tempdir().unwrap();
        let mut config = self_supervised(3, PoseSource::Net);
        config.learning_rate = 1e-2;
        config.self_supervised.learn_robust_scale = learn;
        train(data, run.path(), &config, false, &device).unwrap();
        let lines = log(run.path());
        assert_eq!(lines.len(), 3);
        lines.iter().map(|l| l["robust_scale"].as_f64()).collect::<Vec<_>>()
    };
    assert!(scales(false).iter().all(Option::is_none));
    let c: Vec<f64> = scales(true)
        .into_iter()
        .map(|c| c.expect("robust_scale in every line"))
        .collect();
    let start = SelfSupervisedConfig::default().robust_scale;
    // The first line is logged before the first update; Adam moves log c by about the rate.
    assert!((c[0] - start).abs() < 1e-6 * start, "{c:?}");
    let moved = (c[2] / c[0]).ln().abs();
    assert!(
        moved > 0.005 && moved < 0.05,
        "log c moved by {moved} over two updates: {c:?}"
    );
}
