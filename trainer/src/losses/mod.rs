//! The losses of SVDistNet: the self-supervised distance and pose losses ("Self-Supervised Distance
//! and Pose Estimation", "Image Reconstruction Loss"), Kendall's weighting of the tasks ("Joint
//! Optimization"), and the supervised loss on the exact ground truth that synthetic data allows.
//!
//! Image range: the photometric losses ([`ssim`], [`reconstruction`], [`smoothness`]) take
//! images in [0, 1], not the network's normalised input. SSIM's constants C1 = 0.01², C2 = 0.03²
//! assume a dynamic range of 1, the robust loss's scale c and the smoothness's e^{−|∂I|} are in
//! the same units, and it is what monodepth2 feeds them. [`unit_range`] converts a normalised
//! image back; because it is affine it commutes with bilinear warping, so the caller may warp
//! either form.

pub mod cross_entropy;
pub mod distance_consistency;
pub mod pyramid;
pub mod reconstruction;
pub mod robust;
pub mod smoothness;
pub mod ssim;
pub mod supervised;
pub mod uncertainty;

use burn::prelude::*;

use crate::data::{IMAGE_MEAN, IMAGE_STD};

pub use distance_consistency::{distance_consistency, distance_consistency_per_pixel};
pub use reconstruction::{Reconstruction, ReconstructionConfig, Source, reconstruction_error, reconstruction_loss};
pub use robust::{RobustLoss, RobustLossConfig, rho};
pub use smoothness::edge_aware_smoothness;
pub use ssim::{dssim, ssim};
pub use supervised::log_l1;
pub use uncertainty::{UncertaintyWeighting, UncertaintyWeightingConfig, kendall};

/// A normalised image (as the network sees it) back in [0, 1]: `data::normalise`, undone.
pub fn unit_range<const D: usize>(normalised: Tensor<D>) -> Tensor<D> {
    normalised.mul_scalar(IMAGE_STD).add_scalar(IMAGE_MEAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_range_inverts_the_data_normalisation() {
        let device = Device::flex();
        let rgb: Vec<u8> = vec![0, 17, 128, 200, 255, 90];
        let normalised = crate::data::normalise(&rgb, 2, 1);
        let back = unit_range(Tensor::<1>::from_floats(normalised.as_slice(), &device));
        let back = back.into_data().try_to_vec::<f32>().unwrap();
        // normalise() is planar: channel c of pixel i sits at c·n + i.
        for i in 0..2 {
            for c in 0..3 {
                let want = rgb[3 * i + c] as f32 / 255.0;
                assert!((back[c * 2 + i] - want).abs() < 1e-6, "{back:?}");
            }
        }
    }
}
