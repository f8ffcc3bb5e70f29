//! Pixel-adaptive convolution (Su et al. 2019), the semantic guidance of SVDistNet's distance
//! decoder ("Semantically-Guided Distance Decoder"):
//!
//! x'_ij = Σ_{ab ∈ N_k(ij)} K(F_ij, F_ab) · W[r_{a−i, b−j}] · x_ab + B,
//! K(F_ij, F_ab) = exp(−½ (F_ij − F_ab)ᵀ Σ⁻¹ (F_ij − F_ab)), Σ = σ²·1,
//!
//! with F the segmentation decoder's features at the same scale and one learnable σ per layer
//! (the paper's "learnable parameter σ for each convolutional filter"; one per layer keeps K
//! independent of the output channel, so it is computed once per neighbourhood, not once per
//! filter).

use burn::module::Param;
use burn::nn::Initializer;
use burn::prelude::*;
use burn::tensor::module::unfold4d;
use burn::tensor::ops::UnfoldOptions;

#[derive(Module, Debug)]
pub struct PacConv2d {
    /// W, `[out, in·k·k]` (the layout of an unfolded neighbourhood).
    weight: Param<Tensor<2>>,
    bias: Param<Tensor<1>>,
    /// ln σ, so that σ stays positive.
    log_sigma: Param<Tensor<1>>,
    kernel: usize,
}

impl PacConv2d {
    pub fn new(input: usize, output: usize, kernel: usize, device: &Device) -> Self {
        let fan_in = input * kernel * kernel;
        // Conv2d's own initialisation, so that a PAC layer starts like the convolution it replaces.
        let init = Initializer::KaimingUniform {
            gain: 1.0 / 3f64.sqrt(),
            fan_out_only: false,
        };
        let bound = 1.0 / (fan_in as f64).sqrt();
        PacConv2d {
            weight: init.init_with([output, fan_in], Some(fan_in), Some(output), device),
            bias: Initializer::Uniform {
                min: -bound,
                max: bound,
            }
            .init([output], device),
            log_sigma: Initializer::Zeros.init([1], device),
            kernel,
        }
    }

    /// Overrides the weights (tests compare against an ordinary convolution).
    pub fn with_weights(mut self, weight: Tensor<4>, bias: Tensor<1>, sigma: f32) -> Self {
        let [o, c, k, _] = weight.dims();
        let device = weight.device();
        self.weight = Param::from_tensor(weight.reshape([o, c * k * k]));
        self.bias = Param::from_tensor(bias);
        self.log_sigma = Param::from_tensor(Tensor::from_floats([sigma.ln()], &device));
        self.kernel = k;
        self
    }

    pub fn sigma(&self) -> Tensor<1> {
        self.log_sigma.val().exp()
    }

    /// `x`: `[n, in, h, w]`; `guide` (F): `[n, d, h, w]` → `[n, out, h, w]`.
    pub fn forward(&self, x: Tensor<4>, guide: Tensor<4>) -> Tensor<4> {
        let [n, c, h, w] = x.dims();
        let d = guide.dims()[1];
        let k2 = self.kernel * self.kernel;
        let l = h * w;
        let unfold = |t: Tensor<4>| {
            let p = self.kernel / 2;
            unfold4d(
                t,
                [self.kernel, self.kernel],
                UnfoldOptions::new([1, 1], [p, p], [1, 1]),
            )
        };
        let kernel = adaptive_kernel(
            unfold(guide.clone()).reshape([n, d, k2, l]),
            guide.reshape([n, d, 1, l]),
            self.sigma(),
        );
        let weighted = unfold(x).reshape([n, c, k2, l]) * kernel;
        let out = self
            .weight
            .val()
            .unsqueeze::<3>()
            .repeat_dim(0, n)
            .matmul(weighted.reshape([n, c * k2, l]));
        let [o, _] = self.weight.dims();
        (out + self.bias.val().reshape([1, o, 1])).reshape([n, o, h, w])
    }
}

/// K(F_ij, F_ab) for every neighbour ab of every pixel ij: `neighbours` `[n, d, k², L]`,
/// `centre` `[n, d, 1, L]` → `[n, 1, k², L]`.
pub fn adaptive_kernel(neighbours: Tensor<4>, centre: Tensor<4>, sigma: Tensor<1>) -> Tensor<4> {
    let squared = (neighbours - centre).square().sum_dim(1);
    let inv_var = sigma.square().recip().reshape([1, 1, 1, 1]);
    (squared * inv_var).mul_scalar(-0.5).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::PaddingConfig2d;
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::Distribution;

    fn max_abs(t: Tensor<4>) -> f32 {
        t.abs().max().into_scalar::<f32>()
    }

    #[test]
    fn with_a_uniform_guide_it_is_an_ordinary_convolution() {
        let device = Device::flex();
        let conv = Conv2dConfig::new([3, 5], [3, 3])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init(&device);
        let pac =
            PacConv2d::new(3, 5, 3, &device).with_weights(conv.weight.val(), conv.bias.as_ref().unwrap().val(), 1.0);
        let x = Tensor::<4>::random([2, 3, 7, 9], Distribution::Normal(0.0, 1.0), &device);
        let guide = Tensor::<4>::ones([2, 4, 7, 9], &device);
        let diff = max_abs(pac.forward(x.clone(), guide) - conv.forward(x));
        assert!(diff < 1e-5, "PAC with K ≡ 1 differs from conv2d by {diff}");
    }

    #[test]
    fn the_kernel_cuts_across_a_guide_edge() {
        // The guide splits the image into two halves; with a small σ, the output on the left
        // half must not see the right half's input at all.
        let device = Device::flex();
        let (h, w) = (6, 8);
        let guide = Tensor::<4>::from_data(
            TensorData::new(
                (0..h * w)
                    .map(|i| if i % w < w / 2 { 0.0f32 } else { 10.0 })
                    .collect::<Vec<_>>(),
                [1, 1, h, w],
            ),
            &device,
        );
        let weight = Tensor::<4>::ones([1, 1, 3, 3], &device);
        let pac = PacConv2d::new(1, 1, 3, &device).with_weights(weight, Tensor::zeros([1], &device), 0.5);
        let left = Tensor::<4>::zeros([1, 1, h, w / 2], &device);
        let right = Tensor::<4>::ones([1, 1, h, w / 2], &device);
        let out = pac.forward(Tensor::cat(vec![left, right], 3), guide);
        let left_out = out.clone().slice([0..1, 0..1, 0..h, 0..w / 2]);
        assert!(max_abs(left_out) < 1e-6, "the left half leaks the right half's values");
        // In the right half's interior every neighbour counts: 9 ones.
        let centre = out.slice([0..1, 0..1, 2..3, 6..7]).into_scalar::<f32>();
        assert!((centre - 9.0).abs() < 1e-4, "{centre}");
    }

    #[test]
    fn sigma_receives_a_gradient() {
        let device = Device::flex().autodiff();
        let pac = PacConv2d::new(2, 3, 3, &device);
        let x = Tensor::<4>::random([1, 2, 5, 5], Distribution::Normal(0.0, 1.0), &device);
        let guide = Tensor::<4>::random([1, 4, 5, 5], Distribution::Normal(0.0, 1.0), &device);
        let grads = pac.forward(x, guide).square().sum().backward();
        let g = pac.log_sigma.val().grad(&grads).expect("σ is a parameter");
        assert!(g.into_scalar::<f32>() != 0.0);
    }
}
