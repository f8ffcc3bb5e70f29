//! The patchwise self-attention encoder (SAN: Zhao, Jia, Koltun, "Exploring Self-attention for
//! Image Recognition", CVPR 2020) that SVDistNet uses, as a drop-in alternative to the ResNet
//! encoder: same scales, same widths, C_t joins the same inputs.
//!
//! Layout conventions, shared by the code and its naive reference in the tests:
//! - a k×k footprint of a `c`-channel tensor has `c·k²` channels, channel `ch·k² + dy·k + dx`
//!   holding channel `ch` at offset `(dy − k/2, dx − k/2)`, zero outside the image (unfold4d's order);
//! - γ's `k²·g` output channels are `j·k² + dy·k + dx` for weight channel `j < g`, and output
//!   channel `o` uses weight channel `o mod g` (SAN's aggregation kernel interleaves the sharing).

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::module::{max_pool2d, unfold4d};
use burn::tensor::ops::{MaxPoolOptions, PadMode, UnfoldOptions};

use crate::camera_input::{CT_CHANNELS, CameraTensors};

#[derive(Config, Debug, PartialEq)]
pub struct SanConfig {
    /// Channels of the stem and first stage; later stages double it, as in the ResNet encoder.
    #[config(default = 16)]
    pub base_channels: usize,
    /// Bottleneck blocks per stage (SAN10: [2, 1, 2, 4]).
    #[config(default = "[1, 1, 1, 1]")]
    pub blocks: [usize; 4],
    /// Footprint side, odd (SAN: 7; 3 keeps a CPU usable).
    #[config(default = 3)]
    pub kernel: usize,
    /// Output channels that share one attention weight channel (SAN: 8).
    #[config(default = 4)]
    pub share: usize,
}

fn conv1x1(input: usize, output: usize, bias: bool, device: &Device) -> Conv2d {
    Conv2dConfig::new([input, output], [1, 1]).with_bias(bias).init(device)
}

fn bn(channels: usize, device: &Device) -> BatchNorm {
    BatchNormConfig::new(channels).init(device)
}

fn bn_relu(bn: &BatchNorm, x: Tensor<4>) -> Tensor<4> {
    relu(bn.forward(x))
}

/// The zero-padded k×k footprint of every position, `[n, c·k², h, w]` (order in the module docs).
pub fn footprint(x: Tensor<4>, kernel: usize) -> Tensor<4> {
    let [n, c, h, w] = x.dims();
    let r = kernel / 2;
    // Padding here rather than in UnfoldOptions keeps unfold4d on its strided-view path: with
    // padding it falls back to a dense conv2d against a one-hot [c·k², c, k, k] kernel, whose
    // cost grows with (c·k²)² per pixel and would dominate the whole network at k = 7.
    let padded = x.pad([(r, r), (r, r)], PadMode::Constant(0.0));
    let options = UnfoldOptions::new([1, 1], [0, 0], [1, 1]);
    unfold4d(padded, [kernel, kernel], options).reshape([n, c * kernel * kernel, h, w])
}

/// y_i = Σ_j w_ij ⊙ v_j over the k×k footprint of i; `weights` is `[n, g·k², h, w]` (γ's
/// output), `values` `[n, c, h, w]` with `g` dividing `c`.
pub fn aggregate(values: Tensor<4>, weights: Tensor<4>, kernel: usize) -> Tensor<4> {
    let [n, c, h, w] = values.dims();
    let kk = kernel * kernel;
    let g = weights.dims()[1] / kk;
    let values: Tensor<5> = footprint(values, kernel).reshape([n, c / g, g, kk, h * w]);
    let weights: Tensor<5> = weights.reshape([n, 1, g, kk, h * w]);
    (values * weights).sum_dim(3).reshape([n, c, h, w])
}

/// Weight channels for `channels` shared `share` ways: the most that divide `channels` evenly
/// without sharing less than asked, so that any width and share build (a SAM narrower than
/// `share` shares one weight channel across all of its channels).
fn weight_channels(channels: usize, share: usize) -> usize {
    (1..=(channels / share.max(1)).max(1))
        .rev()
        .find(|g| channels.is_multiple_of(*g))
        .unwrap_or(1)
}

