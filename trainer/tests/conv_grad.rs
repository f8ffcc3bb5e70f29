//! A 2D convolution, which the vendored burn-flex computes as im2col + GEMM (third_party/README.md),
//! its output and both its gradients, against an f64 oracle of its definition, for the shapes the
//! network has (3×3 and 1×1, strides 1 and 2, padding, bias) and for dilation, oblong kernels,
//! strides larger than the kernel and padding wider than the input.

mod common;

use burn::prelude::*;
use burn::tensor::module::conv2d;
use burn::tensor::ops::ConvOptions;
use common::values;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

fn uniform(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    (0..n)
        .map(|_| ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) as f32)
        .collect()
}

struct Case {
    x: [usize; 4],
    weight: [usize; 4],
    stride: [usize; 2],
    padding: [usize; 2],
    dilation: [usize; 2],
}

/// The input pixel that output (y, z) reads with tap (i, j), if it is not padding.
fn tap(case: &Case, [h, w]: [usize; 2], [y, z]: [usize; 2], [i, j]: [usize; 2]) -> Option<(usize, usize)> {
    let ih = (y * case.stride[0] + i * case.dilation[0]) as isize - case.padding[0] as isize;
    let iw = (z * case.stride[1] + j * case.dilation[1]) as isize - case.padding[1] as isize;
    (ih >= 0 && iw >= 0 && ih < h as isize && iw < w as isize).then_some((ih as usize, iw as usize))
}

/// conv(x, w) + bias, and with L = Σ conv(x, w) · g: dL/dx and dL/dw, all in f64.
struct Oracle {
    out: Vec<f64>,
    dx: Vec<f64>,
    dw: Vec<f64>,
}

fn oracle(case: &Case, x: &[f32], wt: &[f32], bias: &[f32], g: &[f32], [oh, ow]: [usize; 2]) -> Oracle {
    let [n, ci, h, w] = case.x;
    let [co, _, kh, kw] = case.weight;
    let mut o = Oracle {
        out: vec![0.0; n * co * oh * ow],
        dx: vec![0.0; x.len()],
        dw: vec![0.0; wt.len()],
    };
    for b in 0..n {
        for c_out in 0..co {
            for y in 0..oh {
                for z in 0..ow {
                    let at = ((b * co + c_out) * oh + y) * ow + z;
                    let mut sum = bias.get(c_out).map_or(0.0, |&v| v as f64);
                    for c in 0..ci {
                        for i in 0..kh {
                            for j in 0..kw {
                                let Some((ih, iw)) = tap(case, [h, w], [y, z], [i, j]) else {
                                    continue;
                                };
                                let xi = ((b * ci + c) * h + ih) * w + iw;
                                let wi = ((c_out * ci + c) * kh + i) * kw + j;
                                sum += x[xi] as f64 * wt[wi] as f64;
                                o.dx[xi] += g[at] as f64 * wt[wi] as f64;
                                o.dw[wi] += g[at] as f64 * x[xi] as f64;
                            }
                        }
                    }
                    o.out[at] = sum;
                }
            }
        }
    }
    o
}

/// The largest |got − want|, and the largest |want|.
fn worst(got: &[f32], want: &[f64]) -> (f64, f64) {
    assert_eq!(got.len(), want.len());
    let off = got
        .iter()
        .zip(want)
        .map(|(&a, &b)| (a as f64 - b).abs())
        .fold(0.0, f64::max);
    (off, want.iter().fold(0.0f64, |m, v| m.max(v.abs())))
}

#[test]
fn convolutions_and_their_gradients_match_the_oracle() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let device = Device::flex().autodiff();
    let case = |x, weight, stride, padding, dilation| Case {
        x,
        weight,
        stride,
        padding,
        dilation,
    };
    let cases = [
        case([3, 5, 11, 13], [4, 5, 3, 3], [1, 1], [1, 1], [1, 1]),
        case([2, 4, 12, 10], [6, 4, 3, 3], [2, 2], [1, 1], [1, 1]),
        case([2, 3, 9, 9], [5, 3, 1, 1], [2, 2], [0, 0], [1, 1]),
        case([2, 6, 7, 5], [3, 6, 1, 1], [1, 1], [0, 0], [1, 1]),
        case([1, 2, 10, 12], [3, 2, 2, 3], [1, 2], [0, 2], [2, 1]),
        case([4, 1, 6, 7], [1, 1, 3, 3], [1, 1], [1, 1], [1, 1]),
        case([2, 3, 9, 11], [2, 3, 2, 2], [3, 4], [1, 1], [1, 1]),
        case([1, 2, 2, 3], [3, 2, 5, 5], [1, 1], [3, 3], [1, 1]),
        // Taps that lie wholly past the input row (dilation and padding wider than it).
        case([1, 1, 1, 1], [1, 1, 3, 3], [1, 1], [2, 2], [2, 2]),
        case([2, 2, 2, 2], [3, 2, 7, 7], [1, 1], [3, 3], [1, 1]),
        case([1, 1, 4, 1], [2, 1, 1, 1], [1, 3], [0, 1], [1, 1]),
        // Large enough that the output rows go through im2col in several chunks.
        case([1, 8, 64, 300], [2, 8, 3, 3], [1, 1], [1, 1], [1, 1]),
        case([1, 8, 129, 300], [2, 8, 3, 3], [2, 2], [1, 1], [1, 1]),
    ];
    for case in &cases {
        for with_bias in [false, true] {
            let x = uniform(&mut rng, case.x.iter().product());
            let w = uniform(&mut rng, case.weight.iter().product());
            let bias = if with_bias {
                uniform(&mut rng, case.weight[0])
            } else {
                Vec::new()
            };
            let options = ConvOptions::new(case.stride, case.padding, case.dilation, 1);
            let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), case.x), &device).require_grad();
            let wt = Tensor::<4>::from_data(TensorData::new(w.clone(), case.weight), &device).require_grad();
            let bt = with_bias.then(|| Tensor::<1>::from_data(TensorData::new(bias.clone(), [bias.len()]), &device));
            let out = conv2d(xt.clone(), wt.clone(), bt, options);
            let [_, _, oh, ow] = out.dims();
            let g = uniform(&mut rng, out.dims().iter().product());
            let gt = Tensor::<4>::from_data(TensorData::new(g.clone(), out.dims()), &device);
            let want = oracle(case, &x, &w, &bias, &g, [oh, ow]);
            let got_out = values(out.clone());
            let grads = (out * gt).sum().backward();
            for (what, got, want) in [
                ("output", got_out, &want.out),
                ("dx", values(xt.grad(&grads).unwrap()), &want.dx),
                ("dw", values(wt.grad(&grads).unwrap()), &want.dw),
            ] {
                let (off, scale) = worst(&got, want);
                eprintln!(
                    "x {:?}, w {:?}, bias {with_bias}: {what} worst |burn − oracle| {off:.1e} of {scale:.1}",
                    case.x, case.weight
                );
                assert!(
                    off <= 1e-5 * scale.max(1.0),
                    "x {:?}, w {:?}: {what} off by {off}",
                    case.x,
                    case.weight
                );
            }
        }
    }
}
