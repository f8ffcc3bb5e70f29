//! The crates as a library: render an analytic scene through a calibration in-process, for a
//! researcher's own tests (see `examples/exact_ground_plane.rs` at the repository root).

use svdist_camera::Calibration;
use svdist_renderer::View;
use svdist_scenes::Scene;

pub use svdist_renderer::{Frame, RenderSettings, Renderer};

use crate::error::Result;

/// Renders what the camera of `calibration` (its extrinsic: camera → vehicle) sees from the
/// scene's ego vehicle at time `t`.
pub fn render_calibration(renderer: &mut Renderer, scene: &Scene, t: f64, calibration: &Calibration) -> Result<Frame> {
    let gpu = renderer.upload(scene)?;
    let camera_to_world = scene.ego.trajectory.pose_at(t) * calibration.extrinsic.pose();
    let mut frames = renderer.render(
        &gpu,
        scene,
        t,
        &[View {
            camera: &calibration.camera,
            camera_to_world,
        }],
    )?;
    Ok(frames.remove(0))
}
