//! The distance network: a ResNet-style encoder and a U-Net decoder, with the camera geometry
//! tensor C_t concatenated into the input of every encoder stage and into every skip connection
//! (SVDistNet, "Camera Geometry Tensor C_t"). Without C_t the same six channels carry zeros, so
//! both variants have exactly the same architecture and parameter count.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid};
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};

/// Channels of C_t (cc_x, cc_y, a_x, a_y, nc_x, nc_y).
pub const CT_CHANNELS: usize = 6;
/// The network's input must be divisible by this (five stride-2 stages).
pub const SIZE_MULTIPLE: u32 = 32;
/// D = m·σ + n, bounded to [MIN_DISTANCE, MAX_DISTANCE] metres (the paper's implementation details).
pub const MIN_DISTANCE: f32 = 0.1;
pub const MAX_DISTANCE: f32 = 100.0;
/// A fixed offset on the output logit, so that an untrained network starts near 5 m (σ ≈ 0.047)
/// rather than at the range's middle, 50 m, which no surround-view scene is.
const LOGIT_OFFSET: f64 = -3.0;

#[derive(Config, Debug, PartialEq)]
pub struct ModelConfig {
    /// Channels of the stem and first stage; later stages double it (ResNet-18: 64).
    #[config(default = 16)]
    pub base_channels: usize,
    /// Residual blocks per stage (ResNet-18: [2, 2, 2, 2]).
    #[config(default = "[1, 1, 1, 1]")]
    pub blocks: [usize; 4],
    /// Feed C_t; when false its channels are zero.
    #[config(default = true)]
    pub camera_tensor: bool,
}

fn conv(input: usize, output: usize, kernel: usize, stride: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([input, output], [kernel, kernel])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(
            kernel / 2,
            kernel / 2,
            kernel / 2,
            kernel / 2,
        ))
        .with_bias(false)
        .init(device)
}

/// conv → batch norm → ReLU.
#[derive(Module, Debug)]
pub struct ConvBn {
    conv: Conv2d,
    bn: BatchNorm,
}

impl ConvBn {
    fn new(input: usize, output: usize, kernel: usize, stride: usize, device: &Device) -> Self {
        ConvBn {
            conv: conv(input, output, kernel, stride, device),
            bn: BatchNormConfig::new(output).init(device),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        self.bn.forward(self.conv.forward(x))
    }
}

/// ResNet's basic block, with a projected shortcut where shape changes.
#[derive(Module, Debug)]
pub struct BasicBlock {
    first: ConvBn,
    second: ConvBn,
    shortcut: Option<ConvBn>,
}

impl BasicBlock {
    fn new(input: usize, output: usize, stride: usize, device: &Device) -> Self {
        BasicBlock {
            first: ConvBn::new(input, output, 3, stride, device),
            second: ConvBn::new(output, output, 3, 1, device),
            shortcut: (stride != 1 || input != output).then(|| ConvBn::new(input, output, 1, stride, device)),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = self.second.forward(relu(self.first.forward(x.clone())));
        let skip = match &self.shortcut {
            Some(s) => s.forward(x),
            None => x,
        };
        relu(y + skip)
    }
}

/// One encoder stage: C_t joins its input, then residual blocks, the first with stride 2.
#[derive(Module, Debug)]
pub struct Stage {
    blocks: Vec<BasicBlock>,
}

impl Stage {
    fn new(input: usize, output: usize, count: usize, device: &Device) -> Self {
        let blocks = (0..count.max(1))
            .map(|i| {
                if i == 0 {
                    BasicBlock::new(input + CT_CHANNELS, output, 2, device)
                } else {
                    BasicBlock::new(output, output, 1, device)
                }
            })
            .collect();
        Stage { blocks }
    }

