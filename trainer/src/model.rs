//! SVDistNet: a shared encoder ([`crate::encoder`]: ResNet-style or SAN's patchwise
//! self-attention), a distance decoder and, for multi-task training, a semantic decoder whose
//! features guide the distance decoder through pixel-adaptive convolutions ([`crate::pac`]).
//! The camera input ([`crate::camera_input`]: C_t, per-pixel rays, or zeros) joins the input of
//! every encoder stage and every skip connection of both decoders. Every variant feeds the same
//! six channels, so all have exactly the same architecture and parameter count.

use burn::prelude::*;
use burn::tensor::activation::sigmoid;
use burn::tensor::ops::InterpolateMode;
use serde::{Deserialize, Serialize};

use crate::decoder::{Decoder, upsample};
use crate::encoder::{Encoder, ResnetEncoder};
use crate::san::SanConfig;

pub use crate::camera_input::{CAMERA_CHANNELS as CT_CHANNELS, CameraInput, CameraTensors};
/// The network's input must be divisible by this (five stride-2 stages).
pub const SIZE_MULTIPLE: u32 = 32;
/// D = m·σ + n, bounded to [MIN_DISTANCE, MAX_DISTANCE] metres (the paper's implementation details).
pub const MIN_DISTANCE: f32 = 0.1;
pub const MAX_DISTANCE: f32 = 100.0;
/// WoodScape's semantic classes (DESIGN.md: 0 void … 9 traffic_sign).
pub const CLASSES: usize = 10;
/// A fixed offset on the output logit, so that an untrained network starts near 5 m (σ ≈ 0.047)
/// rather than at the range's middle, 50 m, which no surround-view scene is.
const LOGIT_OFFSET: f64 = -3.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EncoderKind {
    /// ResNet-style (ResNet-18 at base 64, blocks [2, 2, 2, 2]).
    Resnet,
    /// SAN's patchwise self-attention (the paper's encoder).
    San,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelConfig {
    pub encoder: EncoderKind,
    /// Channels of the stem and first stage; later stages double it (ResNet-18: 64).
    pub base_channels: usize,
    /// Blocks per encoder stage (ResNet-18: [2, 2, 2, 2]).
    pub blocks: [usize; 4],
    /// What the camera channels carry: C_t, per-pixel rays, or zeros.
    pub camera_input: CameraInput,
    /// The field's name before `camera_input`, read from older run configs: false means
    /// `camera_input = none`. Never written.
    #[serde(default, skip_serializing)]
    pub camera_tensor: Option<bool>,
    /// A semantic decoder (WoodScape's ten classes), trained jointly.
    pub semantic: bool,
    /// Guide the distance decoder by the semantic features (pixel-adaptive convolutions);
    /// needs `semantic`.
    pub guidance: bool,
    /// SAN's footprint k (the paper's SAN10: 7) and share planes (8).
    pub san_kernel: usize,
    pub san_share: usize,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            encoder: EncoderKind::Resnet,
            base_channels: 16,
            blocks: [1, 1, 1, 1],
            camera_input: CameraInput::Ct,
            camera_tensor: None,
            semantic: false,
            guidance: false,
            san_kernel: 3,
            san_share: 4,
        }
    }
}

impl ModelConfig {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn with_base_channels(self, base_channels: usize) -> Self {
        ModelConfig { base_channels, ..self }
    }
    pub fn with_blocks(self, blocks: [usize; 4]) -> Self {
        ModelConfig { blocks, ..self }
    }
    pub fn with_camera_tensor(self, on: bool) -> Self {
        self.with_camera_input(if on { CameraInput::Ct } else { CameraInput::None })
    }
    pub fn with_camera_input(self, camera_input: CameraInput) -> Self {
        ModelConfig {
            camera_input,
            camera_tensor: None,
            ..self
        }
    }
    /// The camera input in force, after the legacy `camera_tensor` field.
    pub fn input(&self) -> CameraInput {
        match self.camera_tensor {
            Some(false) => CameraInput::None,
            _ => self.camera_input,
        }
    }
    pub fn with_encoder(self, encoder: EncoderKind) -> Self {
        ModelConfig { encoder, ..self }
    }
    /// The multi-task network: a semantic decoder guiding the distance decoder.
    pub fn with_semantic_guidance(self, on: bool) -> Self {
        ModelConfig {
            semantic: on,
            guidance: on,
            ..self
        }
    }

