//! View synthesis in tensor ops against the f64 camera models and analytic answers: the tensor
//! projection of all seven models, rays round-tripping to their pixels, the gradient of grid
//! sampling with respect to its grid, and the dynamic-object mask μ_t. Warping rendered frames
//! into their neighbours is in the workspace's `tests/train_view_synthesis.rs`.

mod common;

use burn::prelude::*;
use common::values;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use svdist_camera::*;
use svdist_trainer::dynamic_mask::{S_DC, mu_t};
use svdist_trainer::projection::{LensTensor, back_project, grid_to_pixel, rays};
use svdist_trainer::view_synthesis::{pose_tensors, synthesise, warp, warp_nearest};

fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// Channel-major `[1, 3, 1, n]` points.
fn point_tensor(p: &[[f64; 3]], device: &Device) -> Tensor<4> {
    let n = p.len();
    let mut data = vec![0.0f32; 3 * n];
    for (i, q) in p.iter().enumerate() {
        for c in 0..3 {
            data[c * n + i] = q[c] as f32;
        }
    }
    Tensor::from_data(TensorData::new(data, [1, 3, 1, n]), device)
}

/// One lens of each model ([`svdist_camera::fixtures::every_model`]).
fn seven_lenses() -> Vec<Camera> {
    svdist_camera::fixtures::every_model(1280, 960)
        .into_iter()
        .map(|(_, camera)| camera)
        .collect()
}

/// Points of every kind: random directions over the whole sphere, many within ±0.02 rad of θ_max,
/// rays of pixels near the image's corners (θ_max is often a corner's angle), and the axis.
fn test_points(camera: &Camera, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    let theta_max = camera.theta_max();
    let (w, h) = camera.size();
    let mut out = vec![[0.0, 0.0, 3.0], [0.0, 0.0, -3.0], [0.0, 0.0, 0.0]];
    for i in 0..12000 {
        let theta = match i % 3 {
            0 => std::f64::consts::PI * unit(rng),
            1 => theta_max + 0.04 * (unit(rng) - 0.5),
            _ => theta_max * unit(rng),
        }
        .clamp(0.0, std::f64::consts::PI);
        let phi = 2.0 * std::f64::consts::PI * unit(rng);
        let r = 0.3 + 60.0 * unit(rng);
        out.push([
            r * theta.sin() * phi.cos(),
            r * theta.sin() * phi.sin(),
            r * theta.cos(),
        ]);
    }
    for i in 0..4000 {
        let (cu, cv) = [
            (0.0, 0.0),
            (w as f64 - 1.0, 0.0),
            (0.0, h as f64 - 1.0),
            (w as f64 - 1.0, h as f64 - 1.0),
        ][i % 4];
        let px = [cu + 6.0 * (unit(rng) - 0.5), cv + 6.0 * (unit(rng) - 0.5)];
        if let Some(ray) = camera.unproject(px.into()) {
            let r = 0.3 + 60.0 * unit(rng);
            out.push([ray.x * r, ray.y * r, ray.z * r]);
        }
    }
    out
}

