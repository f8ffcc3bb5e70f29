//! What the generator writes where no pixel is involved, derived from a manifest alone: the
//! vehicle data of every frame. `svdist inspect` compares the files on disk with these bytes,
//! and `svdist generate` (through the same [`crate::validate::ImageChecker`]) does not count a
//! frame complete whose vehicle data differ, so that an edited file is reported and rewritten.
//!
//! No rendering: a sequence's scene is generated (CPU only) from the scene config and seed the
//! manifest records, and only its ego trajectory and the ego body's instance id are kept.

use svdist_scenes::{Scene, SceneConfig, Trajectory};

use crate::codec::{self, PoseJson, VehicleData};
use crate::manifest::{Manifest, SequenceEntry};
use crate::plan::{scene_kind_name, timestamp_us};

/// The ego vehicle of one sequence's scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceEgo {
    pub trajectory: Trajectory,
    /// The ego body's id in the instance maps, where the scene has a body.
    pub body_instance: Option<u16>,
}

impl SequenceEgo {
    pub fn of_scene(scene: &Scene) -> SequenceEgo {
        SequenceEgo {
            trajectory: scene.ego.trajectory.clone(),
            body_instance: scene.ego_body().map(|b| scene.instances[b].id),
        }
    }

    /// Generates the scene of sequence `seq` of `manifest` (its recorded scene config and seed)
    /// and keeps its ego. The error names the manifest field.
    pub fn of_sequence(manifest: &Manifest, seq: &SequenceEntry) -> Result<SequenceEgo, String> {
        let name = scene_kind_name(seq.scene);
        let field = format!("field `scene_configs.{name}`");
        let value = manifest
            .scene_configs
            .get(name)
            .ok_or_else(|| format!("{field}: missing (sequence {} is a {name} scene)", seq.index))?;
        let config: SceneConfig = serde_json::from_value(value.clone()).map_err(|e| format!("{field}: {e}"))?;
        if config.kind != seq.scene {
            return Err(format!(
                "{field}: describes a scene of another kind ({:?})",
                config.kind
            ));
        }
        let scene = svdist_scenes::generate(&config, seq.scene_seed)
            .map_err(|e| format!("{field}: cannot rebuild the scene of sequence {}: {e}", seq.index))?;
        Ok(SequenceEgo::of_scene(&scene))
    }

    /// The ego at scene time `t`, as `render::vehicle_at` gives it (no sequence, no frame).
    pub fn at(&self, t: f64) -> VehicleData {
        VehicleData {
            timestamp: timestamp_us(t),
            ego_speed: self.trajectory.speed_at(t) * 3.6,
            ego_pose: Some(PoseJson::from_pose(&self.trajectory.pose_at(t))),
            sequence: None,
            frame: None,
            ego_body_instance: self.body_instance,
        }
    }

    /// The vehicle data file that `svdist generate` writes for frame `frame` of sequence
    /// `sequence` at scene time `t` (the frame's time, or its previous image's).
    pub fn vehicle_data(&self, sequence: usize, frame: u64, t: f64) -> VehicleData {
        VehicleData {
            sequence: Some(sequence),
            frame: Some(frame),
            ..self.at(t)
        }
    }

    /// Its bytes.
    pub fn vehicle_file(&self, sequence: usize, frame: u64, t: f64) -> Vec<u8> {
        codec::to_json_pretty(&self.vehicle_data(sequence, frame, t))
    }
}

/// The first field in which two vehicle data differ, with both values, for a message.
pub fn first_difference(got: &VehicleData, want: &VehicleData) -> Option<(&'static str, String, String)> {
    let s = |v: &dyn std::fmt::Debug| format!("{v:?}");
    if got.timestamp != want.timestamp {
        return Some(("timestamp", s(&got.timestamp), s(&want.timestamp)));
    }
    if got.ego_speed.to_bits() != want.ego_speed.to_bits() {
        return Some(("ego_speed", s(&got.ego_speed), s(&want.ego_speed)));
    }
    let pose = |p: &Option<PoseJson>| match p {
        None => "none".to_owned(),
        Some(p) => format!("quaternion {:?}, translation {:?}", p.quaternion, p.translation),
    };
    let bits = |p: &Option<PoseJson>| p.map(|p| (p.quaternion.map(f64::to_bits), p.translation.map(f64::to_bits)));
    if bits(&got.ego_pose) != bits(&want.ego_pose) {
        return Some(("ego_pose", pose(&got.ego_pose), pose(&want.ego_pose)));
    }
    if got.sequence != want.sequence {
        return Some(("sequence", s(&got.sequence), s(&want.sequence)));
    }
    if got.frame != want.frame {
        return Some(("frame", s(&got.frame), s(&want.frame)));
    }
    if got.ego_body_instance != want.ego_body_instance {
        return Some((
            "ego_body_instance",
            s(&got.ego_body_instance),
            s(&want.ego_body_instance),
        ));
    }
    None
}
