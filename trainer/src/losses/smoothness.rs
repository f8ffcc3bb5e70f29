//! Edge-aware smoothness L_s (Godard et al. 2017, monodepth2's get_smooth_loss), on the
//! mean-normalised inverse distance d* = (1/D)/mean(1/D):
//!
//! L_s = mean |∂x d*|·e^{−|∂x I|} + mean |∂y d*|·e^{−|∂y I|}.
//!
//! Inverse distance, because its gradients are largest near the camera, where the image carries
//! the most detail; the normalisation by the per-image mean, because otherwise the loss is
//! smallest when everything is far away, and the network shrinks 1/D to please it (monodepth2's
//! fix). Image gradients in [0, 1] intensity, the mean of |∂I| over the colour channels. β is the
//! caller's.

use burn::prelude::*;

/// d* = (1/D) / mean over each image of 1/D. `distance`: `[n, 1, h, w]`, metres, > 0.
pub fn mean_normalised_inverse_distance(distance: Tensor<4>) -> Tensor<4> {
    let inverse = distance.recip();
    let mean = inverse.clone().mean_dims(&[2, 3]);
    inverse / mean.add_scalar(1e-7)
}

/// |∂x| and |∂y| as forward differences: `[.., h, w − 1]` and `[.., h − 1, w]`.
fn gradients(x: Tensor<4>) -> (Tensor<4>, Tensor<4>) {
    let [_, _, h, w] = x.dims();
    let dx = (x.clone().narrow(3, 0, w - 1) - x.clone().narrow(3, 1, w - 1)).abs();
    let dy = (x.clone().narrow(2, 0, h - 1) - x.narrow(2, 1, h - 1)).abs();
    (dx, dy)
}

/// L_s of a predicted distance `[n, 1, h, w]` against its image `[n, 3, h, w]` in [0, 1].
pub fn edge_aware_smoothness(distance: Tensor<4>, image: Tensor<4>) -> Tensor<1> {
    let (dx, dy) = gradients(mean_normalised_inverse_distance(distance));
    let (ix, iy) = gradients(image);
    let edge_weight = |g: Tensor<4>| g.mean_dim(1).neg().exp();
    (dx * edge_weight(ix)).mean() + (dy * edge_weight(iy)).mean()
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: usize = 6;
    const W: usize = 8;

    fn field(device: &Device, channels: usize, f: impl Fn(usize, usize) -> f32) -> Tensor<4> {
        let v: Vec<f32> = (0..channels * H * W).map(|i| f((i / W) % H, i % W)).collect();
        Tensor::<1>::from_floats(v.as_slice(), device).reshape([1, channels, H, W])
    }

    fn value(t: Tensor<1>) -> f32 {
        t.into_scalar::<f32>()
    }

    #[test]
    fn constant_distance_is_perfectly_smooth() {
        let device = Device::flex();
        let image = field(&device, 3, |y, x| ((x * 3 + y) % 5) as f32 / 5.0);
        for d in [0.5, 7.0, 90.0] {
            let loss = value(edge_aware_smoothness(field(&device, 1, |_, _| d), image.clone()));
            assert!(loss.abs() < 1e-6, "{d} m: {loss}");
        }
    }

    #[test]
    fn a_distance_step_on_an_image_edge_costs_less_than_on_a_flat_image() {
        let device = Device::flex();
        let step = field(&device, 1, |_, x| if x < W / 2 { 2.0 } else { 4.0 });
        let edge = field(&device, 3, |_, x| if x < W / 2 { 0.1 } else { 0.9 });
        let flat = field(&device, 3, |_, _| 0.5);
        let (on_edge, on_flat) = (
            value(edge_aware_smoothness(step.clone(), edge)),
            value(edge_aware_smoothness(step.clone(), flat)),
        );
        assert!(on_flat > 0.0, "{on_flat}");
        // e^{−0.8} of the flat image's cost.
        assert!(
            (on_edge - on_flat * (-0.8f32).exp()).abs() < 1e-5,
            "{on_edge} vs {on_flat}"
        );
        // And the normalisation makes the cost independent of the scene's scale.
        let far = value(edge_aware_smoothness(
            step.mul_scalar(10.0),
            field(&device, 3, |_, _| 0.5),
        ));
        assert!((far - on_flat).abs() < 1e-5, "{far} vs {on_flat}");
    }
}
