//! SVDistNet's training objective, composed from the pieces named after the paper's terms:
//!
//! L_tot = L_r(I_t, Î_{t'→t}) + β·L_s(D̂_t) + γ·L_dc(D̂_t, D̂_{t'})   ("Self-Supervised Distance and Pose Estimation")
//! (1/2σ1²)·L_tot + (1/2σ2²)·L_ce + log(1 + σ1) + log(1 + σ2)      ("Joint Optimization")
//!
//! with the per-pixel minimum over t − 1 and t + 1, the ego mask, auto-masking and the dynamic
//! object mask μ_t applied in a fraction ε of batches. The relative pose comes from the pose
//! network (its translation rescaled to the distance travelled, from ego speed and timestamps)
//! or from the ground-truth ego poses. `hybrid` adds the supervised loss on exact distance.

use burn::module::Module;
use burn::prelude::*;
use burn::tensor::activation::softmax;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::data::{Batch, Item, SourceBatch, source_batch};
use crate::dynamic_mask::mu_t;
use crate::error::TrainError;
use crate::losses::cross_entropy::cross_entropy;
use crate::losses::pyramid::blurred;
use crate::losses::{
    ReconstructionConfig, RobustLoss, RobustLossConfig, Source, UncertaintyWeighting, UncertaintyWeightingConfig,
    distance_consistency, edge_aware_smoothness, log_l1, reconstruction_loss, unit_range,
};
use crate::model::{DistanceNet, ModelConfig};
use crate::pose::{PoseNet, scale_translation};
use crate::projection::{LensTensor, back_project, rays};
use crate::view_synthesis::{synthesise, transform, warp_nearest};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// L1 on log distance against the exact ground truth.
    Supervised,
    /// The paper's objective: no distance labels.
    SelfSupervised,
    /// Both.
    Hybrid,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PoseSource {
    /// The ground-truth ego poses (metric by construction).
    Gt,
    /// The pose network, with the translation's length from ego speed × time.
    Net,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SelfSupervisedConfig {
    pub pose: PoseSource,
    /// τ of the reconstruction loss.
    pub tau: f64,
    /// Barron's α and c: α fixed, c fixed unless learned (see `losses::robust`).
    pub robust_alpha: f64,
    pub robust_scale: f64,
    /// Learn c from `robust_scale` with the negative log-likelihood's log c term, as the paper
    /// allows; the log then records c as `robust_scale`.
    #[serde(skip_serializing_if = "is_false")]
    pub learn_robust_scale: bool,
    pub auto_mask: bool,
    /// β, the weight of edge-aware smoothness.
    pub smoothness: f64,
    /// γ, the weight of L_dc; 0 switches it (and the source frames' distance pass) off.
    pub distance_consistency: f64,
    /// ε: the fraction of batches in which μ_t masks dynamic objects. μ_t comes from the
    /// predicted semantics, so it is off in a network without the semantic decoder.
    pub dynamic_mask_fraction: f64,
    /// The dynamic classes S_DC (WoodScape ids: person, rider, vehicles, bicycle, motorcycle).
    pub dynamic_classes: Vec<u8>,
    /// The pose network's base width.
    pub pose_base_channels: usize,
    /// The weight of the supervised term in `hybrid` mode.
    pub supervised_weight: f64,
    /// Levels of the photometric image pyramid ([`crate::losses::pyramid`]): L_r is the mean of
    /// the reconstruction loss at each level; 1 is the image alone. A run config written before
    /// the key existed means 1 ([`legacy_run_config`]).
    pub pyramid: usize,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Most pyramid levels (0 to 3): level 3 blurs with a 15-pixel box, about what a 64-pixel-wide
/// network input still holds (its reflection padding needs more than 7 pixels a side).
pub const MAX_PYRAMID: usize = 4;

impl Default for SelfSupervisedConfig {
    fn default() -> Self {
        SelfSupervisedConfig {
            pose: PoseSource::Net,
            tau: 0.85,
            robust_alpha: 1.0,
            // c = 0.01 with three pyramid levels: the pair that learns on the default scenes'
            // textures on every seed measured, where c = 0.1 on the image alone does not and
            // c = 0.03 does on some seeds only (docs/RESULTS.md, issue 18).
            robust_scale: 0.01,
            learn_robust_scale: false,
            auto_mask: true,
            smoothness: 1e-3,
            distance_consistency: 0.0,
            dynamic_mask_fraction: 0.5,
            dynamic_classes: crate::dynamic_mask::S_DC.to_vec(),
            pose_base_channels: 16,
            supervised_weight: 1.0,
            pyramid: 3,
        }
    }
}

/// Fills a stored run config's `self_supervised` keys that were added after it was written with
/// the values they had then, so that a resumed run keeps its objective; false if none was missing.
pub fn legacy_run_config(self_supervised: &mut serde_json::Map<String, serde_json::Value>) -> bool {
    if self_supervised.contains_key("pyramid") {
        return false;
    }
    self_supervised.insert("pyramid".into(), 1.into());
    true
}

impl SelfSupervisedConfig {
    /// Refuses values the objective cannot use, naming the key.
    pub fn check(&self) -> Result<(), String> {
        for (key, v) in [("tau", self.tau), ("dynamic_mask_fraction", self.dynamic_mask_fraction)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("`self_supervised.{key}` = {v}: must lie within [0, 1]"));
            }
        }
        if !(self.robust_scale.is_finite() && self.robust_scale > 0.0) {
            return Err(format!(
                "`self_supervised.robust_scale` = {}: must be a positive number",
                self.robust_scale
            ));
        }
        if self.robust_alpha.is_nan() {
            return Err(format!(
                "`self_supervised.robust_alpha` = {}: must be a number (±∞ allowed)",
                self.robust_alpha
            ));
        }
        for (key, w) in [
            ("smoothness", self.smoothness),
            ("distance_consistency", self.distance_consistency),
            ("supervised_weight", self.supervised_weight),
        ] {
            if !(w.is_finite() && w >= 0.0) {
                return Err(format!("`self_supervised.{key}` = {w}: must be a number ≥ 0"));
            }
        }
        if !(1..=MAX_PYRAMID).contains(&self.pyramid) {
            return Err(format!(
                "`self_supervised.pyramid` = {}: must be between 1 and {MAX_PYRAMID}",
                self.pyramid
            ));
        }
        if self.pose_base_channels == 0 || self.pose_base_channels > crate::model::MAX_BASE_CHANNELS {
            return Err(format!(
                "`self_supervised.pose_base_channels` = {}: must be between 1 and {}",
                self.pose_base_channels,
                crate::model::MAX_BASE_CHANNELS
            ));
        }
        Ok(())
    }
}

