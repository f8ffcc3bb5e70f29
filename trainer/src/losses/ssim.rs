//! Per-pixel structural similarity, as monodepth2 computes it for the reconstruction loss: local
//! statistics over 3×3 windows (mean pooling on a reflection-padded image, so that the border
//! pixels have full windows of plausible content instead of zeros), C1 = 0.01², C2 = 0.03².
//!
//! Inputs are images in [0, 1] (see the module above): C1 and C2 are fractions of a dynamic range
//! of 1, so a normalised image (range ≈ 4.4) would make them four to five times too weak.

use burn::prelude::*;
use burn::tensor::module::avg_pool2d;
use burn::tensor::ops::{AvgPoolOptions, PadMode};

pub const C1: f64 = 0.01 * 0.01;
pub const C2: f64 = 0.03 * 0.03;

/// μ: the 3×3 mean around every pixel, same size as the input.
fn mu(x: Tensor<4>) -> Tensor<4> {
    avg_pool2d(
        x.pad((1, 1, 1, 1), PadMode::Reflect),
        AvgPoolOptions::new([3, 3]).with_stride([1, 1]),
    )
}

/// SSIM(x, y) per pixel and channel. `x`, `y`: `[n, c, h, w]` in [0, 1], h, w ≥ 2; the result has
/// the same shape, 1 where the two agree.
pub fn ssim(x: Tensor<4>, y: Tensor<4>) -> Tensor<4> {
    let mu_x = mu(x.clone());
    let mu_y = mu(y.clone());
    let mu_xx = mu_x.clone().square();
    let mu_yy = mu_y.clone().square();
    let mu_xy = mu_x * mu_y;
    let sigma_x = mu(x.clone().square()) - mu_xx.clone();
    let sigma_y = mu(y.clone().square()) - mu_yy.clone();
    let sigma_xy = mu(x * y) - mu_xy.clone();
    let numerator = mu_xy.mul_scalar(2.0).add_scalar(C1) * sigma_xy.mul_scalar(2.0).add_scalar(C2);
    let denominator = (mu_xx + mu_yy).add_scalar(C1) * (sigma_x + sigma_y).add_scalar(C2);
    numerator / denominator
}

/// (1 − SSIM)/2, clamped to [0, 1] as monodepth2 does: rounding in the variances (E[x²] − μ²) can
/// push SSIM a hair outside [−1, 1].
pub fn dssim(x: Tensor<4>, y: Tensor<4>) -> Tensor<4> {
    ssim(x, y).neg().add_scalar(1.0).div_scalar(2.0).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(device: &Device, f: impl Fn(usize, usize, usize) -> f32) -> Tensor<4> {
        let (c, h, w) = (3, 6, 7);
        let v: Vec<f32> = (0..c * h * w).map(|i| f(i / (h * w), (i / w) % h, i % w)).collect();
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([1, c, h, w])
    }

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    fn texture(c: usize, y: usize, x: usize) -> f32 {
        0.5 + 0.4 * ((x * 7 + y * 3 + c) as f32 * 0.9).sin()
    }

    #[test]
    fn ssim_of_an_image_with_itself_is_one_everywhere() {
        let device = Device::flex();
        let x = image(&device, texture);
        let s = values(ssim(x.clone(), x.clone()));
        assert!(s.iter().all(|v| (v - 1.0).abs() < 1e-5), "{s:?}");
        assert!(values(dssim(x.clone(), x)).iter().all(|v| v.abs() < 1e-5));
    }

    #[test]
    fn ssim_drops_below_one_for_a_perturbed_image() {
        let device = Device::flex();
        let x = image(&device, texture);
        // Perturb one pixel: every window that contains it, and only those, must notice.
        let y = image(&device, |c, r, col| {
            texture(c, r, col) + if (r, col) == (3, 3) { 0.3 } else { 0.0 }
        });
        let s = values(ssim(x, y));
        let (h, w) = (6, 7);
        for c in 0..3 {
            for r in 0..h {
                for col in 0..w {
                    let v = s[(c * h + r) * w + col];
                    if r.abs_diff(3) <= 1 && col.abs_diff(3) <= 1 {
                        assert!(v < 0.99, "({c},{r},{col}): {v}");
                    } else {
                        assert!((v - 1.0).abs() < 1e-5, "({c},{r},{col}): {v}");
                    }
                }
            }
        }
    }

    /// monodepth2's SSIM written out in f64, reflection by index: −1 → 1, h → h − 2.
    fn reference(x: &[f32], y: &[f32], c: usize, h: usize, w: usize) -> Vec<f64> {
        let reflect = |i: isize, n: usize| {
            if i < 0 {
                (-i) as usize
            } else if i as usize >= n {
                2 * n - 2 - i as usize
            } else {
                i as usize
            }
        };
        let mut out = vec![0.0; c * h * w];
        for ch in 0..c {
            for r in 0..h {
                for col in 0..w {
                    let (mut mx, mut my, mut mxx, mut myy, mut mxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
                    for dr in -1..=1 {
                        for dc in -1..=1 {
                            let i = (ch * h + reflect(r as isize + dr, h)) * w + reflect(col as isize + dc, w);
                            let (a, b) = (x[i] as f64, y[i] as f64);
                            mx += a / 9.0;
                            my += b / 9.0;
                            mxx += a * a / 9.0;
                            myy += b * b / 9.0;
                            mxy += a * b / 9.0;
                        }
                    }
                    let (sx, sy, sxy) = (mxx - mx * mx, myy - my * my, mxy - mx * my);
                    out[(ch * h + r) * w + col] =
                        (2.0 * mx * my + C1) * (2.0 * sxy + C2) / ((mx * mx + my * my + C1) * (sx + sy + C2));
                }
            }
        }
        out
    }

    #[test]
    fn ssim_matches_monodepth2_with_reflection_at_the_border() {
        let device = Device::flex();
        let x = image(&device, texture);
        let y = image(&device, |c, r, col| {
            0.5 + 0.4 * ((r * 5 + col * 2 + c) as f32 * 1.3).cos()
        });
        let (xv, yv) = (values(x.clone()), values(y.clone()));
        let want = reference(&xv, &yv, 3, 6, 7);
        let got = values(ssim(x, y));
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!((*g as f64 - w).abs() < 1e-4, "{i}: {g} vs {w}");
        }
    }

    #[test]
    fn ssim_penalises_lost_structure_more_than_a_brightness_shift() {
        let device = Device::flex();
        let x = image(&device, texture);
        // A brightness shift keeps the structure (σ terms) but not the means: SSIM drops a little;
        // an inverted texture keeps means and variances but not the covariance: SSIM drops a lot.
        let brighter = image(&device, |c, r, col| texture(c, r, col) + 0.1);
        let inverted = image(&device, |c, r, col| 1.0 - texture(c, r, col));
        let mean = |t: Tensor<4>| values(t.mean().reshape([1, 1, 1, 1]))[0];
        let (b, i) = (mean(ssim(x.clone(), brighter)), mean(ssim(x, inverted)));
        assert!(b < 1.0 && b > 0.9, "{b}");
        assert!(i < 0.0, "{i}");
    }
}
