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
use svdist_scenes::SemanticClass;

use crate::decoder::{Decoder, upsample};
use crate::encoder::{Encoder, ResnetEncoder};
use crate::san::SanConfig;

/// The camera input, re-exported: the network's [`DistanceNet::forward`] takes it.
pub use crate::camera_input::{CT_CHANNELS, CameraInput, CameraTensors};
/// The network's input must be divisible by this (five stride-2 stages).
pub const SIZE_MULTIPLE: u32 = 32;
/// D = m·σ + n, bounded to [MIN_DISTANCE, MAX_DISTANCE] metres (the paper's implementation details).
pub const MIN_DISTANCE: f32 = 0.1;
pub const MAX_DISTANCE: f32 = 100.0;
/// Bounds on a model config: far beyond any sensible network (ResNet-18 is base 64, blocks 2).
pub const MAX_BASE_CHANNELS: usize = 1024;
pub const MAX_BLOCKS: usize = 64;
pub const MAX_SAN_KERNEL: usize = 31;
/// WoodScape's semantic classes ([`SemanticClass`]; docs/DESIGN.md: 0 void … 9 traffic_sign).
pub const CLASSES: usize = SemanticClass::ALL.len();
/// A fixed offset on the output logit, so that an untrained network starts near 5 m (σ ≈ 0.047)
/// rather than at the range's middle, 50 m, which no surround-view scene is.
pub const LOGIT_OFFSET: f64 = -3.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EncoderKind {
    /// ResNet-style (ResNet-18 at base 64, blocks [2, 2, 2, 2]).
    Resnet,
    /// SAN's patchwise self-attention (the paper's encoder).
    San,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "ModelConfigFile")]
pub struct ModelConfig {
    pub encoder: EncoderKind,
    /// Channels of the stem and first stage; later stages double it (ResNet-18: 64).
    pub base_channels: usize,
    /// Blocks per encoder stage (ResNet-18: [2, 2, 2, 2]).
    pub blocks: [usize; 4],
    /// What the camera channels carry: C_t, per-pixel rays, or zeros.
    pub camera_input: CameraInput,
    /// A semantic decoder (WoodScape's ten classes), trained jointly.
    pub semantic: bool,
    /// Guide the distance decoder by the semantic features (pixel-adaptive convolutions);
    /// needs `semantic`.
    pub guidance: bool,
    /// SAN's footprint k (the paper's SAN10: 7) and share planes (8).
    pub san_kernel: usize,
    pub san_share: usize,
}

/// A model config as read: every key optional, and `camera_tensor`, the name `camera_input` had
/// before it had variants, still understood (`false` is `none`), so that older run configs load
/// as what they trained and are written back in today's form.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct ModelConfigFile {
    encoder: EncoderKind,
    base_channels: usize,
    blocks: [usize; 4],
    camera_input: Option<CameraInput>,
    camera_tensor: Option<bool>,
    semantic: bool,
    guidance: bool,
    san_kernel: usize,
    san_share: usize,
}

impl Default for ModelConfigFile {
    fn default() -> Self {
        let d = ModelConfig::default();
        ModelConfigFile {
            encoder: d.encoder,
            base_channels: d.base_channels,
            blocks: d.blocks,
            camera_input: None,
            camera_tensor: None,
            semantic: d.semantic,
            guidance: d.guidance,
            san_kernel: d.san_kernel,
            san_share: d.san_share,
        }
    }
}

impl From<ModelConfigFile> for ModelConfig {
    fn from(f: ModelConfigFile) -> Self {
        let camera_input = match (f.camera_input, f.camera_tensor) {
            (Some(input), _) => input,
            (None, Some(false)) => CameraInput::None,
            (None, _) => CameraInput::Ct,
        };
        ModelConfig {
            encoder: f.encoder,
            base_channels: f.base_channels,
            blocks: f.blocks,
            camera_input,
            semantic: f.semantic,
            guidance: f.guidance,
            san_kernel: f.san_kernel,
            san_share: f.san_share,
        }
    }
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            encoder: EncoderKind::Resnet,
            base_channels: 16,
            blocks: [1, 1, 1, 1],
            camera_input: CameraInput::Ct,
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
        ModelConfig { camera_input, ..self }
    }
    pub fn input(&self) -> CameraInput {
        self.camera_input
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
    /// Refuses a model that cannot be built, or one absurdly large, naming the key.
    pub fn check(&self) -> Result<(), String> {
        if self.base_channels == 0 || self.base_channels > MAX_BASE_CHANNELS {
            return Err(format!(
                "`model.base_channels` = {}: must be between 1 and {MAX_BASE_CHANNELS}",
                self.base_channels
            ));
        }
        if let Some(b) = self.blocks.iter().find(|b| **b == 0 || **b > MAX_BLOCKS) {
            return Err(format!(
                "`model.blocks` = {:?}: every entry must be between 1 and {MAX_BLOCKS} (got {b})",
                self.blocks
            ));
        }
        if self.guidance && !self.semantic {
            return Err(
                "`model.guidance` = true needs `model.semantic` = true (the guide is the semantic decoder)".into(),
            );
        }
        if self.encoder == EncoderKind::San {
            if self.san_kernel.is_multiple_of(2) || self.san_kernel > MAX_SAN_KERNEL {
                return Err(format!(
                    "`model.san_kernel` = {}: must be odd and at most {MAX_SAN_KERNEL}",
                    self.san_kernel
                ));
            }
            if self.san_share == 0 || !self.base_channels.is_multiple_of(self.san_share) {
                return Err(format!(
                    "`model.san_share` = {}: must divide `model.base_channels` ({})",
                    self.san_share, self.base_channels
                ));
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn older_configs_load_as_what_they_trained_and_are_written_in_todays_form() {
        let old: ModelConfig = serde_json::from_str(r#"{"base_channels": 8, "camera_tensor": false}"#).unwrap();
        assert_eq!(old.camera_input, CameraInput::None);
        assert_eq!(old.base_channels, 8);
        let written = serde_json::to_string(&old).unwrap();
        assert!(
            written.contains(r#""camera_input":"none""#) && !written.contains("camera_tensor"),
            "{written}"
        );
        let again: ModelConfig = serde_json::from_str(&written).unwrap();
        assert_eq!(again, old);
        let on: ModelConfig = serde_json::from_str(r#"{"camera_tensor": true}"#).unwrap();
        assert_eq!(on.camera_input, CameraInput::Ct);
        let rays: ModelConfig = serde_json::from_str(r#"{"camera_input": "rays"}"#).unwrap();
        assert_eq!(rays.camera_input, CameraInput::Rays);
        assert!(
            serde_json::from_str::<ModelConfig>(r#"{"camera": "rays"}"#).is_err(),
            "unknown keys are refused"
        );
    }
}