/// Test 1: the tensor projection agrees with `Camera::project` within 1e-3 px wherever the point
/// lands in the image, and its mask with `project(p)` being `Some` inside the image, for all seven
/// models. Points within 1e-5 rad of θ_max or 1e-3 px of the image's edge are left out of the
/// mask comparison: f32 may round them either way.
#[test]
fn tensor_projection_matches_the_f64_models() {
    let device = Device::flex();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for camera in seven_lenses() {
        let lens = LensTensor::new(&camera);
        let p = test_points(&camera, &mut rng);
        let (pixels, in_view) = lens.pixels(point_tensor(&p, &device));
        let (grid, grid_view) = lens.project(point_tensor(&p, &device));
        let (w, h) = camera.size();
        let from_grid = values(grid_to_pixel(grid, w, h));
        let (pixels, mask) = (values(pixels), values(in_view));
        assert_eq!(mask, values(grid_view));
        let n = p.len();
        let (theta_max, (w, h)) = (camera.theta_max(), (w as f64, h as f64));
        let (mut compared, mut near_limit, mut worst, mut worst_grid) = (0, 0, 0.0f64, 0.0f64);
        for (i, q) in p.iter().enumerate() {
            let theta = q[0].hypot(q[1]).atan2(q[2]);
            let expected = camera.project((*q).into());
            let edge = expected.map_or(f64::INFINITY, |px| {
                [px.x + 0.5, w - 0.5 - px.x, px.y + 0.5, h - 0.5 - px.y]
                    .into_iter()
                    .map(f64::abs)
                    .fold(f64::INFINITY, f64::min)
            });
            if (theta - theta_max).abs() < 1e-5 || edge < 1e-3 {
                continue;
            }
            let seen = expected.is_some_and(|px| camera.in_image(px));
            assert_eq!(
                mask[i] == 1.0,
                seen,
                "{}: mask at {q:?} (θ {theta})",
                camera.model_name()
            );
            if let (true, Some(px)) = (seen, expected) {
                let err = (pixels[i] as f64 - px.x).hypot(pixels[n + i] as f64 - px.y);
                let err_grid = (from_grid[i] as f64 - px.x).hypot(from_grid[n + i] as f64 - px.y);
                assert!(
                    err < 1e-3 && err_grid < 1e-3,
                    "{}: {err} px at {q:?}",
                    camera.model_name()
                );
                worst = worst.max(err);
                worst_grid = worst_grid.max(err_grid);
                compared += 1;
                near_limit += (theta > theta_max - 0.05) as usize;
            }
        }
        eprintln!(
            "{:>15}: θ_max {theta_max:.4}, {compared} points in view ({near_limit} within 0.05 rad of θ_max), \
             worst {worst:.2e} px (through the grid {worst_grid:.2e} px)",
            camera.model_name()
        );
        assert!(
            compared > 2000 && near_limit > 50,
            "{}: too few points compared",
            camera.model_name()
        );
    }
}

/// Test 2: every valid ray, scaled by any distance, projects back onto its own pixel centre
/// (< 1e-3 px); invalid rays are out of view.
#[test]
fn rays_times_distance_return_to_their_pixel_centres() {
    let device = Device::flex();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for camera in seven_lenses() {
        let camera = camera.resized(160, 120).unwrap();
        let (w, h) = camera.size();
        let (ray, valid) = rays(&camera, &device);
        let n = (w * h) as usize;
        let distance: Vec<f32> = (0..n).map(|_| (0.1 + 99.9 * unit(&mut rng)) as f32).collect();
        let distance = Tensor::from_data(TensorData::new(distance, [1, 1, h as usize, w as usize]), &device);
        let (pixels, in_view) = LensTensor::new(&camera).pixels(back_project(ray, distance));
        let (pixels, in_view, valid) = (values(pixels), values(in_view), values(valid));
        let mut worst = 0.0f64;
        for i in 0..n {
            let (u, v) = ((i % w as usize) as f64, (i / w as usize) as f64);
            if valid[i] == 0.0 {
                assert_eq!(
                    in_view[i],
                    0.0,
                    "{}: invalid ray at ({u}, {v}) in view",
                    camera.model_name()
                );
                continue;
            }
            let theta = camera.incidence([u, v].into()).unwrap();
            if theta > camera.theta_max() - 1e-5 {
                continue;
            }
            assert_eq!(in_view[i], 1.0, "{}: ({u}, {v}) out of view", camera.model_name());
            let err = (pixels[i] as f64 - u).hypot(pixels[n + i] as f64 - v);
            assert!(
                err < 1e-3,
                "{}: ({u}, {v}) comes back {err} px off",
                camera.model_name()
            );
            worst = worst.max(err);
        }
        eprintln!("{:>15}: worst round trip {worst:.2e} px", camera.model_name());
    }
}

/// A smooth random image `[1, c, h, w]`: a few random sinusoids per channel.
fn smooth_image(c: usize, h: usize, w: usize, rng: &mut ChaCha8Rng, device: &Device) -> Tensor<4> {
    let mut data = vec![0.0f32; c * h * w];
    for ch in 0..c {
        let waves: Vec<[f64; 4]> = (0..3)
            .map(|_| [0.6 * unit(rng), 0.6 * unit(rng), 6.3 * unit(rng), 0.5 + unit(rng)])
            .collect();
        for y in 0..h {
            for x in 0..w {
                let value: f64 = waves
                    .iter()
                    .map(|k| k[3] * (k[0] * x as f64 + k[1] * y as f64 + k[2]).sin())
                    .sum();
                data[(ch * h + y) * w + x] = value as f32;
            }
        }
    }
    Tensor::from_data(TensorData::new(data, [1, c, h, w]), device)
}

