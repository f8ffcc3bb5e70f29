//! The semantic segmentation loss L_ce = −Σ_s Ȳ_{t,s}·log Y_{t,s}, averaged per pixel
//! (SVDistNet, "Semantic Segmentation Baseline"), with Ȳ the one-hot ground truth.

use burn::prelude::*;
use burn::tensor::activation::log_softmax;

/// `logits` `[n, S, h, w]`, `labels` class ids `[n][h][w]` flattened → mean over pixels.
pub fn cross_entropy(logits: Tensor<4>, labels: &[u8]) -> Tensor<1> {
    let [n, s, h, w] = logits.dims();
    let one_hot = one_hot(labels, n, s, h, w, &logits.device());
    let pixels = (n * h * w) as f64;
    (one_hot * log_softmax(logits, 1)).sum().neg().div_scalar(pixels)
}

/// Ȳ: `[n, S, h, w]`; a label outside 0..S counts for no class (it adds nothing to the loss).
pub fn one_hot(labels: &[u8], n: usize, s: usize, h: usize, w: usize, device: &Device) -> Tensor<4> {
    let plane = h * w;
    let mut data = vec![0.0f32; n * s * plane];
    for (i, &l) in labels.iter().enumerate() {
        let (b, p) = (i / plane, i % plane);
        if (l as usize) < s {
            data[(b * s + l as usize) * plane + p] = 1.0;
        }
    }
    Tensor::from_data(TensorData::new(data, [n, s, h, w]), device)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_formula_on_a_hand_made_case() {
        let device = Device::flex();
        // One pixel, two classes, logits (0, ln 3): p = (1/4, 3/4).
        let logits = Tensor::<1>::from_floats([0.0, 3f32.ln()], &device).reshape([1, 2, 1, 1]);
        let got = cross_entropy(logits.clone(), &[1]).into_scalar::<f32>();
        assert!((got - (4f32 / 3.0).ln()).abs() < 1e-6, "{got}");
        let got = cross_entropy(logits, &[0]).into_scalar::<f32>();
        assert!((got - 4f32.ln()).abs() < 1e-6, "{got}");
    }
}
