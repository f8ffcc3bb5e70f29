//! U-Net decoders from 1/32 back to 1/2 of the input: at every scale, upsample, convolve, then
//! join the encoder's skip connection and C_t at that scale (SVDistNet feeds C_t into every skip).
//! The distance decoder may fuse through pixel-adaptive convolutions guided by the semantic
//! decoder's features at the same scale ([`crate::pac`]).

use burn::nn::PaddingConfig2d;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};

use crate::camera_conv::conv_joined;
use crate::camera_input::{CT_CHANNELS, CameraTensors};
use crate::encoder::{Features, widths};
use crate::pac::PacConv2d;

fn conv3(input: usize, output: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([input, output], [3, 3])
        .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
        .init(device)
}

pub fn upsample(x: Tensor<4>, h: usize, w: usize, mode: InterpolateMode) -> Tensor<4> {
    interpolate(x, InterpolateOptions::new(mode).with_output_size([h, w]))
}

#[derive(Module, Debug)]
pub enum Fuse {
    Conv(Conv2d),
    Pac(PacConv2d),
}

/// Upsample ×2, conv, then join the skip connection and C_t at that scale, and fuse.
#[derive(Module, Debug)]
pub struct UpBlock {
    up: Conv2d,
    fuse: Fuse,
}

impl UpBlock {
    fn new(input: usize, skip: usize, output: usize, guided: bool, device: &Device) -> Self {
        let joined = output + skip + CT_CHANNELS;
        UpBlock {
            up: conv3(input, output, device),
            fuse: if guided {
                Fuse::Pac(PacConv2d::new(joined, output, 3, device))
            } else {
                Fuse::Conv(conv3(joined, output, device))
            },
        }
    }

    fn forward(&self, x: Tensor<4>, skip: Tensor<4>, ct: Tensor<4>, guide: Option<Tensor<4>>) -> Tensor<4> {
        let [_, _, h, w] = skip.dims();
        let x = relu(self.up.forward(upsample(x, h, w, InterpolateMode::Nearest)));
        let features = Tensor::cat(vec![x, skip], 1);
        relu(match (&self.fuse, guide) {
            (Fuse::Pac(pac), Some(f)) => pac.forward(Tensor::cat(vec![features, ct], 1), f),
            // A guided block run without its guide would silently be another network.
            (Fuse::Pac(_), None) => panic!("a semantically guided decoder needs the semantic features"),
            (Fuse::Conv(conv), _) => conv_joined(conv, features, ct),
        })
    }
}

/// What a decoder returns: its head's output at 1/2 of the input size, and its features at
/// 1/16, 1/8, 1/4, 1/2 (the guide for another decoder).
pub struct Decoded {
    pub head: Tensor<4>,
    pub features: [Tensor<4>; 4],
}

#[derive(Module, Debug)]
pub struct Decoder {
    blocks: Vec<UpBlock>,
    head: Conv2d,
}

impl Decoder {
    /// `outputs`: the head's channels (1 for distance, the class count for semantics);
    /// `guided`: fuse with pixel-adaptive convolutions.
    pub fn new(base: usize, outputs: usize, guided: bool, device: &Device) -> Self {
        let w = widths(base);
        Decoder {
            blocks: (0..4)
                .map(|k| UpBlock::new(w[4 - k], w[3 - k], w[3 - k], guided, device))
                .collect(),
            head: conv3(base, outputs, device),
        }
    }

    pub fn forward(&self, features: &Features, ct: &CameraTensors, guide: Option<&[Tensor<4>; 4]>) -> Decoded {
        let [stem, s1, s2, s3, s4] = features.clone();
        let skips = [s3, s2, s1, stem];
        let mut x = s4;
        let mut out: Vec<Tensor<4>> = Vec::with_capacity(4);
        for (k, (block, skip)) in self.blocks.iter().zip(skips).enumerate() {
            x = block.forward(x, skip, ct[4 - k].clone(), guide.map(|g| g[k].clone()));
            out.push(x.clone());
        }
        Decoded {
            head: self.head.forward(x),
            features: out.try_into().expect("four blocks"),
        }
    }
}
