//! Average pooling at stride 1 without padding, which SSIM's local statistics (3×3) and the
//! photometric pyramid's box blurs (3×3, 7×7) run on: the vendored burn-flex computes it as a
//! row sum then a column sum (third_party/README.md). Values and the input gradient against an
//! f64 oracle of the window mean, for square and oblong kernels up to the image's size.

mod common;

use burn::prelude::*;
use burn::tensor::module::avg_pool2d;
use burn::tensor::ops::AvgPoolOptions;
use common::values;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

fn uniform(rng: &mut ChaCha8Rng) -> f32 {
    ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32
}

/// The window means of `x` `[n, c, h, w]` and d(Σ out · weight)/dx.
fn oracle(x: &[f32], [n, c, h, w]: [usize; 4], [kh, kw]: [usize; 2], weight: &[f32]) -> (Vec<f64>, Vec<f64>) {
    let (oh, ow) = (h - kh + 1, w - kw + 1);
    let mut out = vec![0.0; n * c * oh * ow];
    let mut grad = vec![0.0; x.len()];
    let count = (kh * kw) as f64;
    for p in 0..n * c {
        for i in 0..oh {
            for j in 0..ow {
                let o = (p * oh + i) * ow + j;
                for b in 0..kh {
                    for a in 0..kw {
                        let at = (p * h + i + b) * w + j + a;
                        out[o] += x[at] as f64 / count;
                        grad[at] += weight[o] as f64 / count;
                    }
                }
            }
        }
    }
    (out, grad)
}

#[test]
fn stride_one_average_pooling_matches_the_window_mean() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let device = Device::flex().autodiff();
    let dims = [2, 3, 10, 13];
    for kernel in [[3, 3], [7, 7], [3, 5], [1, 4], [10, 13]] {
        let x: Vec<f32> = (0..dims.iter().product::<usize>()).map(|_| uniform(&mut rng)).collect();
        let out_dims = [dims[0], dims[1], dims[2] - kernel[0] + 1, dims[3] - kernel[1] + 1];
        let weight: Vec<f32> = (0..out_dims.iter().product::<usize>())
            .map(|_| uniform(&mut rng))
            .collect();
        let (want, want_grad) = oracle(&x, dims, kernel, &weight);

        let input = Tensor::<4>::from_data(TensorData::new(x.clone(), dims), &device).require_grad();
        let out = avg_pool2d(input.clone(), AvgPoolOptions::new(kernel).with_stride([1, 1]));
        assert_eq!(out.dims(), out_dims, "kernel {kernel:?}");
        let w = Tensor::<4>::from_data(TensorData::new(weight, out_dims), &device);
        let grads = (out.clone() * w).sum().backward();
        let worst = |got: Vec<f32>, want: &[f64]| {
            got.iter()
                .zip(want)
                .map(|(&g, &w)| (g as f64 - w).abs())
                .fold(0.0, f64::max)
        };
        let (e_out, e_grad) = (
            worst(values(out), &want),
            worst(values(input.grad(&grads).unwrap()), &want_grad),
        );
        eprintln!("kernel {kernel:?}: worst |burn − oracle| {e_out:.1e} (values), {e_grad:.1e} (gradient)");
        assert!(e_out < 1e-6 && e_grad < 1e-6, "kernel {kernel:?}: {e_out}, {e_grad}");
    }
}
