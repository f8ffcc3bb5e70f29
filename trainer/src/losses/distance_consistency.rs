//! The cross-sequence distance consistency L_dc (FisheyeDistanceNet): the target's points X_t,
//! from its predicted distance D̂_t, moved into the source camera by the pose T_{t→t′}, must lie
//! at the distance that the source frame's own prediction D̂_{t′} gives where they project:
//!
//! L_dc = mean over valid pixels of |a − b| / (a + b),  a = ‖T·X_t‖,  b = D̂_{t′}⟨grid⟩.
//!
//! The normalised difference is scale-free (the self-supervised distances are only known up to
//! the scale that the scale-recovery step fixes) and bounded by 1, so that a gross mismatch, as
//! at an occlusion, cannot dominate. The projection (grid, ‖T·X_t‖, and whether the point lands
//! inside the source image) is the caller's; here b is sampled bilinearly with
//! align_corners = false, the convention the grid is written in.

use burn::prelude::*;
use burn::tensor::ops::{GridSampleOptions, GridSamplePaddingMode, InterpolateMode};

/// Keeps a + b away from 0 where both distances vanish (invalid pixels carry 0).
const EPS: f64 = 1e-7;

/// D̂_{t′} at the projected locations: `source_distance` `[n, 1, hs, ws]`, `grid` `[n, h, w, 2]`
/// of (x, y) in [−1, 1]; returns `[n, 1, h, w]`. Outside the image the border value is used (the
/// pixel should be invalid there anyway), so that zero padding cannot fake a large mismatch.
pub fn sample_source_distance(source_distance: Tensor<4>, grid: Tensor<4>) -> Tensor<4> {
    source_distance.grid_sample_2d(
        grid,
        GridSampleOptions::new(InterpolateMode::Bilinear)
            .with_padding_mode(GridSamplePaddingMode::Border)
            .with_align_corners(false),
    )
}

/// |a − b| / (a + b) per pixel, 0 where not valid: `[n, 1, h, w]`.
pub fn distance_consistency_per_pixel(
    transformed: Tensor<4>,
    source_distance: Tensor<4>,
    grid: Tensor<4>,
    valid: Tensor<4>,
) -> Tensor<4> {
    let a = transformed;
    let b = sample_source_distance(source_distance, grid);
    let ratio = (a.clone() - b.clone()).abs() / (a + b).add_scalar(EPS);
    ratio.mask_fill(valid.lower_equal_elem(0.5), 0.0)
}

/// L_dc: the mean of [`distance_consistency_per_pixel`] over the valid pixels (0 if none is).
/// `transformed`: ‖T·X_t‖ `[n, 1, h, w]`; `source_distance`: D̂_{t′} `[n, 1, hs, ws]`; `grid`: where
/// X_t projects in the source, `[n, h, w, 2]`; `valid`: `[n, 1, h, w]`, 1 where the projection is
/// usable (in front of the camera, inside the source image and its lens's field of view).
pub fn distance_consistency(
    transformed: Tensor<4>,
    source_distance: Tensor<4>,
    grid: Tensor<4>,
    valid: Tensor<4>,
) -> Tensor<1> {
    let count = valid.clone().greater_elem(0.5).float().sum().clamp_min(1.0);
    distance_consistency_per_pixel(transformed, source_distance, grid, valid).sum() / count
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: usize = 4;
    const W: usize = 5;

    fn map(device: &Device, f: impl Fn(usize, usize) -> f32) -> Tensor<4> {
        let v: Vec<f32> = (0..H * W).map(|i| f(i / W, i % W)).collect();
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([1, 1, H, W])
    }

    /// The grid of every pixel's own centre under align_corners = false: x = (2u + 1)/W − 1.
    fn identity_grid(device: &Device, shift: f32) -> Tensor<4> {
        let v: Vec<f32> = (0..H * W)
            .flat_map(|i| {
                let (y, x) = ((i / W) as f32, (i % W) as f32);
                [
                    (2.0 * (x + shift) + 1.0) / W as f32 - 1.0,
                    (2.0 * y + 1.0) / H as f32 - 1.0,
                ]
            })
            .collect();
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([1, H, W, 2])
    }

    fn source(y: usize, x: usize) -> f32 {
        2.0 + x as f32 + 0.5 * y as f32
    }

    #[test]
    fn consistent_distances_cost_nothing() {
        let device = Device::flex();
        let d = map(&device, source);
        let all = map(&device, |_, _| 1.0);
        let loss = distance_consistency(d.clone(), d.clone(), identity_grid(&device, 0.0), all.clone());
        assert!(loss.into_scalar::<f32>().abs() < 1e-6);
        // Half a pixel to the right the source is sampled between two centres: bilinear.
        let between = map(&device, |y, x| source(y, x) + 0.5);
        let inside = map(&device, |_, x| (x + 1 < W) as u8 as f32);
        let loss = distance_consistency(between, d, identity_grid(&device, 0.5), inside);
        assert!(loss.into_scalar::<f32>().abs() < 1e-6);
    }

    #[test]
    fn inconsistent_distances_cost_their_normalised_difference() {
        let device = Device::flex();
        let d = map(&device, source);
        let all = map(&device, |_, _| 1.0);
        let grid = identity_grid(&device, 0.0);
        // 20 % further everywhere: |1.2 − 1|/(1.2 + 1) at every pixel.
        let loss = distance_consistency(d.clone().mul_scalar(1.2), d.clone(), grid.clone(), all);
        let got = loss.into_scalar::<f32>();
        assert!((got - 0.2 / 2.2).abs() < 1e-6, "{got}");
        // Only valid pixels count, and invalid ones do not dilute the mean.
        let wrong_at_one = map(&device, |y, x| source(y, x) * if (y, x) == (1, 1) { 3.0 } else { 1.0 });
        let valid = map(&device, |y, x| ((y, x) != (2, 2)) as u8 as f32);
        let loss = distance_consistency(wrong_at_one.clone(), d.clone(), grid.clone(), valid);
        let got = loss.into_scalar::<f32>();
        assert!((got - 0.5 / (H * W - 1) as f32).abs() < 1e-6, "{got}");
        let only_that = map(&device, |y, x| ((y, x) != (1, 1)) as u8 as f32);
        let loss = distance_consistency(wrong_at_one, d, grid, only_that);
        assert!(loss.into_scalar::<f32>().abs() < 1e-6);
    }
}