/// The patchwise self-attention module: the weights at i come from φ(x_i) and ψ over the whole
/// footprint of i, so each position attends with its own pattern rather than pairwise scores.
#[derive(Module, Debug)]
pub struct Sam {
    phi: Conv2d,
    psi: Conv2d,
    beta: Conv2d,
    gamma: Gamma,
    kernel: usize,
}

/// γ: BN, ReLU, 1×1 conv, BN, ReLU, 1×1 conv, from the relation features to k²·g weights.
#[derive(Module, Debug)]
pub struct Gamma {
    bn_in: BatchNorm,
    squeeze: Conv2d,
    bn_mid: BatchNorm,
    expand: Conv2d,
}

impl Gamma {
    fn new(input: usize, weight_channels: usize, kernel: usize, device: &Device) -> Self {
        Gamma {
            bn_in: bn(input, device),
            squeeze: conv1x1(input, weight_channels, false, device),
            bn_mid: bn(weight_channels, device),
            expand: conv1x1(weight_channels, kernel * kernel * weight_channels, true, device),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let x = self.squeeze.forward(bn_relu(&self.bn_in, x));
        self.expand.forward(bn_relu(&self.bn_mid, x))
    }
}

impl Sam {
    /// `channels` in and out, `relation` channels for φ and ψ, weights shared by `share` channels.
    fn new(channels: usize, relation: usize, share: usize, kernel: usize, device: &Device) -> Self {
        let weight_channels = weight_channels(channels, share);
        Sam {
            phi: conv1x1(channels, relation, true, device),
            psi: conv1x1(channels, relation, true, device),
            beta: conv1x1(channels, channels, true, device),
            gamma: Gamma::new(relation * (kernel * kernel + 1), weight_channels, kernel, device),
            kernel,
        }
    }

    /// The attention weights, `[n, g·k², h, w]`.
    fn weights(&self, x: Tensor<4>) -> Tensor<4> {
        let relation = Tensor::cat(
            vec![self.phi.forward(x.clone()), footprint(self.psi.forward(x), self.kernel)],
            1,
        );
        self.gamma.forward(relation)
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        aggregate(self.beta.forward(x.clone()), self.weights(x), self.kernel)
    }
}

/// SAN's pre-activation bottleneck: BN-ReLU-1×1 conv-BN-ReLU-SAM-BN-ReLU-1×1 conv, plus x.
#[derive(Module, Debug)]
pub struct Bottleneck {
    bn_in: BatchNorm,
    reduce: Conv2d,
    bn_sam: BatchNorm,
    sam: Sam,
    bn_out: BatchNorm,
    restore: Conv2d,
}

impl Bottleneck {
    fn new(width: usize, share: usize, kernel: usize, device: &Device) -> Self {
        // SAN runs the SAM at a quarter of the block width with relation channels a quarter of
        // that; half keeps the SAM at least `share` wide at base width 16, so sharing still means
        // something in the first stage.
        let mid = (width / 2).max(1);
        Bottleneck {
            bn_in: bn(width, device),
            reduce: conv1x1(width, mid, false, device),
            bn_sam: bn(mid, device),
            sam: Sam::new(mid, (mid / 4).max(1), share, kernel, device),
            bn_out: bn(mid, device),
            restore: conv1x1(mid, width, true, device),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = self.reduce.forward(bn_relu(&self.bn_in, x.clone()));
        let y = self.sam.forward(bn_relu(&self.bn_sam, y));
        x + self.restore.forward(bn_relu(&self.bn_out, y))
    }
}

/// One encoder stage: C_t joins its input, a transition (BN-ReLU-1×1 conv, 2×2 max pool) halves
/// the scale, then bottlenecks and SAN's closing BN-ReLU.
#[derive(Module, Debug)]
pub struct SanStage {
    bn_in: BatchNorm,
    transition: Conv2d,
    blocks: Vec<Bottleneck>,
    bn_out: BatchNorm,
}

impl SanStage {
    fn new(input: usize, output: usize, count: usize, config: &SanConfig, device: &Device) -> Self {
        SanStage {
            bn_in: bn(input + CT_CHANNELS, device),
            transition: conv1x1(input + CT_CHANNELS, output, false, device),
            blocks: (0..count.max(1))
                .map(|_| Bottleneck::new(output, config.share, config.kernel, device))
                .collect(),
            bn_out: bn(output, device),
        }
    }