/// Test 3: the gradient of bilinear `grid_sample_2d` (the vendored burn-flex's analytic backward;
/// `tests/grid_sample.rs` checks it against an f64 oracle) with respect to the grid equals
/// central finite differences. Bilinear sampling
/// is linear between pixel centres, so points are kept 0.1 px from any centre line and the step
/// (0.008 px) never crosses one: the differences are exact up to f32 rounding, and the tolerance
/// is |autodiff − fd| ≤ 2e-3 + 1e-3·|fd| (gradients are of order 1–10 per grid unit).
#[test]
fn grid_sampling_gradient_matches_finite_differences() {
    let device = Device::flex().autodiff();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (c, h, w) = (2, 12, 16);
    let image = smooth_image(c, h, w, &mut rng, &device);
    let (gh, gw) = (10, 10);
    let mut grid = Vec::with_capacity(gh * gw * 2);
    for _ in 0..gh * gw {
        // Pixel coordinates from −0.9 to size − 0.1, half-pixel border bands included (zeros
        // padding blends towards 0 there).
        for size in [w, h] {
            let p = (rng.next_u64() % (size as u64 + 1)) as f64 - 1.0 + 0.1 + 0.8 * unit(&mut rng);
            grid.push(((2.0 * p + 1.0) / size as f64 - 1.0) as f32);
        }
    }
    let grid = Tensor::<4>::from_data(TensorData::new(grid, [1, gh, gw, 2]), &device);
    let g = grid.clone().require_grad();
    let out = warp(image.clone(), g.clone());
    let grads = out.sum().backward();
    let autodiff = values(g.grad(&grads).unwrap());
    let step = 1e-3;
    let mut worst = 0.0f32;
    for axis in 0..2 {
        let offset: Vec<f32> = (0..gh * gw * 2)
            .map(|i| if i % 2 == axis { step } else { 0.0 })
            .collect();
        let offset = Tensor::<4>::from_data(TensorData::new(offset, [1, gh, gw, 2]), &device);
        let plus = values(warp(image.clone(), grid.clone() + offset.clone()).sum_dim(1));
        let minus = values(warp(image.clone(), grid.clone() - offset).sum_dim(1));
        for i in 0..gh * gw {
            let fd = (plus[i] - minus[i]) / (2.0 * step);
            let got = autodiff[2 * i + axis];
            assert!(
                (got - fd).abs() <= 2e-3 + 1e-3 * fd.abs(),
                "∂/∂grid[{i}].{axis}: autodiff {got}, finite differences {fd}"
            );
            worst = worst.max((got - fd).abs());
        }
    }
    eprintln!("grid_sample_2d: worst |autodiff − fd| {worst:.2e}");
}

/// The photometric pyramid warps all its levels in one call, stacked along channels: that must
/// sample each level exactly as its own call would, and give the grid the sum of their gradients.
#[test]
fn a_channel_stacked_warp_is_the_per_part_warps() {
    let device = Device::flex().autodiff();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let (h, w) = (12, 16);
    let parts: Vec<Tensor<4>> = (0..3).map(|_| smooth_image(3, h, w, &mut rng, &device)).collect();
    let grid: Vec<f32> = (0..8 * 8 * 2).map(|_| (2.2 * unit(&mut rng) - 1.1) as f32).collect();
    let grid = Tensor::<4>::from_data(TensorData::new(grid, [1, 8, 8, 2]), &device);

    let g = grid.clone().require_grad();
    let stacked = warp(Tensor::cat(parts.clone(), 1), g.clone());
    let stacked_grad = values(g.grad(&stacked.clone().sum().backward()).unwrap());
    let mut summed_grad = vec![0.0f32; stacked_grad.len()];
    for (k, part) in parts.into_iter().enumerate() {
        let g = grid.clone().require_grad();
        let alone = warp(part, g.clone());
        assert_eq!(
            values(stacked.clone().narrow(1, 3 * k, 3)),
            values(alone.clone()),
            "level {k}"
        );
        for (s, d) in summed_grad
            .iter_mut()
            .zip(values(g.grad(&alone.sum().backward()).unwrap()))
        {
            *s += d;
        }
    }
    for (i, (a, b)) in stacked_grad.iter().zip(&summed_grad).enumerate() {
        assert!(
            (a - b).abs() <= 1e-4 * (1.0 + b.abs()),
            "∂/∂grid[{i}]: stacked {a}, per part {b}"
        );
    }
}

