//! The weight gradient of a 2D convolution, which the vendored burn-flex computes as im2col +
//! GEMM (third_party/README.md), against an f64 oracle of its definition, for the shapes the
//! network has (3×3 and 1×1, strides 1 and 2, padding) and for dilation and oblong kernels.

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

/// d(Σ conv(x, w) · g)/dw[co, ci, i, j] = Σ_{b, oh, ow} g[b, co, oh, ow] · x[b, ci, ih, iw].
fn oracle(case: &Case, x: &[f32], g: &[f32], [oh, ow]: [usize; 2]) -> Vec<f64> {
    let [n, ci, h, w] = case.x;
    let [co, _, kh, kw] = case.weight;
    let mut dw = vec![0.0; co * ci * kh * kw];
    for b in 0..n {
        for o in 0..co {
            for c in 0..ci {
                for i in 0..kh {
                    for j in 0..kw {
                        let mut sum = 0.0;
                        for y in 0..oh {
                            for z in 0..ow {
                                let ih =
                                    (y * case.stride[0] + i * case.dilation[0]) as isize - case.padding[0] as isize;
                                let iw =
                                    (z * case.stride[1] + j * case.dilation[1]) as isize - case.padding[1] as isize;
                                if ih < 0 || iw < 0 || ih >= h as isize || iw >= w as isize {
                                    continue;
                                }
                                let xv = x[((b * ci + c) * h + ih as usize) * w + iw as usize] as f64;
                                sum += g[((b * co + o) * oh + y) * ow + z] as f64 * xv;
                            }
                        }
                        dw[((o * ci + c) * kh + i) * kw + j] += sum;
                    }
                }
            }
        }
    }
    dw
}

#[test]
fn convolution_weight_gradients_match_the_oracle() {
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
        case([1, 2, 10, 12], [3, 2, 2, 3], [1, 2], [0, 2], [2, 1]),
        case([4, 1, 6, 7], [1, 1, 3, 3], [1, 1], [1, 1], [1, 1]),
    ];
    for case in &cases {
        let x = uniform(&mut rng, case.x.iter().product());
        let w = uniform(&mut rng, case.weight.iter().product());
        let options = ConvOptions::new(case.stride, case.padding, case.dilation, 1);
        let xt = Tensor::<4>::from_data(TensorData::new(x.clone(), case.x), &device);
        let wt = Tensor::<4>::from_data(TensorData::new(w, case.weight), &device).require_grad();
        let out = conv2d(xt, wt.clone(), None, options);
        let [_, _, oh, ow] = out.dims();
        let g = uniform(&mut rng, out.dims().iter().product());
        let gt = Tensor::<4>::from_data(TensorData::new(g.clone(), out.dims()), &device);
        let grads = (out * gt).sum().backward();
        let got = values(wt.grad(&grads).unwrap());
        let want = oracle(case, &x, &g, [oh, ow]);
        let worst = got
            .iter()
            .zip(&want)
            .map(|(&a, &b)| (a as f64 - b).abs())
            .fold(0.0, f64::max);
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        eprintln!(
            "x {:?}, w {:?}: worst |burn − oracle| {worst:.1e} of {scale:.1}",
            case.x, case.weight
        );
        assert!(
            worst <= 1e-5 * scale.max(1.0),
            "x {:?}, w {:?}: off by {worst}",
            case.x,
            case.weight
        );
    }
}
