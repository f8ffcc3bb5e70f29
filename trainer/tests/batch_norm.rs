//! Batch normalisation of a training step, which the vendored burn-flex computes in a few passes
//! (third_party/README.md): its output, batch statistics and the gradients of x, γ and β against
//! an f64 oracle of the definition, for planes whose size is and is not a multiple of the
//! kernel's lanes, one item or one pixel per plane, a 2D input, and channels whose mean is far
//! larger than their spread (where E[x²] − mean² would cancel).

mod common;

use burn::prelude::*;
use burn::tensor::module::batch_norm_train;
use common::values;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

const EPSILON: f64 = 1e-5;

fn uniform(rng: &mut ChaCha8Rng, n: usize, offset: f32) -> Vec<f32> {
    (0..n)
        .map(|_| offset + ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32)
        .collect()
}

/// y = γ·(x − μ)/√(σ² + ε) + β per channel over (item, pixel), σ² biased; with L = Σ y·g, the
/// gradients of x, γ and β; all in f64.
struct Oracle {
    out: Vec<f64>,
    mean: Vec<f64>,
    variance: Vec<f64>,
    dx: Vec<f64>,
    dgamma: Vec<f64>,
    dbeta: Vec<f64>,
}

fn oracle([n, c, hw]: [usize; 3], x: &[f32], gamma: &[f32], beta: &[f32], g: &[f32]) -> Oracle {
    let m = (n * hw) as f64;
    let at = |b: usize, ch: usize, p: usize| (b * c + ch) * hw + p;
    let mut o = Oracle {
        out: vec![0.0; x.len()],
        mean: vec![0.0; c],
        variance: vec![0.0; c],
        dx: vec![0.0; x.len()],
        dgamma: vec![0.0; c],
        dbeta: vec![0.0; c],
    };
    for ch in 0..c {
        let all = || (0..n).flat_map(move |b| (0..hw).map(move |p| at(b, ch, p)));
        let mean = all().map(|i| x[i] as f64).sum::<f64>() / m;
        let variance = all().map(|i| (x[i] as f64 - mean).powi(2)).sum::<f64>() / m;
        let inv_std = 1.0 / (variance + EPSILON).sqrt();
        let x_hat = |i: usize| (x[i] as f64 - mean) * inv_std;
        let gamma_c = gamma[ch] as f64;
        for i in all() {
            o.out[i] = gamma_c * x_hat(i) + beta[ch] as f64;
        }
        // dL/dx̂ = g·γ; dL/dx = (dx̂ − mean(dx̂) − x̂·mean(dx̂·x̂))/√(σ² + ε).
        let d_hat = |i: usize| g[i] as f64 * gamma_c;
        let mean_d = all().map(d_hat).sum::<f64>() / m;
        let mean_dx = all().map(|i| d_hat(i) * x_hat(i)).sum::<f64>() / m;
        for i in all() {
            o.dx[i] = (d_hat(i) - mean_d - x_hat(i) * mean_dx) * inv_std;
        }
        o.dgamma[ch] = all().map(|i| g[i] as f64 * x_hat(i)).sum();
        o.dbeta[ch] = all().map(|i| g[i] as f64).sum();
        o.mean[ch] = mean;
        o.variance[ch] = variance;
    }
    o
}

/// The largest |got − want| relative to the largest |want|.
fn relative(got: &[f32], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    let scale = want.iter().fold(1e-12f64, |m, v| m.max(v.abs()));
    got.iter()
        .zip(want)
        .map(|(&a, &b)| (a as f64 - b).abs())
        .fold(0.0, f64::max)
        / scale
}

fn run<const D: usize>(shape: [usize; D], offset: f32, rng: &mut ChaCha8Rng) {
    let device = Device::flex().autodiff();
    let (n, c) = (shape[0], shape[1]);
    let hw = shape[2..].iter().product::<usize>();
    let x = uniform(rng, n * c * hw, offset);
    let gamma = uniform(rng, c, 1.0);
    let beta = uniform(rng, c, 0.0);
    let g = uniform(rng, x.len(), 0.0);
    let want = oracle([n, c, hw], &x, &gamma, &beta, &g);
    let xt = Tensor::<D>::from_data(TensorData::new(x, shape), &device).require_grad();
    let gt = Tensor::<1>::from_data(TensorData::new(gamma, [c]), &device).require_grad();
    let bt = Tensor::<1>::from_data(TensorData::new(beta, [c]), &device).require_grad();
    let result = batch_norm_train(xt.clone(), gt.clone(), bt.clone(), EPSILON);
    let out = result.output;
    let got_out = values(out.clone());
    let grads = (out * Tensor::<D>::from_data(TensorData::new(g, shape), &device))
        .sum()
        .backward();
    // The output and x's gradient are O(1) and lose the mean's digits when it is large.
    let tolerance = 1e-5 * (1.0 + offset.abs() as f64);
    for (what, got, want, tolerance) in [
        ("output", got_out, &want.out, tolerance),
        ("mean", values(result.mean), &want.mean, 1e-6),
        ("variance", values(result.variance), &want.variance, tolerance),
        ("dx", values(xt.grad(&grads).unwrap()), &want.dx, tolerance),
        ("dgamma", values(gt.grad(&grads).unwrap()), &want.dgamma, tolerance),
        ("dbeta", values(bt.grad(&grads).unwrap()), &want.dbeta, 1e-6),
    ] {
        let off = relative(&got, want);
        assert!(
            off < tolerance,
            "{shape:?}, offset {offset}: {what} off by {off:e} (relative)"
        );
    }
}

#[test]
fn batch_norm_and_its_gradients_match_the_oracle() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for offset in [0.0, 30.0] {
        run([4, 3, 12, 16], offset, &mut rng);
        run([2, 5, 7, 9], offset, &mut rng);
        run([1, 4, 13, 3], offset, &mut rng);
        run([6, 2, 1, 1], offset, &mut rng);
        run([3, 7], offset, &mut rng);
        // Enough work for the channels to run in parallel.
        run([4, 16, 64, 96], offset, &mut rng);
    }
}