    fn forward(&self, x: Tensor<4>, ct: Tensor<4>) -> Tensor<4> {
        self.blocks
            .iter()
            .fold(Tensor::cat(vec![x, ct], 1), |x, b| b.forward(x))
    }
}

/// Upsample ×2, conv, then join the skip connection and C_t at that scale, conv.
#[derive(Module, Debug)]
pub struct UpBlock {
    up: Conv2d,
    fuse: Conv2d,
}

impl UpBlock {
    fn new(input: usize, skip: usize, output: usize, device: &Device) -> Self {
        let with_bias = |i, o| {
            Conv2dConfig::new([i, o], [3, 3])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(device)
        };
        UpBlock {
            up: with_bias(input, output),
            fuse: with_bias(output + skip + CT_CHANNELS, output),
        }
    }

    fn forward(&self, x: Tensor<4>, skip: Tensor<4>, ct: Tensor<4>) -> Tensor<4> {
        let [_, _, h, w] = skip.dims();
        let x = interpolate(
            x,
            InterpolateOptions::new(InterpolateMode::Nearest).with_output_size([h, w]),
        );
        let x = relu(self.up.forward(x));
        relu(self.fuse.forward(Tensor::cat(vec![x, skip, ct], 1)))
    }
}

/// C_t at the scales the network needs: index k is the tensor at 1/2^k of the input size,
/// k = 0..=4, each `[batch, 6, h/2^k, w/2^k]`.
pub type CameraTensors = [Tensor<4>; 5];

#[derive(Module, Debug)]
pub struct DistanceNet {
    stem: ConvBn,
    stages: Vec<Stage>,
    decoder: Vec<UpBlock>,
    head: Conv2d,
    camera_tensor: bool,
}

impl ModelConfig {
    pub fn init(&self, device: &Device) -> DistanceNet {
        let c = self.base_channels;
        let widths = [c, c, 2 * c, 4 * c, 8 * c];
        let stages = (0..4)
            .map(|k| Stage::new(widths[k], widths[k + 1], self.blocks[k], device))
            .collect();
        // Decoder from 1/32 back to 1/2: joins skips at 1/16, 1/8, 1/4 (stage outputs) and 1/2 (stem).
        let decoder = (0..4)
            .map(|k| UpBlock::new(widths[4 - k], widths[3 - k], widths[3 - k], device))
            .collect();
        DistanceNet {
            stem: ConvBn::new(3 + CT_CHANNELS, c, 3, 2, device),
            stages,
            decoder,
            head: Conv2dConfig::new([c, 1], [3, 3])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(device),
            camera_tensor: self.camera_tensor,
        }
    }
}

impl DistanceNet {
    pub fn uses_camera_tensor(&self) -> bool {
        self.camera_tensor
    }

    /// `image`: `[batch, 3, h, w]`, normalised; returns distance in metres, `[batch, 1, h, w]`.
    pub fn forward(&self, image: Tensor<4>, ct: CameraTensors) -> Tensor<4> {
        let [_, _, h, w] = image.dims();
        let ct = if self.camera_tensor {
            ct
        } else {
            ct.map(|t| t.zeros_like())
        };
        let [ct0, ct1, ct2, ct3, ct4] = ct;
        let stem = relu(self.stem.forward(Tensor::cat(vec![image, ct0], 1)));
        let s1 = self.stages[0].forward(stem.clone(), ct1.clone());
        let s2 = self.stages[1].forward(s1.clone(), ct2.clone());
        let s3 = self.stages[2].forward(s2.clone(), ct3.clone());
        let s4 = self.stages[3].forward(s3.clone(), ct4.clone());
        let x = self.decoder[0].forward(s4, s3, ct4);
        let x = self.decoder[1].forward(x, s2, ct3);
        let x = self.decoder[2].forward(x, s1, ct2);
        let x = self.decoder[3].forward(x, stem, ct1);
        let sigma = sigmoid(self.head.forward(x).add_scalar(LOGIT_OFFSET));
        let sigma = interpolate(
            sigma,
            InterpolateOptions::new(InterpolateMode::Bilinear).with_output_size([h, w]),
        );
        sigma.mul_scalar(MAX_DISTANCE - MIN_DISTANCE).add_scalar(MIN_DISTANCE)
    }
}
