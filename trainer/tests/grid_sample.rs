//! Bilinear grid sampling, the warp of every self-supervised step, against an oracle written
//! here from PyTorch's definition in f64: values, and the gradients with respect to the image
//! and the grid, for both padding modes the trainer uses (zeros for the photometric warp,
//! border for L_dc) and both corner conventions. On an autodiff device the gradients come from
//! the vendored burn-flex's analytic backward (third_party/README.md); without it burn
//! differentiated a decomposition into some fifty primitive ops. And the loss curve: fifty
//! self-supervised steps give the losses that the decomposition gave, to 1e-4 relative.

mod common;

use burn::prelude::*;
use burn::tensor::ops::{GridSampleOptions, GridSamplePaddingMode, InterpolateMode};
use common::{log, self_supervised, serial, values, woodscape_fixture};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use svdist_trainer::self_supervised::PoseSource;
use svdist_trainer::training::train;

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
}

struct Case {
    /// `[n, c, h, w]`
    image: Vec<f64>,
    dims: [usize; 4],
    /// `[n, ho, wo, 2]`
    grid: Vec<f64>,
    out: [usize; 2],
    /// The upstream gradient, `[n, c, ho, wo]`: the loss is Σ out · weight.
    weight: Vec<f64>,
}

/// What PyTorch's `grid_sample(mode="bilinear")` gives: the output, d loss / d image and
/// d loss / d grid.
fn oracle(case: &Case, padding: GridSamplePaddingMode, align_corners: bool) -> [Vec<f64>; 3] {
    let [n, c, h, w] = case.dims;
    let [ho, wo] = case.out;
    let mut out = vec![0.0; n * c * ho * wo];
    let mut d_image = vec![0.0; case.image.len()];
    let mut d_grid = vec![0.0; case.grid.len()];
    for b in 0..n {
        for p in 0..ho * wo {
            let g = &case.grid[(b * ho * wo + p) * 2..][..2];
            // Per axis: the unnormalised coordinate and its derivative with respect to g.
            let axis = |g: f64, size: usize| {
                let (x, slope) = if align_corners {
                    ((g + 1.0) / 2.0 * (size - 1) as f64, (size - 1) as f64 / 2.0)
                } else {
                    (((g + 1.0) * size as f64 - 1.0) / 2.0, size as f64 / 2.0)
                };
                match padding {
                    GridSamplePaddingMode::Border if x < 0.0 => (0.0, 0.0),
                    GridSamplePaddingMode::Border if x > (size - 1) as f64 => ((size - 1) as f64, 0.0),
                    _ => (x, slope),
                }
            };
            let (x, sx) = axis(g[0], w);
            let (y, sy) = axis(g[1], h);
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            // Corner (i, j) at (x0 + i, y0 + j), its weight and the weight's derivatives.
            let corners = [
                (0.0, 0.0, (1.0 - fx) * (1.0 - fy), -(1.0 - fy), -(1.0 - fx)),
                (1.0, 0.0, fx * (1.0 - fy), 1.0 - fy, -fx),
                (0.0, 1.0, (1.0 - fx) * fy, -fy, 1.0 - fx),
                (1.0, 1.0, fx * fy, fy, fx),
            ];
            for ch in 0..c {
                let upstream = case.weight[(b * c + ch) * ho * wo + p];
                let (mut value, mut dx, mut dy) = (0.0, 0.0, 0.0);
                for &(i, j, wt, dwx, dwy) in &corners {
                    let (mut cx, mut cy) = (x0 + i, y0 + j);
                    if padding == GridSamplePaddingMode::Border {
                        cx = cx.clamp(0.0, (w - 1) as f64);
                        cy = cy.clamp(0.0, (h - 1) as f64);
                    }
                    if cx < 0.0 || cy < 0.0 || cx >= w as f64 || cy >= h as f64 {
                        continue;
                    }
                    let at = ((b * c + ch) * h + cy as usize) * w + cx as usize;
                    let v = case.image[at];
                    value += wt * v;
                    dx += dwx * v;
                    dy += dwy * v;
                    d_image[at] += upstream * wt;
                }
                out[(b * c + ch) * ho * wo + p] = value;
                d_grid[(b * ho * wo + p) * 2] += upstream * dx * sx;
                d_grid[(b * ho * wo + p) * 2 + 1] += upstream * dy * sy;
            }
        }
    }
    [out, d_image, d_grid]
}