/// Test 4: a car that moves between two frames of a static camera rig is masked by μ_t at its
/// target position and where its source position lands in the target; everything else is kept.
/// Checked pixel for pixel against μ_t computed in f64 with the camera crate.
#[test]
fn mu_t_masks_a_moving_car_at_both_positions() {
    let device = Device::flex();
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(80, 60)
        .unwrap();
    let (w, h) = camera.size();
    let (wu, hu) = (w as usize, h as usize);
    // A wall 8 m ahead; the camera moves 0.4 m right and turns 3° between t and t'.
    let wall = 8.0;
    let pose = Pose::new(
        Pose::looking(
            [0.0, 0.0, 0.0].into(),
            [(-3f64).to_radians().sin(), 0.0, 3f64.to_radians().cos()].into(),
            [1.0, 0.0, 0.0].into(),
        )
        .rotation,
        [-0.4, 0.0, 0.0].into(),
    );
    let car = |at: (usize, usize), u: usize, v: usize| (at.0..at.0 + 12).contains(&u) && (at.1..at.1 + 9).contains(&v);
    let (car_t, car_s) = ((20, 25), (44, 24));
    let label = |at: (usize, usize)| -> Vec<u8> {
        (0..wu * hu)
            .map(|i| if car(at, i % wu, i / wu) { 6 } else { 1 })
            .collect()
    };
    let (target_labels, source_labels) = (label(car_t), label(car_s));
    let ray = RayTable::new(&camera);
    let distance: Vec<f32> = ray
        .rays
        .iter()
        .map(|r| if r[3] > 0.0 && r[2] > 0.2 { wall / r[2] } else { 1.0 })
        .collect();
    let to_tensor = |v: Vec<f32>| Tensor::<4>::from_data(TensorData::new(v, [1, 1, hu, wu]), &device);
    let as_f32 = |v: &[u8]| v.iter().map(|&c| c as f32).collect::<Vec<_>>();
    let (rays_t, valid_t) = rays(&camera, &device);
    let (rotation, translation) = pose_tensors(&[pose], &device);
    let synthesis = synthesise(
        to_tensor(as_f32(&source_labels)),
        &[LensTensor::new(&camera)],
        rays_t,
        valid_t,
        to_tensor(distance.clone()),
        rotation,
        translation,
    )
    .unwrap();
    let warped = warp_nearest(to_tensor(as_f32(&source_labels)), synthesis.grid);
    let mu = values(mu_t(to_tensor(as_f32(&target_labels)), warped, &S_DC));
    let valid = values(synthesis.valid);
    let (mut at_target, mut at_source, mut kept, mut compared) = (0, 0, 0, 0);
    for i in 0..wu * hu {
        let r = ray.rays[i];
        if valid[i] == 0.0 || r[2] <= 0.2 {
            continue;
        }
        let d = distance[i] as f64;
        let p = pose.transform_point([r[0] as f64 * d, r[1] as f64 * d, r[2] as f64 * d].into());
        let px = camera.project(p).unwrap();
        // Nearest-pixel ties: either neighbour is right.
        if (px.x.fract().abs() - 0.5).abs() < 1e-3 || (px.y.fract().abs() - 0.5).abs() < 1e-3 {
            continue;
        }
        let (su, sv) = ((px.x + 0.5).floor() as usize, (px.y + 0.5).floor() as usize);
        let target_car = car(car_t, i % wu, i / wu);
        let source_car = car(car_s, su, sv);
        let expected = !target_car && !source_car;
        assert_eq!(mu[i] == 1.0, expected, "μ_t at ({}, {})", i % wu, i / wu);
        compared += 1;
        at_target += target_car as usize;
        at_source += (source_car && !target_car) as usize;
        kept += expected as usize;
    }
    eprintln!("μ_t: {compared} pixels, {at_target} masked at the car, {at_source} where it was, {kept} kept");
    assert_eq!(at_target, 12 * 9, "the whole target car is in view and masked");
    assert!(
        at_source > 60,
        "the source car's warped pixels are masked ({at_source})"
    );
    assert!(kept > compared / 2);
}