    /// Problems with the configuration, in words.
    pub fn check(&self) -> Result<(), String> {
        if self.base_channels == 0 || self.blocks.contains(&0) {
            return Err("model.base_channels and every model.blocks entry must be positive".into());
        }
        if self.guidance && !self.semantic {
            return Err("model.guidance needs model.semantic (the guide is the semantic decoder)".into());
        }
        if self.encoder == EncoderKind::San
            && (self.san_kernel.is_multiple_of(2)
                || self.san_share == 0
                || !self.base_channels.is_multiple_of(self.san_share))
        {
            return Err(format!(
                "model.san_kernel must be odd and model.san_share must divide model.base_channels \
                 (got kernel {}, share {}, base {})",
                self.san_kernel, self.san_share, self.base_channels
            ));
        }
        Ok(())
    }

    pub fn init(&self, device: &Device) -> DistanceNet {
        let c = self.base_channels;
        let encoder = match self.encoder {
            EncoderKind::Resnet => Encoder::Resnet(ResnetEncoder::new(3, c, self.blocks, device)),
            EncoderKind::San => Encoder::San(
                SanConfig::new()
                    .with_base_channels(c)
                    .with_blocks(self.blocks)
                    .with_kernel(self.san_kernel)
                    .with_share(self.san_share)
                    .init(device),
            ),
        };
        DistanceNet {
            encoder,
            distance: Decoder::new(c, 1, self.guidance, device),
            semantic: self.semantic.then(|| Decoder::new(c, CLASSES, false, device)),
            camera_tensor: self.input() != CameraInput::None,
        }
    }
}

#[derive(Module, Debug)]
pub struct DistanceNet {
    encoder: Encoder,
    distance: Decoder,
    semantic: Option<Decoder>,
    /// Whether the camera channels reach the network (false: they are zeroed, whatever the data).
    camera_tensor: bool,
}

/// Everything one forward pass predicts.
pub struct Outputs {
    /// Metres, `[batch, 1, h, w]`.
    pub distance: Tensor<4>,
    /// Class logits, `[batch, CLASSES, h, w]`, when the network has a semantic decoder.
    pub semantic: Option<Tensor<4>>,
}

impl DistanceNet {
    pub fn uses_camera_tensor(&self) -> bool {
        self.camera_tensor
    }

    pub fn has_semantics(&self) -> bool {
        self.semantic.is_some()
    }

    /// `image`: `[batch, 3, h, w]`, normalised; returns distance in metres, `[batch, 1, h, w]`.
    pub fn forward(&self, image: Tensor<4>, ct: CameraTensors) -> Tensor<4> {
        self.forward_all(image, ct).distance
    }

    pub fn forward_all(&self, image: Tensor<4>, ct: CameraTensors) -> Outputs {
        let [_, _, h, w] = image.dims();
        let ct = if self.camera_tensor {
            ct
        } else {
            ct.map(|t| t.zeros_like())
        };
        let features = self.encoder.forward(image, &ct);
        let semantic = self.semantic.as_ref().map(|d| d.forward(&features, &ct, None));
        let distance = self
            .distance
            .forward(&features, &ct, semantic.as_ref().map(|s| &s.features));
        let sigma = sigmoid(distance.head.add_scalar(LOGIT_OFFSET));
        let sigma = upsample(sigma, h, w, InterpolateMode::Bilinear);
        Outputs {
            distance: sigma.mul_scalar(MAX_DISTANCE - MIN_DISTANCE).add_scalar(MIN_DISTANCE),
            semantic: semantic.map(|s| upsample(s.head, h, w, InterpolateMode::Bilinear)),
        }
    }
}