fn random_case(rng: &mut ChaCha8Rng) -> Case {
    let dims = [2, 3, 7, 9];
    // 135 locations per item: the f32 zeros-padding kernel's blocks of 64, the last one partial.
    let out = [9, 15];
    let image = (0..dims.iter().product::<usize>())
        .map(|_| uniform(rng, -1.0, 1.0))
        .collect();
    // Beyond [−1, 1] on both sides: zeros padding fades out there and border padding clamps.
    let grid = (0..dims[0] * out[0] * out[1] * 2)
        .map(|_| uniform(rng, -1.3, 1.3))
        .collect();
    let weight = (0..dims[0] * dims[1] * out[0] * out[1])
        .map(|_| uniform(rng, -1.0, 1.0))
        .collect();
    Case {
        image,
        dims,
        grid,
        out,
        weight,
    }
}

fn tensor<const D: usize>(data: &[f64], shape: [usize; D], device: &Device) -> Tensor<D> {
    let data: Vec<f32> = data.iter().map(|&x| x as f32).collect();
    Tensor::from_data(TensorData::new(data, shape), device)
}

fn worst(got: &[f32], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    got.iter()
        .zip(want)
        .map(|(&g, &w)| (g as f64 - w).abs())
        .fold(0.0, f64::max)
}

#[test]
fn bilinear_sampling_and_its_gradients_match_the_oracle() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let autodiff = Device::flex().autodiff();
    let plain = Device::flex();
    for padding in [GridSamplePaddingMode::Zeros, GridSamplePaddingMode::Border] {
        for align_corners in [false, true] {
            let mut case = random_case(&mut rng);
            // The oracle reads the grid as the f32 the kernel gets.
            case.grid.iter_mut().for_each(|g| *g = *g as f32 as f64);
            case.image.iter_mut().for_each(|g| *g = *g as f32 as f64);
            case.weight.iter_mut().for_each(|g| *g = *g as f32 as f64);
            let [want_out, want_image, want_grid] = oracle(&case, padding, align_corners);
            let options = GridSampleOptions::new(InterpolateMode::Bilinear)
                .with_padding_mode(padding)
                .with_align_corners(align_corners);
            let [n, c, _, _] = case.dims;
            let [ho, wo] = case.out;

            let image = tensor(&case.image, case.dims, &autodiff).require_grad();
            let grid = tensor(&case.grid, [n, ho, wo, 2], &autodiff).require_grad();
            let weight = tensor(&case.weight, [n, c, ho, wo], &autodiff);
            let out = image.clone().grid_sample_2d(grid.clone(), options.clone());
            let grads = (out.clone() * weight).sum().backward();
            let label = format!("{padding:?}, align_corners {align_corners}");
            let errors = [
                worst(&values(out), &want_out),
                worst(&values(image.grad(&grads).unwrap()), &want_image),
                worst(&values(grid.grad(&grads).unwrap()), &want_grid),
            ];
            eprintln!(
                "{label}: worst |burn − oracle| of output, d image, d grid: {:.1e} {:.1e} {:.1e}",
                errors[0], errors[1], errors[2]
            );
            assert!(errors[0] < 1e-6, "{label}: output off by {}", errors[0]);
            assert!(errors[1] < 1e-6, "{label}: d image off by {}", errors[1]);
            // Grid gradients are of order size/2 · |image| · |weight| · c ≈ 10.
            assert!(errors[2] < 1e-5, "{label}: d grid off by {}", errors[2]);

            // Only the grid requires a gradient (the photometric warp's case): the same grid
            // gradient, and the image has none.
            let image = tensor(&case.image, case.dims, &autodiff);
            let grid = tensor(&case.grid, [n, ho, wo, 2], &autodiff).require_grad();
            let weight = tensor(&case.weight, [n, c, ho, wo], &autodiff);
            let grads = (image.clone().grid_sample_2d(grid.clone(), options.clone()) * weight)
                .sum()
                .backward();
            assert!(image.grad(&grads).is_none());
            let e = worst(&values(grid.grad(&grads).unwrap()), &want_grid);
            assert!(e < 1e-5, "{label}: d grid alone off by {e}");

            // The plain CPU backend samples the same values.
            let out = tensor(&case.image, case.dims, &plain)
                .grid_sample_2d(tensor(&case.grid, [n, ho, wo, 2], &plain), options);
            let e = worst(&values(out), &want_out);
            assert!(e < 1e-6, "{label}: the plain backend's output off by {e}");
        }
    }
}

