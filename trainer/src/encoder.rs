//! The shared encoders: a ResNet-style one and SAN's patchwise self-attention one
//! ([`crate::san`]), both with C_t concatenated into the input of the stem and of every stage
//! (SVDistNet, "Camera Geometry Tensor C_t"). Both return the same five feature maps, so the
//! decoders do not know which one they are fed by. The ResNet joins C_t through
//! [`crate::camera_conv::conv_joined`], which computes the same layer without the copy.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;

use crate::camera_conv::conv_joined;
use crate::camera_input::{CT_CHANNELS, CameraTensors};
use crate::san::SanEncoder;

/// Features at 1/2, 1/4, 1/8, 1/16 and 1/32 of the input, widths [c, c, 2c, 4c, 8c].
pub type Features = [Tensor<4>; 5];

/// The channel widths of [`Features`] for a base width `c`.
pub fn widths(c: usize) -> [usize; 5] {
    [c, c, 2 * c, 4 * c, 8 * c]
}

pub(crate) fn conv(input: usize, output: usize, kernel: usize, stride: usize, device: &Device) -> Conv2d {
    let p = kernel / 2;
    Conv2dConfig::new([input, output], [kernel, kernel])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
        .with_bias(false)
        .init(device)
}

/// conv → batch norm (the caller applies the non-linearity, so that a residual sum can come first).
#[derive(Module, Debug)]
pub struct ConvBn {
    conv: Conv2d,
    bn: BatchNorm,
}

impl ConvBn {
    pub fn new(input: usize, output: usize, kernel: usize, stride: usize, device: &Device) -> Self {
        ConvBn {
            conv: conv(input, output, kernel, stride, device),
            bn: BatchNormConfig::new(output).init(device),
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        self.bn.forward(self.conv.forward(x))
    }

    /// `forward(cat([x, ct], 1))`.
    pub fn forward_joined(&self, x: Tensor<4>, ct: Tensor<4>) -> Tensor<4> {
        self.bn.forward(conv_joined(&self.conv, x, ct))
    }
}

/// ResNet's basic block, with a projected shortcut where the shape changes.
#[derive(Module, Debug)]
pub struct BasicBlock {
    first: ConvBn,
    second: ConvBn,
    shortcut: Option<ConvBn>,
}

impl BasicBlock {
    pub fn new(input: usize, output: usize, stride: usize, device: &Device) -> Self {
        BasicBlock {
            first: ConvBn::new(input, output, 3, stride, device),
            second: ConvBn::new(output, output, 3, 1, device),
            shortcut: (stride != 1 || input != output).then(|| ConvBn::new(input, output, 1, stride, device)),
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = self.second.forward(relu(self.first.forward(x.clone())));
        let skip = match &self.shortcut {
            Some(s) => s.forward(x),
            None => x,
        };
        relu(y + skip)
    }

    /// `forward(cat([x, ct], 1))`: both convolutions that read the joined input take it split.
    pub fn forward_joined(&self, x: Tensor<4>, ct: Tensor<4>) -> Tensor<4> {
        let Some(shortcut) = &self.shortcut else {
            // The identity shortcut adds the joined input itself.
            return self.forward(Tensor::cat(vec![x, ct], 1));
        };
        let y = self
            .second
            .forward(relu(self.first.forward_joined(x.clone(), ct.clone())));
        relu(y + shortcut.forward_joined(x, ct))
    }
}

/// One encoder stage: C_t joins its input, then residual blocks, the first with stride 2.
#[derive(Module, Debug)]
pub struct Stage {
    blocks: Vec<BasicBlock>,
}

impl Stage {
    pub fn new(input: usize, output: usize, count: usize, device: &Device) -> Self {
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

    pub fn forward(&self, x: Tensor<4>, ct: Tensor<4>) -> Tensor<4> {
        let mut blocks = self.blocks.iter();
        let joined = match blocks.next() {
            Some(first) => first.forward_joined(x, ct),
            None => Tensor::cat(vec![x, ct], 1),
        };
        blocks.fold(joined, |x, b| b.forward(x))
    }
}

/// A ResNet-style encoder (ResNet-18 at base width 64 and blocks [2, 2, 2, 2]) whose stem takes
/// `input` image channels (3 for the distance network, 6 for the pose network's frame pair).
#[derive(Module, Debug)]
pub struct ResnetEncoder {
    stem: ConvBn,
    stages: Vec<Stage>,
}

impl ResnetEncoder {
    pub fn new(input: usize, base: usize, blocks: [usize; 4], device: &Device) -> Self {
        let w = widths(base);
        ResnetEncoder {
            stem: ConvBn::new(input + CT_CHANNELS, base, 3, 2, device),
            stages: (0..4).map(|k| Stage::new(w[k], w[k + 1], blocks[k], device)).collect(),
        }
    }

    pub fn forward(&self, image: Tensor<4>, ct: &CameraTensors) -> Features {
        let stem = relu(self.stem.forward_joined(image, ct[0].clone()));
        let s1 = self.stages[0].forward(stem.clone(), ct[1].clone());
        let s2 = self.stages[1].forward(s1.clone(), ct[2].clone());
        let s3 = self.stages[2].forward(s2.clone(), ct[3].clone());
        let s4 = self.stages[3].forward(s3.clone(), ct[4].clone());
        [stem, s1, s2, s3, s4]
    }
}

/// The encoder a [`crate::model::ModelConfig`] chose.
#[derive(Module, Debug)]
pub enum Encoder {
    Resnet(ResnetEncoder),
    San(SanEncoder),
}

impl Encoder {
    pub fn forward(&self, image: Tensor<4>, ct: &CameraTensors) -> Features {
        match self {
            Encoder::Resnet(e) => e.forward(image, ct),
            Encoder::San(e) => e.forward(image, ct),
        }
    }
}
