//! What `train` and `experiment` share: the flags that choose the training objective and the
//! network's encoder.

use svdist_trainer::model::EncoderKind;
use svdist_trainer::self_supervised::{Mode, PoseSource};
use svdist_trainer::training::TrainConfig;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    Supervised,
    SelfSupervised,
    Hybrid,
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Mode {
        match m {
            ModeArg::Supervised => Mode::Supervised,
            ModeArg::SelfSupervised => Mode::SelfSupervised,
            ModeArg::Hybrid => Mode::Hybrid,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PoseArg {
    /// The ground-truth ego poses.
    Gt,
    /// The pose network, metric through the ego speed.
    Net,
}

impl From<PoseArg> for PoseSource {
    fn from(p: PoseArg) -> PoseSource {
        match p {
            PoseArg::Gt => PoseSource::Gt,
            PoseArg::Net => PoseSource::Net,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EncoderArg {
    Resnet,
    San,
}

impl From<EncoderArg> for EncoderKind {
    fn from(e: EncoderArg) -> EncoderKind {
        match e {
            EncoderArg::Resnet => EncoderKind::Resnet,
            EncoderArg::San => EncoderKind::San,
        }
    }
}

/// The training flags `train` and `experiment` share.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ObjectiveArgs {
    /// What the distance network learns from.
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Where the relative pose of self-supervised training comes from.
    #[arg(long, value_enum)]
    pub pose: Option<PoseArg>,
    /// The multi-task network: a semantic decoder (WoodScape's ten classes) that guides the distance
    /// decoder through pixel-adaptive convolutions, with Kendall's weighting and μ_t.
    #[arg(long)]
    pub semantic: bool,
    #[arg(long, value_enum)]
    pub encoder: Option<EncoderArg>,
    /// Self-supervised: levels of the photometric image pyramid (default 3; 1: the image alone;
    /// each level compares the images again after a box blur of doubling width).
    #[arg(long)]
    pub pyramid: Option<usize>,
    /// Self-supervised: the robust loss's scale c (default 0.01; 0.1 before issue 18).
    #[arg(long)]
    pub robust_scale: Option<f64>,
}

impl ObjectiveArgs {
    pub fn apply(&self, config: &mut TrainConfig) {
        if let Some(m) = self.mode {
            config.mode = m.into();
        }
        if let Some(p) = self.pose {
            config.self_supervised.pose = p.into();
        }
        if self.semantic {
            config.model.semantic = true;
            config.model.guidance = true;
        }
        if let Some(e) = self.encoder {
            config.model.encoder = e.into();
        }
        if let Some(n) = self.pyramid {
            config.self_supervised.pyramid = n;
        }
        if let Some(c) = self.robust_scale {
            config.self_supervised.robust_scale = c;
        }
    }
}