    fn forward(&self, x: Tensor<4>, ct: Tensor<4>) -> Tensor<4> {
        let x = self
            .transition
            .forward(bn_relu(&self.bn_in, Tensor::cat(vec![x, ct], 1)));
        let x = max_pool2d(x, MaxPoolOptions::new([2, 2]).with_stride([2, 2]));
        bn_relu(&self.bn_out, self.blocks.iter().fold(x, |x, b| b.forward(x)))
    }
}

#[derive(Module, Debug)]
pub struct SanEncoder {
    stem: Conv2d,
    stem_bn: BatchNorm,
    stages: Vec<SanStage>,
}

impl SanConfig {
    /// Channel widths of the five outputs, as the ResNet encoder's.
    pub fn widths(&self) -> [usize; 5] {
        let c = self.base_channels;
        [c, c, 2 * c, 4 * c, 8 * c]
    }

    pub fn init(&self, device: &Device) -> SanEncoder {
        assert!(self.kernel % 2 == 1, "SAN kernel must be odd, got {}", self.kernel);
        let widths = self.widths();
        let c = self.base_channels;
        SanEncoder {
            // SAN's stem is convolutional as well; this is the ResNet encoder's, so the two differ
            // only after 1/2.
            stem: Conv2dConfig::new([3 + CT_CHANNELS, c], [3, 3])
                .with_stride([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .with_bias(false)
                .init(device),
            stem_bn: bn(c, device),
            stages: (0..4)
                .map(|k| SanStage::new(widths[k], widths[k + 1], self.blocks[k], self, device))
                .collect(),
        }
    }
}

impl SanEncoder {
    /// `image`: `[n, 3, h, w]` with h, w multiples of 32; returns the features at 1/2, 1/4, 1/8,
    /// 1/16, 1/32 of the input, widths [c, c, 2c, 4c, 8c]. C_t index k enters output k.
    pub fn forward(&self, image: Tensor<4>, ct: &CameraTensors) -> [Tensor<4>; 5] {
        let stem = Tensor::cat(vec![image, ct[0].clone()], 1);
        let stem = bn_relu(&self.stem_bn, self.stem.forward(stem));
        let mut features = vec![stem];
        for (k, stage) in self.stages.iter().enumerate() {
            let x = features[k].clone();
            features.push(stage.forward(x, ct[k + 1].clone()));
        }
        features.try_into().expect("one stem and four stages")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encoder::ResnetEncoder;
    use crate::model::ModelConfig;
    use burn::tensor::{Distribution, TensorData};
    use std::time::Instant;

    fn random<const D: usize>(shape: [usize; D], device: &Device) -> Tensor<D> {
        Tensor::random(shape, Distribution::Normal(0.0, 1.0), device)
    }

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
    }

    fn camera_tensors(n: usize, h: usize, w: usize, device: &Device) -> CameraTensors {
        std::array::from_fn(|k| random([n, CT_CHANNELS, h >> k, w >> k], device))
    }

    fn max_diff(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
    }

    /// SAM by hand, one position at a time: gather the relation vector, run γ on it alone (batch
    /// norm without autodiff uses running statistics, so γ is pointwise), weight the footprint.
    fn naive_sam(sam: &Sam, x: Tensor<4>) -> Vec<f32> {
        let [n, c, h, w] = x.dims();
        let k = sam.kernel;
        let r = k as isize / 2;
        let device = x.device();
        let phi = values(sam.phi.forward(x.clone()));
        let psi = values(sam.psi.forward(x.clone()));
        let beta = values(sam.beta.forward(x));
        let rel = sam.phi.weight.dims()[0];
        let at = |t: &[f32], ch: usize, chans: usize, b: usize, y: isize, x: isize| {
            let inside = (0..h as isize).contains(&y) && (0..w as isize).contains(&x);
            if inside {
                t[((b * chans + ch) * h + y as usize) * w + x as usize]
            } else {
                0.0
            }
        };
        let offsets: Vec<(isize, isize)> = (0..k * k)
            .map(|p| ((p / k) as isize - r, (p % k) as isize - r))
            .collect();
        let mut relation = Vec::new();
        for b in 0..n {
            for (y, x) in (0..h as isize).flat_map(|y| (0..w as isize).map(move |x| (y, x))) {
                relation.extend((0..rel).map(|ch| at(&phi, ch, rel, b, y, x)));
                for ch in 0..rel {
                    relation.extend(offsets.iter().map(|&(dy, dx)| at(&psi, ch, rel, b, y + dy, x + dx)));
                }
            }
        }
        let positions = n * h * w;
        let features = relation.len() / positions;
        let relation = Tensor::<4>::from_data(TensorData::new(relation, [positions, features, 1, 1]), &device);
        let weights = values(sam.gamma.forward(relation));
        let g = weights.len() / positions / (k * k);
        let mut out = vec![0.0; n * c * h * w];
        for b in 0..n {
            for (i, (y, x)) in (0..h as isize)
                .flat_map(|y| (0..w as isize).map(move |x| (y, x)))
                .enumerate()
            {
                let wi = &weights[(b * h * w + i) * g * k * k..][..g * k * k];
                for o in 0..c {
                    let j = o % g;
                    out[((b * c + o) * h + y as usize) * w + x as usize] = offsets
                        .iter()
                        .enumerate()
                        .map(|(p, &(dy, dx))| wi[j * k * k + p] * at(&beta, o, c, b, y + dy, x + dx))
                        .sum();
                }
            }
        }
        out
    }

    #[test]
    fn sam_matches_a_naive_per_pixel_loop() {
        let device = Device::flex();
        device.seed(3);
        // Non-square and small enough that the footprint hits the border from every side.
        for (kernel, share) in [(3, 4), (5, 2), (3, 8)] {
            let sam = Sam::new(8, 2, share, kernel, &device);
            let x = random([2, 8, 5, 6], &device);
            let fast = values(sam.forward(x.clone()));
            let diff = max_diff(&fast, &naive_sam(&sam, x));
            // f32 sums of a few dozen O(1) products: rounding stays far below 1e-4.
            assert!(diff < 1e-4, "k {kernel}, share {share}: max difference {diff}");
        }
    }

    #[test]
    fn weight_channels_divide_the_width_and_share_at_least_as_asked() {
        assert_eq!(weight_channels(32, 4), 8);
        assert_eq!(weight_channels(8, 8), 1);
        assert_eq!(weight_channels(4, 8), 1);
        assert_eq!(weight_channels(15, 3), 5);
        // 15 / 2 = 7 does not divide 15: the next smaller divisor, 5, shares 3 ways.
        assert_eq!(weight_channels(15, 2), 5);
    }

    #[test]
    fn output_scales_and_widths_match_the_resnet_encoder() {
        let device = Device::flex();
        for (h, w) in [(64, 64), (256, 192)] {
            let config = SanConfig::new();
            let encoder = config.init(&device);
            let out = encoder.forward(random([1, 3, h, w], &device), &camera_tensors(1, h, w, &device));
            for (k, (f, width)) in out.iter().zip(config.widths()).enumerate() {
                assert_eq!(
                    f.dims(),
                    [1, width, h >> (k + 1), w >> (k + 1)],
                    "output {k} at {h}×{w}"
                );
            }
            assert_eq!(config.widths(), [16, 16, 32, 64, 128]);
        }
    }

    #[test]
    fn camera_tensor_k_reaches_outputs_k_and_deeper_only() {
        let device = Device::flex();
        device.seed(4);
        let (h, w) = (64, 96);
        let encoder = SanConfig::new().with_base_channels(8).init(&device);
        let image = random([1, 3, h, w], &device);
        let ct = camera_tensors(1, h, w, &device);
        let base: Vec<Vec<f32>> = encoder.forward(image.clone(), &ct).map(values).into();
        for k in 0..5 {
            let mut changed = ct.clone();
            changed[k] = changed[k].clone() + random(changed[k].dims(), &device);
            let out = encoder.forward(image.clone(), &changed).map(values);
            for (f, (a, b)) in base.iter().zip(&out).enumerate() {
                let diff = max_diff(a, b);
                assert_eq!(diff > 1e-5, f >= k, "C_t {k}, output {f}: max difference {diff}");
            }
        }
    }

    fn grad_abs_sum<const D: usize>(param: &Tensor<D>, grads: &burn::tensor::Gradients) -> f32 {
        param.grad(grads).map_or(0.0, |g| g.abs().sum().into_scalar::<f32>())
    }

    #[test]
    fn gradients_reach_phi_psi_beta_and_gamma_in_every_block() {
        let device = Device::flex().autodiff();
        device.seed(5);
        let (h, w) = (64, 64);
        let encoder = SanConfig::new()
            .with_base_channels(8)
            .with_blocks([1, 2, 1, 1])
            .init(&device);
        let out = encoder.forward(random([2, 3, h, w], &device), &camera_tensors(2, h, w, &device));
        // A fixed random projection of every output: a plain sum would vanish through batch norms.
        let loss = out
            .into_iter()
            .map(|f| (f.clone() * random(f.dims(), &device)).sum())
            .reduce(|a, b| a + b)
            .unwrap();
        let grads = loss.backward();
        for (s, stage) in encoder.stages.iter().enumerate() {
            for (b, block) in stage.blocks.iter().enumerate() {
                let sam = &block.sam;
                let g = &sam.gamma;
                for (name, conv) in [
                    ("φ", &sam.phi),
                    ("ψ", &sam.psi),
                    ("β", &sam.beta),
                    ("γ squeeze", &g.squeeze),
                    ("γ expand", &g.expand),
                ] {
                    let sum = grad_abs_sum(&conv.weight.val(), &grads);
                    assert!(sum > 0.0, "stage {s} block {b}: no gradient on {name}");
                }
                for (name, bn) in [("γ bn_in", &g.bn_in), ("γ bn_mid", &g.bn_mid)] {
                    let sum = grad_abs_sum(&bn.gamma.val(), &grads);
                    assert!(sum > 0.0, "stage {s} block {b}: no gradient on {name}");
                }
            }
        }
    }

    /// Forward + backward images/s at 256×192, batch 4, on this CPU:
    /// `cargo test -p svdist-trainer --lib san::tests::throughput -- --ignored --nocapture`.
    #[test]
    #[ignore = "a measurement, minutes on a CPU"]
    fn throughput() {
        let device = Device::flex().autodiff();
        device.seed(6);
        let (n, h, w, steps) = (4, 256, 192, 3);
        let image = random([n, 3, h, w], &device);
        let ct = camera_tensors(n, h, w, &device);
        let time = |name: &str, step: &dyn Fn() -> Tensor<1>| {
            step().backward();
            let start = Instant::now();
            for _ in 0..steps {
                step().backward();
            }
            let rate = (n * steps) as f64 / start.elapsed().as_secs_f64();
            println!("{name}: {rate:.2} images/s (forward + backward, batch {n}, {h}×{w})");
        };
        let sum_of_means = |f: [Tensor<4>; 5]| f.into_iter().map(|f| f.mean()).reduce(|a, b| a + b).unwrap();
        let resnet = ModelConfig::new().init(&device);
        time("ResNet whole net (ModelConfig::new())", &|| {
            resnet.forward(image.clone(), ct.clone()).mean()
        });
        let config = SanConfig::new();
        let resnet = ResnetEncoder::new(3, config.base_channels, config.blocks, &device);
        time("ResNet encoder alone, same base width and blocks", &|| {
            sum_of_means(resnet.forward(image.clone(), &ct))
        });
        for kernel in [3, 7] {
            let san = config.clone().with_kernel(kernel).init(&device);
            time(
                &format!("SAN encoder alone, kernel {kernel}, share {}", config.share),
                &|| sum_of_means(san.forward(image.clone(), &ct)),
            );
        }
    }
}