/// Zeros padding reads nothing outside the image: a NaN texel there does not reach a location
/// whose corners outside the image would read it, and a coordinate far outside samples 0 with a
/// gradient of 0 (PyTorch's kernel skips outside corners the same way).
/// The photometric warp's sampling: bilinear, zeros padding, corners not aligned.
fn bilinear_zeros() -> GridSampleOptions {
    GridSampleOptions::new(InterpolateMode::Bilinear)
        .with_padding_mode(GridSamplePaddingMode::Zeros)
        .with_align_corners(false)
}

#[test]
fn zeros_padding_reads_nothing_outside_the_image() {
    let device = Device::flex().autodiff();
    let options = bilinear_zeros();
    let image = Tensor::<4>::from_data(TensorData::new(vec![f32::NAN, 1.0, 2.0, 3.0], [1, 1, 2, 2]), &device);
    // (1, 1) is pixel (1.5, 1.5): of its corners only texel (1, 1) = 3 is inside, weight 1/4.
    // 1e30 is far past the right edge; −1e30 far above the top.
    let grid = Tensor::<4>::from_data(
        TensorData::new(vec![1.0f32, 1.0, 1e30, 0.0, 0.0, -1e30], [1, 1, 3, 2]),
        &device,
    )
    .require_grad();
    let out = image.grid_sample_2d(grid.clone(), options);
    let grads = out.clone().sum().backward();
    let got = values(out);
    assert_eq!(got, vec![0.75, 0.0, 0.0], "{got:?}");
    let d = values(grid.grad(&grads).unwrap());
    assert_eq!(&d[2..], &[0.0; 4], "{d:?}");
}

/// Which corners a location takes, at pixel coordinates on, just below and halfway between
/// integers, and left of the image, where rounding to the nearest integer and flooring differ
/// (the zeros-padding kernel floors by rounding). One row of texels (k + 1)², not linear in k,
/// so that a wrong corner pair extrapolates to another value; every expected value is exact in
/// f32.
#[test]
fn locations_on_and_between_texels_take_the_right_corners() {
    let device = Device::flex().autodiff();
    let options = bilinear_zeros();
    let texels: Vec<f32> = (1..=8).map(|k| (k * k) as f32).collect();
    let image = Tensor::<4>::from_data(TensorData::new(texels, [1, 1, 1, 8]), &device);
    let e = 2f32.powi(-16);
    // (pixel x, sampled value); outside the image is 0.
    let cases = [
        (0.0, 1.0),
        (3.0, 16.0),
        (7.0, 64.0),
        (1.5, 6.5),
        (2.5, 12.5),
        (3.5, 20.5),
        (4.0 - e, 25.0 - 9.0 * e),
        (-0.25, 0.75),
        (-0.5, 0.5),
        (-1.0, 0.0),
        (7.5, 32.0),
        (8.0, 0.0),
        (-3.0, 0.0),
    ];
    // Grid x for pixel x at width 8 without corner alignment: p = 4·(g + 1) − 1/2; y 0 is the
    // row's centre. Every g here is exact in f32.
    let grid: Vec<f32> = cases
        .iter()
        .flat_map(|&(px, _)| [(px + 0.5) / 4.0 - 1.0, 0.0])
        .collect();
    let grid = Tensor::<4>::from_data(TensorData::new(grid, [1, 1, cases.len(), 2]), &device);
    let got = values(image.grid_sample_2d(grid, options));
    let want: Vec<f32> = cases.iter().map(|&(_, v)| v).collect();
    assert_eq!(got, want, "pixel x {:?}", cases.map(|c| c.0));
}

