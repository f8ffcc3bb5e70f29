//! Every adapter renders right or is refused, chosen as a user chooses it (`WGPU_BACKEND=gl`).
//! Mesa's llvmpipe through OpenGL once drew nothing, and svdist wrote datasets of sky with exit
//! code 0. (Its own test binary: the environment variable would leak into other tests.)

use glam::{DVec2, DVec3};
use svdist_camera::{Camera, Pose, RadialPoly};
use svdist_renderer::{RenderError, Renderer, View};
use svdist_scenes::{Mesh, Motion, Scene, SemanticClass, Texture};

#[test]
fn an_opengl_adapter_renders_the_exact_answer_or_is_refused() {
    // SAFETY: this test binary has a single test, so no other thread reads the environment.
    unsafe { std::env::set_var("WGPU_BACKEND", "gl") };
    let mut renderer = match Renderer::new(Default::default()) {
        Err(RenderError::NoWorkingAdapter(list)) => {
            eprintln!("refused: {list}");
            let msg = RenderError::NoWorkingAdapter(list.clone()).to_string();
            assert!(list.contains("Gl"), "the refusal names the backend: {msg}");
            assert!(
                msg.contains("mesa-vulkan-drivers"),
                "the refusal says what to install: {msg}"
            );
            return;
        }
        // No GL driver at all on this machine: nothing to refuse.
        Err(RenderError::NoAdapter(e)) => {
            eprintln!("no OpenGL adapter here: {e}");
            return;
        }
        Err(e) => panic!("an unexpected error: {e}"),
        Ok(r) => r,
    };
    // Accepted: then it must render a ground plane at h / cos exactly, like every adapter.
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::plane(400.0, 400.0),
        Texture::solid([90, 90, 90, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(Pose::IDENTITY),
        "ground",
    );
    let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(160, 121)
        .unwrap();
    let height = 1.5;
    // Looking straight down from 1.5 m: optical axis −z.
    let pose = Pose::new(
        glam::DQuat::from_rotation_x(std::f64::consts::PI),
        DVec3::new(0.0, 0.0, height),
    );
    let gpu_scene = renderer.upload(&scene).unwrap();
    let view = View {
        lens: &camera,
        camera_to_world: pose,
    };
    let frame = renderer.render_one(&gpu_scene, &scene, 0.0, view).unwrap();
    let mut checked = 0;
    for v in 0..frame.height {
        for u in 0..frame.width {
            let Some(ray) = camera.unproject(DVec2::new(u as f64, v as f64)) else {
                continue;
            };
            let d = pose.transform_vector(ray);
            if d.z > -0.2 {
                continue;
            }
            let i = frame.index(u, v);
            let exact = height / -d.z;
            assert!(
                frame.valid[i],
                "{}: pixel ({u}, {v}) misses the ground",
                renderer.adapter()
            );
            assert!((frame.distance[i] as f64 - exact).abs() <= 1e-4 * exact);
            checked += 1;
        }
    }
    assert!(checked > 1000, "only {checked} pixels checked");
}
