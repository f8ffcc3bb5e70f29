//! The crates as a library: render an analytic scene through a calibration in-process, for a
//! researcher's own tests (see `examples/exact_ground_plane.rs` at the repository root).

use svdist_camera::Calibration;
use svdist_renderer::View;
use svdist_scenes::Scene;

pub use svdist_renderer::{Frame, RenderSettings, Renderer};

use crate::codec::{PoseJson, VehicleData};
use crate::error::Result;
use crate::plan::timestamp_us;

/// The ego vehicle's data at time `t` of a scene: timestamp, speed, pose, and its body's id.
/// Every generated scene puts ground and the car's own body in every camera, so an image without
/// a valid pixel is a driver failing mid-run (seen once from lavapipe under heavy load), never a
/// scene: refuse it rather than write it or train on it. `what` names the image.
pub fn refuse_blank(frame: &svdist_renderer::Frame, adapter: &str, what: impl std::fmt::Display) -> Result<()> {
    if frame.valid_count() > 0 {
        return Ok(());
    }
    Err(crate::error::DatasetError::Invalid(format!(
        "{adapter} rendered {what} as an image with no valid pixel, which no generated scene gives; \
         nothing of it was used: run the same command again to continue"
    )))
}

pub fn vehicle_at(scene: &Scene, t: f64) -> VehicleData {
    let trajectory = &scene.ego.trajectory;
    VehicleData {
        timestamp: timestamp_us(t),
        ego_speed: trajectory.speed_at(t) * 3.6,
        ego_pose: Some(PoseJson::from_pose(&trajectory.pose_at(t))),
        sequence: None,
        frame: None,
        ego_body_instance: scene.ego_body().map(|b| scene.instances[b].id),
    }
}

/// Renders what the camera of `calibration` (its extrinsic: camera → vehicle) sees from the
/// scene's ego vehicle at time `t`.
pub fn render_calibration(renderer: &mut Renderer, scene: &Scene, t: f64, calibration: &Calibration) -> Result<Frame> {
    let gpu = renderer.upload(scene)?;
    let camera_to_world = scene.ego.trajectory.pose_at(t) * calibration.extrinsic.pose();
    let view = View {
        lens: &calibration.camera,
        camera_to_world,
    };
    Ok(renderer.render_one(&gpu, scene, t, view)?)
}
