//! The image reconstruction loss ("Image Reconstruction Loss"): per source frame t′,
//!
//! L̃_r(I_t, Î_{t′→t}) = τ·(1 − SSIM)/2 + (1 − τ)·ρ_rob(I_t − Î_{t′→t}),  τ = 0.85,
//!
//! averaged over the colour channels, then the per-pixel minimum over the sources (t − 1, t + 1),
//! L_r = min_{t′} L̃_r, with monodepth2's auto-masking and the paper's masks.
//!
//! Masks: each source carries one validity map, the product of whatever applies to it (the ego
//! mask M_{t→t′}, the in-view mask of the warp, the dynamic-object mask μ_t of eq.
//! semantic_mask); values are taken as binary (> 0.5). An invalid pixel of a source gets a large
//! loss rather than zero, so that it cannot win that source's minimum: the other source, if valid
//! there, supplies the pixel, and a pixel valid for no source does not count at all.
//!
//! Auto-masking: a pixel counts only where the best warped source beats the best *unwarped*
//! source (identity reprojection, I_{t′} compared with I_t as it is). Where the camera did not
//! move relative to the scene, or an object moves with the camera, the unwarped frame already
//! matches and the pixel says nothing about distance. monodepth2 breaks ties with random noise; a
//! strict "<" does it deterministically: a tie means the warp explains nothing the identity does
//! not, so the pixel is dropped. Identity losses are not masked: the masks describe the warp.
//!
//! Images in [0, 1] (see the module above).

use burn::prelude::*;

use super::robust::RobustLoss;
use super::ssim::dssim;

/// The loss an invalid pixel gets: above any real L̃_r (DSSIM ≤ 1, and ρ of a difference of
/// [0, 1] images is far below this for any sane α, c).
pub const INVALID: f64 = 1e6;

#[derive(Config, Debug, PartialEq)]
pub struct ReconstructionConfig {
    /// τ, the weight of the SSIM term.
    #[config(default = 0.85)]
    pub tau: f64,
    /// monodepth2's auto-masking of pixels that the unwarped sources already explain.
    #[config(default = true)]
    pub auto_mask: bool,
}

/// One source frame t′ as seen from the target.
#[derive(Clone, Debug)]
pub struct Source {
    /// Î_{t′→t}, the source warped into the target view: `[n, 3, h, w]`.
    pub warped: Tensor<4>,
    /// I_{t′} unwarped, for auto-masking: `[n, 3, h, w]`.
    pub unwarped: Tensor<4>,
    /// 1 where the warp is valid (the product of the masks that apply): `[n, 1, h, w]`.
    pub valid: Tensor<4>,
}

/// The loss and its per-pixel pieces. S is the number of sources.
#[derive(Clone, Debug)]
pub struct Reconstruction {
    /// L_r: the mean of `minimum` over the counted pixels (0 if none counts).
    pub loss: Tensor<1>,
    /// L̃_r of every warped source, `INVALID` where it is not valid: `[n, S, h, w]`.
    pub warped: Tensor<4>,
    /// L̃_r of every unwarped source (auto-masking only): `[n, S, h, w]`.
    pub identity: Option<Tensor<4>>,
    /// min over the sources of `warped`: `[n, 1, h, w]`.
    pub minimum: Tensor<4>,
    /// The index of the source that gave the minimum: `[n, 1, h, w]`.
    pub chosen: Tensor<4, Int>,
    /// 1 where the pixel counts: valid for some source and, with auto-masking, better warped
    /// than not: `[n, 1, h, w]`.
    pub counted: Tensor<4>,
}

/// L̃_r(I_t, Î) per pixel, the mean over the colour channels: `[n, 1, h, w]`.
pub fn reconstruction_error(i_t: Tensor<4>, i_hat: Tensor<4>, tau: f64, robust: &RobustLoss) -> Tensor<4> {
    let structural = dssim(i_t.clone(), i_hat.clone()).mean_dim(1);
    let photometric = robust.forward(i_t - i_hat).mean_dim(1);
    structural.mul_scalar(tau) + photometric.mul_scalar(1.0 - tau)
}

/// L̃_r with the source's invalid pixels lifted to `INVALID`.
fn masked(loss: Tensor<4>, valid: Tensor<4>) -> Tensor<4> {
    loss.mask_fill(valid.lower_equal_elem(0.5), INVALID)
}

