//! The photometric image pyramid: the target and the warped sources compared again after a box
//! blur of doubling width, so that the photometric loss also gives a gradient where the match is
//! several pixels away (fine texture alone is informative only within about a pixel of it: issue
//! 18's measurements on the default scenes). Level 0 is the image itself; level l blurs with a
//! (2^(l+1) − 1)² box, on a reflection-padded image so that the border keeps plausible content.
//! The blur is applied to the unwarped source before warping, as a band-limited camera would see
//! it, and to the target alike.

use burn::prelude::*;
use burn::tensor::module::avg_pool2d;
use burn::tensor::ops::{AvgPoolOptions, PadMode};

/// The box width of level `l`: 1, 3, 7, 15, …
pub fn box_width(level: usize) -> usize {
    (1 << (level + 1)) - 1
}

/// `x` (`[n, c, h, w]`) at pyramid level `level`, the same size; level 0 returns it unchanged.
pub fn blurred(x: Tensor<4>, level: usize) -> Tensor<4> {
    if level == 0 {
        return x;
    }
    let k = box_width(level);
    let p = k / 2;
    avg_pool2d(
        x.pad((p, p, p, p), PadMode::Reflect),
        AvgPoolOptions::new([k, k]).with_stride([1, 1]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_level_is_the_box_mean_and_keeps_constants() {
        let device = Device::flex();
        assert_eq!([0, 1, 2, 3].map(box_width), [1, 3, 7, 15]);
        // A single bright pixel spreads to a 3×3 box of 1/9 at level 1.
        let mut data = vec![0.0f32; 9 * 9];
        data[4 * 9 + 4] = 1.0;
        let x = Tensor::<4>::from_data(TensorData::new(data, [1, 1, 9, 9]), &device);
        let y: Vec<f32> = blurred(x.clone(), 1).into_data().try_to_vec::<f32>().unwrap();
        for v in 0..9 {
            for u in 0..9 {
                let want = if (3..=5).contains(&u) && (3..=5).contains(&v) {
                    1.0 / 9.0
                } else {
                    0.0
                };
                assert!((y[v * 9 + u] - want).abs() < 1e-6, "({u}, {v}): {}", y[v * 9 + u]);
            }
        }
        let ones = Tensor::<4>::ones([1, 3, 16, 16], &device);
        let z: Vec<f32> = blurred(ones, 2).into_data().try_to_vec::<f32>().unwrap();
        assert!(z.iter().all(|&v| (v - 1.0).abs() < 1e-6));
        let same: Vec<f32> = blurred(x.clone(), 0).into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(same, x.into_data().try_to_vec::<f32>().unwrap());
    }
}