/// Everything the optimiser updates.
#[derive(Module, Debug)]
pub struct Trainable {
    pub net: DistanceNet,
    pub pose: Option<PoseNet>,
    pub weighting: Option<UncertaintyWeighting>,
    pub robust: RobustLoss,
}

impl Trainable {
    pub fn new(model: &ModelConfig, mode: Mode, ss: &SelfSupervisedConfig, device: &Device) -> Trainable {
        let photometric = mode != Mode::Supervised;
        Trainable {
            net: model.init(device),
            pose: (photometric && ss.pose == PoseSource::Net).then(|| {
                PoseNet::new(
                    ss.pose_base_channels,
                    model.input() != crate::model::CameraInput::None,
                    device,
                )
            }),
            weighting: model.semantic.then(|| UncertaintyWeightingConfig::new().init(device)),
            robust: RobustLossConfig::new()
                .with_alpha(ss.robust_alpha)
                .with_scale(ss.robust_scale)
                .with_learn_scale(ss.learn_robust_scale)
                .init(device),
        }
    }
}

/// The scalar to minimise and what the log records.
pub struct StepLoss {
    pub total: Tensor<1>,
    pub parts: Vec<(&'static str, Tensor<1>)>,
}

/// Whether μ_t applies at this step: a seeded draw, so that a resumed run draws the same.
fn dynamic_mask_on(seed: u64, step: usize, fraction: f64) -> bool {
    if fraction <= 0.0 {
        return false;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_d1a5);
    rng.set_stream(step as u64);
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 <= fraction
}

/// The class map argmax of the logits, as floats `[n, 1, h, w]`.
fn labels_of(logits: Tensor<4>) -> Tensor<4> {
    softmax(logits, 1).argmax(1).float()
}

pub struct StepContext<'a> {
    pub mode: Mode,
    pub ss: &'a SelfSupervisedConfig,
    pub seed: u64,
    pub step: usize,
}