/// The loss of each of fifty self-supervised steps (the WoodScape fixture, the pose network, the
/// default three-level pyramid, and L_dc at weight 0.1, which samples the source distance with
/// border padding) as burn gave them before the vendored kernels: recorded with this build made
/// to take the reference decomposition (`has_grid_sample_2d_backward` false) and the general
/// average-pooling loop (no box path), which is what burn ran before.
///
/// Two settings keep the comparison a test of the kernels rather than of chaos:
/// - Auto-masking is off. At the untrained pose network's near-identity motion the warped and
///   the unwarped source match almost everywhere, and which one is nearer flips with the last
///   bit of a sample (the first step's loss moved by 1.6 % with it): the masked loss is not a
///   continuous function of the warp.
/// - The learning rate is 1e-4. Adam scales every parameter's step by its own gradient's size,
///   so rounding noise in the smallest gradients becomes full steps: at the default 4e-4 the two
///   builds' curves drifted apart to 1.1e-4 by step 25, at 1e-4 to 4e-6.
const REFERENCE_LOSSES: [f64; 50] = [
    3.094769239425659,
    3.0779385566711426,
    3.0670604705810547,
    3.061347007751465,
    3.0586373805999756,
    3.057075023651123,
    3.0561106204986572,
    3.0555551052093506,
    3.055131435394287,
    3.054606676101685,
    3.054020643234253,
    3.053435802459717,
    3.0529046058654785,
    3.05234694480896,
    3.051689863204956,
    3.050929546356201,
    3.0501534938812256,
    3.0494134426116943,
    3.0487141609191895,
    3.048009157180786,
    3.047327995300293,
    3.046736001968384,
    3.0461583137512207,
    3.0455520153045654,
    3.045077323913574,
    3.04465389251709,
    3.0442795753479004,
    3.0439956188201904,
    3.0437047481536865,
    3.043454885482788,
    3.0432024002075195,
    3.0429515838623047,
    3.0427191257476807,
    3.042489767074585,
    3.042263984680176,
    3.042041301727295,
    3.042018175125122,
    3.041995048522949,
    3.041971445083618,
    3.04194712638855,
    3.041923761367798,
    3.041900157928467,
    3.041876792907715,
    3.0418529510498047,
    3.0418293476104736,
    3.0418057441711426,
    3.0417821407318115,
    3.0417585372924805,
    3.041733980178833,
    3.041710138320923,
];

#[test]
fn fifty_self_supervised_steps_keep_the_losses_of_the_decomposition() {
    let _serial = serial();
    let run = tempfile::tempdir().unwrap();
    let mut config = self_supervised(50, PoseSource::Net);
    config.self_supervised.distance_consistency = 0.1;
    config.self_supervised.auto_mask = false;
    config.learning_rate = 1e-4;
    train(woodscape_fixture(), run.path(), &config, false, &Device::flex()).unwrap();
    let losses: Vec<f64> = log(run.path()).iter().map(|l| l["loss"].as_f64().unwrap()).collect();
    eprintln!("losses: {losses:?}");
    assert_eq!(losses.len(), REFERENCE_LOSSES.len());
    for (step, (got, want)) in losses.iter().zip(REFERENCE_LOSSES).enumerate() {
        assert!(
            (got - want).abs() <= 1e-4 * want.abs(),
            "step {}: loss {got}, the decomposition gave {want}",
            step + 1
        );
    }
    // The run learns (the curve falls by 1.7 %, 400 times the tolerance): equal losses are not
    // those of a network that never moved.
    assert!(losses[49] < 0.99 * losses[0], "{losses:?}");
}
