//! The supervised distance loss on exact ground truth: L1 on log distance over valid pixels.
//!
//! Why L1 on log distance: errors count relative to the distance (a 10 cm error at 1 m weighs as
//! much as 1 m at 10 m), which is what Abs Rel and δ measure and what a fisheye's range of
//! 0.1–40 m needs; L1 keeps the rare wrong pixels (thin structures at silhouettes) from
//! dominating, as an L2 or berHu tail would. SILog would forgive a global scale error, which a
//! metric, supervised network should not make.

use burn::prelude::*;

/// Mean |ln D̂ − ln D| over pixels where `valid` is 1. `pred`, `target`, `valid`: `[b, 1, h, w]`.
pub fn log_l1(pred: Tensor<4>, target: Tensor<4>, valid: Tensor<4>) -> Tensor<1> {
    let count = valid.clone().sum().clamp_min(1.0);
    // Invalid pixels get target 1 so the log stays finite; their weight is zero.
    let target = target * valid.clone() + valid.clone().neg().add_scalar(1.0);
    let diff = (pred.log() - target.log()).abs() * valid;
    diff.sum() / count
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_l1_ignores_invalid_pixels() {
        let device = Device::flex();
        let t = |v: [f32; 4]| Tensor::<1>::from_floats(v, &device).reshape([1, 1, 2, 2]);
        let loss = log_l1(
            t([2.0, 4.0, 1.0, 9.0]),
            t([1.0, 4.0, 0.0, 3.0]),
            t([1.0, 1.0, 0.0, 0.0]),
        );
        // (|ln 2 − ln 1| + |ln 4 − ln 4|) / 2.
        let got = loss.into_data().try_to_vec::<f32>().unwrap()[0];
        assert!((got - 2f32.ln() / 2.0).abs() < 1e-6, "{got}");
    }
}