/// L_r over the sources (t − 1, t + 1, or any number ≥ 1) with masks and auto-masking.
/// `target`: I_t, `[n, 3, h, w]` in [0, 1], h, w ≥ 2.
pub fn reconstruction_loss(
    config: &ReconstructionConfig,
    robust: &RobustLoss,
    target: Tensor<4>,
    sources: &[Source],
) -> Reconstruction {
    assert!(
        !sources.is_empty(),
        "the reconstruction loss needs at least one source frame"
    );
    let per_source = |image: &dyn Fn(&Source) -> Tensor<4>, mask: bool| {
        let losses = sources
            .iter()
            .map(|s| {
                let l = reconstruction_error(target.clone(), image(s), config.tau, robust);
                if mask { masked(l, s.valid.clone()) } else { l }
            })
            .collect();
        Tensor::cat(losses, 1)
    };
    let warped = per_source(&|s| s.warped.clone(), true);
    let (minimum, chosen) = warped.clone().min_dim_with_indices(1);
    let valid = Tensor::cat(sources.iter().map(|s| s.valid.clone()).collect(), 1);
    let mut counted = valid.max_dim(1).greater_elem(0.5);
    let identity = config.auto_mask.then(|| per_source(&|s| s.unwarped.clone(), false));
    if let Some(identity) = &identity {
        counted = counted.bool_and(minimum.clone().lower(identity.clone().min_dim(1)));
    }
    let counted = counted.float();
    let loss = (minimum.clone() * counted.clone()).sum() / counted.clone().sum().clamp_min(1.0);
    Reconstruction {
        loss,
        warped,
        identity,
        minimum,
        chosen,
        counted,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::losses::robust::RobustLossConfig;

    const H: usize = 8;
    const W: usize = 10;

    fn image(device: &Device, f: impl Fn(usize, usize, usize) -> f32) -> Tensor<4> {
        let v: Vec<f32> = (0..3 * H * W).map(|i| f(i / (H * W), (i / W) % H, i % W)).collect();
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([1, 3, H, W])
    }

    fn mask(device: &Device, f: impl Fn(usize, usize) -> bool) -> Tensor<4> {
        let v: Vec<f32> = (0..H * W).map(|i| f(i / W, i % W) as u8 as f32).collect();
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([1, 1, H, W])
    }

    fn texture(c: usize, y: usize, x: usize) -> f32 {
        0.5 + 0.4 * ((x * 7 + y * 3 + c) as f32 * 0.9).sin()
    }

    /// The texture with a different, equally textured pattern where `wrong` holds.
    fn spoiled(device: &Device, wrong: impl Fn(usize, usize) -> bool, amount: f32) -> Tensor<4> {
        image(device, |c, y, x| {
            let t = texture(c, y, x);
            if wrong(y, x) {
                t + amount * ((x * 5 + y * 11) as f32).cos()
            } else {
                t
            }
        })
    }

    fn floats<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    fn ints(t: Tensor<4, Int>) -> Vec<i64> {
        t.into_data().convert::<i64>().try_to_vec::<i64>().unwrap()
    }

    fn robust(device: &Device) -> RobustLoss {
        RobustLossConfig::new().init(device)
    }

    /// Columns that no 3×3 window joins with the other half (the halves split at W/2).
    fn clear_of_the_split(x: usize) -> bool {
        x + 2 < W / 2 || x > W / 2 + 1
    }

    #[test]
    fn per_pixel_minimum_picks_the_better_source() {
        let device = Device::flex();
        let target = image(&device, texture);
        let all = mask(&device, |_, _| true);
        // t − 1 is right on the left half, t + 1 on the right half.
        let left = spoiled(&device, |_, x| x >= W / 2, 0.3);
        let right = spoiled(&device, |_, x| x < W / 2, 0.3);
        let sources = [left.clone(), right.clone()].map(|warped| Source {
            warped,
            unwarped: target.zeros_like(),
            valid: all.clone(),
        });
        let config = ReconstructionConfig::new();
        let r = reconstruction_loss(&config, &robust(&device), target.clone(), &sources);
        let chosen = ints(r.chosen);
        let minimum = floats(r.minimum);
        let each = [left, right].map(|i| floats(reconstruction_error(target.clone(), i, 0.85, &robust(&device))));
        for y in 0..H {
            for x in (0..W).filter(|&x| clear_of_the_split(x)) {
                let i = y * W + x;
                assert_eq!(chosen[i], (x >= W / 2) as i64, "({y},{x})");
                assert!(minimum[i].abs() < 1e-6, "({y},{x}): {}", minimum[i]);
            }
        }
        for i in 0..H * W {
            assert_eq!(minimum[i], each[0][i].min(each[1][i]));
        }
        // Away from the split the better source is exact: what is left is the split's seam.
        let seam = floats(r.loss)[0];
        let mean = |l: &[f32]| l.iter().sum::<f32>() / (H * W) as f32;
        assert!(seam > 0.0 && seam < mean(&each[0]).min(mean(&each[1])), "{seam}");
    }

    #[test]
    fn auto_masking_drops_pixels_the_unwarped_source_already_matches() {
        let device = Device::flex();
        let target = image(&device, texture);
        let all = mask(&device, |_, _| true);
        // The unwarped source matches the target on the left half (a static part of the view);
        // the warp is slightly off everywhere.
        let source = Source {
            warped: spoiled(&device, |_, _| true, 0.05),
            unwarped: spoiled(&device, |_, x| x >= W / 2, 0.5),
            valid: all.clone(),
        };
        let robust = robust(&device);
        let r = reconstruction_loss(
            &ReconstructionConfig::new(),
            &robust,
            target.clone(),
            std::slice::from_ref(&source),
        );
        let counted = floats(r.counted.clone());
        for y in 0..H {
            for x in (0..W).filter(|&x| clear_of_the_split(x)) {
                assert_eq!(counted[y * W + x], (x >= W / 2) as u8 as f32, "({y},{x})");
            }
        }
        // The loss averages over the counted pixels only.
        let minimum = floats(r.minimum);
        let n: f32 = counted.iter().sum();
        let mean: f32 = minimum.iter().zip(&counted).map(|(m, c)| m * c).sum::<f32>() / n;
        assert!((floats(r.loss)[0] - mean).abs() < 1e-6);
        // Without auto-masking every pixel counts.
        let off = ReconstructionConfig::new().with_auto_mask(false);
        let r = reconstruction_loss(&off, &robust, target.clone(), &[source]);
        assert!(floats(r.counted).iter().all(|&c| c == 1.0));
        assert!(r.identity.is_none());
        // A tie (the warp is the identity, both exact) is dropped, deterministically.
        let tie = Source {
            warped: target.clone(),
            unwarped: target.clone(),
            valid: all,
        };
        let r = reconstruction_loss(&ReconstructionConfig::new(), &robust, target, &[tie]);
        assert!(floats(r.counted).iter().all(|&c| c == 0.0));
        assert_eq!(floats(r.loss)[0], 0.0);
    }

    #[test]
    fn a_pixel_masked_for_one_source_comes_from_the_other() {
        let device = Device::flex();
        let target = image(&device, texture);
        let (py, px) = (4, 5);
        // t − 1 is exact but masked at one pixel (say, the ego car); t + 1 is a little off.
        let exact = Source {
            warped: target.clone(),
            unwarped: target.zeros_like(),
            valid: mask(&device, |y, x| (y, x) != (py, px)),
        };
        let off = Source {
            warped: spoiled(&device, |_, _| true, 0.05),
            unwarped: target.zeros_like(),
            valid: mask(&device, |_, _| true),
        };
        let robust = robust(&device);
        let config = ReconstructionConfig::new();
        let r = reconstruction_loss(&config, &robust, target.clone(), &[exact.clone(), off.clone()]);
        let chosen = ints(r.chosen);
        let minimum = floats(r.minimum);
        let off_loss = floats(reconstruction_error(target.clone(), off.warped.clone(), 0.85, &robust));
        let p = py * W + px;
        assert_eq!(chosen[p], 1);
        assert_eq!(minimum[p], off_loss[p]);
        assert!(minimum[p] > 0.0);
        assert!(
            (0..H * W)
                .filter(|&i| i != p)
                .all(|i| chosen[i] == 0 && minimum[i] < 1e-6)
        );
        assert!(floats(r.counted)[p] == 1.0);
        // Masked for both: the pixel does not count.
        let both = Source {
            valid: exact.valid.clone(),
            ..off
        };
        let r = reconstruction_loss(&config, &robust, target, &[exact, both]);
        let counted = floats(r.counted);
        assert_eq!(counted[p], 0.0);
        assert_eq!(counted.iter().sum::<f32>(), (H * W - 1) as f32);
    }

    #[test]
    fn the_loss_has_gradients_only_through_the_counted_winner() {
        let device = Device::flex().autodiff();
        let target = image(&device, texture);
        let warped = spoiled(&device, |_, _| true, 0.05).require_grad();
        let source = Source {
            warped: warped.clone(),
            unwarped: target.zeros_like(),
            valid: mask(&device, |_, x| x < W / 2),
        };
        let r = reconstruction_loss(&ReconstructionConfig::new(), &robust(&device), target, &[source]);
        let grads = r.loss.backward();
        let g = floats(warped.grad(&grads).unwrap().abs().sum_dim(1));
        for y in 0..H {
            for x in 0..W {
                let v = g[y * W + x];
                assert!(v.is_finite());
                // SSIM's windows reach one pixel into the masked half.
                if x > W / 2 {
                    assert_eq!(v, 0.0, "({y},{x})");
                } else if x + 1 < W / 2 {
                    assert!(v > 0.0, "({y},{x})");
                }
            }
        }
    }
}