/// The loss of one batch.
pub fn step_loss(
    trainable: &Trainable,
    items: &[&Item],
    batch: Batch,
    cx: &StepContext,
    device: &Device,
) -> Result<StepLoss, TrainError> {
    let out = trainable.net.forward_all(batch.image.clone(), batch.ct.clone());
    let mut parts = Vec::new();
    let mut l_tot: Option<Tensor<1>> = None;
    let add = |l: &mut Option<Tensor<1>>, x: Tensor<1>| *l = Some(l.take().map_or(x.clone(), |y| y + x));

    if cx.mode != Mode::Supervised {
        let photometric = photometric_terms(
            trainable,
            items,
            &batch,
            out.distance.clone(),
            out.semantic.clone(),
            cx,
            device,
        )?;
        for (name, value, weight) in photometric {
            parts.push((name, value.clone()));
            if weight > 0.0 {
                add(&mut l_tot, value.mul_scalar(weight));
            }
        }
        if let Some(c) = trainable.robust.learned_scale() {
            parts.push(("robust_scale", c));
        }
    }
    if cx.mode != Mode::SelfSupervised {
        let sup = log_l1(out.distance.clone(), batch.distance.clone(), batch.valid.clone());
        parts.push(("supervised", sup.clone()));
        let w = if cx.mode == Mode::Hybrid {
            cx.ss.supervised_weight
        } else {
            1.0
        };
        add(&mut l_tot, sup.mul_scalar(w));
    }
    let l_tot = l_tot.ok_or_else(|| TrainError::Config("no loss term is switched on".into()))?;
    let total = match (&trainable.weighting, out.semantic) {
        (Some(weighting), Some(logits)) => {
            let labels: Vec<u8> = items
                .iter()
                .map(|it| {
                    it.semantics.clone().ok_or_else(|| {
                        TrainError::Data(format!("{}: no semantic labels for the semantic decoder", it.name))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?
                .concat();
            let l_ce = cross_entropy(logits, &labels);
            parts.push(("cross_entropy", l_ce.clone()));
            parts.push(("sigma_1", weighting.sigma_1()));
            parts.push(("sigma_2", weighting.sigma_2()));
            weighting.forward(l_tot, l_ce)
        }
        _ => l_tot,
    };
    Ok(StepLoss { total, parts })
}

/// T_{t→t'} for one source slot.
fn relative_pose(
    trainable: &Trainable,
    batch: &Batch,
    source: &SourceBatch,
    pose: PoseSource,
) -> Result<(Tensor<3>, Tensor<2>), TrainError> {
    match (pose, &trainable.pose) {
        (PoseSource::Gt, _) => source.ground_truth.clone().ok_or_else(|| {
            TrainError::Data(
                "--pose gt needs the ground-truth ego poses, and this dataset has none (use --pose net)".into(),
            )
        }),
        (PoseSource::Net, Some(net)) => {
            let p = net.forward(batch.image.clone(), source.image.clone(), &batch.ct);
            Ok((p.rotation, scale_translation(p.translation, source.travelled.clone())))
        }
        (PoseSource::Net, None) => Err(TrainError::Config("--pose net without a pose network".into())),
    }
}

/// L_r, L_s and L_dc with their weights.
fn photometric_terms(
    trainable: &Trainable,
    items: &[&Item],
    batch: &Batch,
    distance: Tensor<4>,
    logits: Option<Tensor<4>>,
    cx: &StepContext,
    device: &Device,
) -> Result<Vec<(&'static str, Tensor<1>, f64)>, TrainError> {
    let ss = cx.ss;
    let lenses: Vec<LensTensor> = items.iter().map(|it| LensTensor::new(&it.lens)).collect();
    let (ray, ray_valid): (Vec<_>, Vec<_>) = items.iter().map(|it| rays(&it.lens, device)).unzip();
    let (ray, ray_valid) = (Tensor::cat(ray, 0), Tensor::cat(ray_valid, 0));
    let target = unit_range(batch.image.clone());
    let ego = crate::ego_mask::tensor(items, device);
    let sources: Vec<SourceBatch> = [false, true]
        .into_iter()
        .filter_map(|next| source_batch(items, next, device))
        .collect();
    if sources.is_empty() {
        return Err(TrainError::Data(format!(
            "{}: self-supervised training needs t − 1 or t + 1 of every image, and this batch has neither",
            items[0].name
        )));
    }
    let dynamic = logits.filter(|_| dynamic_mask_on(cx.seed, cx.step, ss.dynamic_mask_fraction));
    let m_t = dynamic.map(|l| labels_of(l.detach()));
    let levels = ss.pyramid;
    let mut rec_sources: Vec<Vec<Source>> = (0..levels).map(|_| Vec::new()).collect();
    let mut consistency = Vec::new();
    for source in &sources {
        let (rotation, translation) = relative_pose(trainable, batch, source, ss.pose)?;
        // Every pyramid level of the source is warped by one call, stacked along channels: the
        // grid's share of the bilinear sampling (weights, indices, their backward) is paid once.
        let unwarped = unit_range(source.image.clone());
        let channels = unwarped.dims()[1];
        let bands: Vec<Tensor<4>> = (0..levels).map(|l| blurred(unwarped.clone(), l)).collect();
        let synth = synthesise(
            Tensor::cat(bands.clone(), 1),
            &lenses,
            ray.clone(),
            ray_valid.clone(),
            distance.clone(),
            rotation.clone(),
            translation.clone(),
        )?;
        // The own car covers the same pixels in every frame: a target pixel counts only if it is
        // not the body and does not sample the body in the source either.
        let ego_in_source = warp_nearest(ego.clone(), synth.grid.clone());
        let mut valid = synth.valid.clone() * ego.clone() * ego_in_source * source.present.clone();
        let needs_source_pass = m_t.is_some() || ss.distance_consistency > 0.0;
        if needs_source_pass {
            // The source frame through the same network, as a fixed reference (no gradient).
            let src = trainable.net.forward_all(source.image.clone(), batch.ct.clone());
            if let (Some(m_t), Some(src_logits)) = (&m_t, src.semantic) {
                let m_warped = warp_nearest(labels_of(src_logits.detach()), synth.grid.clone());
                valid = valid * mu_t(m_t.clone(), m_warped, &ss.dynamic_classes);
            }
            if ss.distance_consistency > 0.0 {
                let moved = transform(back_project(ray.clone(), distance.clone()), rotation, translation);
                let norm = moved.square().sum_dim(1).sqrt();
                consistency.push(distance_consistency(
                    norm,
                    src.distance.detach(),
                    synth.grid.clone(),
                    valid.clone(),
                ));
            }
        }
        for ((level, sources), band) in rec_sources.iter_mut().enumerate().zip(bands) {
            sources.push(Source {
                warped: synth.image.clone().narrow(1, level * channels, channels),
                unwarped: band,
                valid: valid.clone(),
            });
        }
    }
    let config = ReconstructionConfig::new()
        .with_tau(ss.tau)
        .with_auto_mask(ss.auto_mask);
    let per_level: Vec<Tensor<1>> = rec_sources
        .iter()
        .enumerate()
        .map(|(level, sources)| {
            reconstruction_loss(&config, &trainable.robust, blurred(target.clone(), level), sources).loss
        })
        .collect();
    let photometric = Tensor::cat(per_level, 0).mean();
    let mut terms = vec![
        ("photometric", photometric, 1.0),
        ("smoothness", edge_aware_smoothness(distance, target), ss.smoothness),
    ];
    if !consistency.is_empty() {
        let n = consistency.len() as f64;
        let l_dc = consistency
            .into_iter()
            .reduce(|a, b| a + b)
            .expect("not empty")
            .div_scalar(n);
        terms.push(("distance_consistency", l_dc, ss.distance_consistency));
    }
    Ok(terms)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pyramid_is_bounded_and_a_legacy_config_keeps_its_single_level() {
        for (n, ok) in [(0, false), (1, true), (4, true), (5, false)] {
            let c = SelfSupervisedConfig {
                pyramid: n,
                ..Default::default()
            };
            assert_eq!(c.check().is_ok(), ok, "pyramid {n}: {:?}", c.check());
        }
        let text = serde_json::to_string(&SelfSupervisedConfig::default()).unwrap();
        assert!(text.contains(r#""pyramid":3"#), "{text}");
        assert!(!text.contains("learn_robust_scale"), "{text}");
        // A user's partial config gets today's default; a stored run config without the key
        // was written when the only level was the image.
        let partial: SelfSupervisedConfig = serde_json::from_str(r#"{"tau": 0.8}"#).unwrap();
        assert_eq!(partial.pyramid, 3);
        let mut stored = serde_json::json!({"tau": 0.8});
        assert!(legacy_run_config(stored.as_object_mut().unwrap()));
        let old: SelfSupervisedConfig = serde_json::from_value(stored).unwrap();
        assert_eq!((old.pyramid, old.tau), (1, 0.8));
        let mut explicit = serde_json::json!({"pyramid": 2});
        assert!(!legacy_run_config(explicit.as_object_mut().unwrap()));
        assert_eq!(
            serde_json::from_value::<SelfSupervisedConfig>(explicit)
                .unwrap()
                .pyramid,
            2
        );
    }

    #[test]
    fn the_dynamic_mask_is_drawn_in_about_its_fraction_of_steps() {
        let on = (0..2000).filter(|&s| dynamic_mask_on(7, s, 0.3)).count();
        assert!((500..700).contains(&on), "{on} of 2000");
        assert!(!(0..100).any(|s| dynamic_mask_on(7, s, 0.0)));
        assert!((0..100).all(|s| dynamic_mask_on(7, s, 1.0)));
        assert_eq!(dynamic_mask_on(7, 42, 0.5), dynamic_mask_on(7, 42, 0.5));
    }
}
