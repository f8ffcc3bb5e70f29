//! Helpers shared by the scenes integration tests.

use svdist_scenes::{Mesh, Motion, Scene, SceneError, SemanticClass, Texture};

/// The message of the error that `r` must be.
pub fn err<T: std::fmt::Debug>(r: Result<T, SceneError>) -> String {
    r.expect_err("expected an error").to_string()
}

/// A scene of one unit box named `box` (a vehicle, checker-textured) that moves by `motion`.
pub fn one_box(motion: Motion) -> Scene {
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::cuboid(glam::Vec3::ONE),
        Texture::checker(8, 2, [255; 4], [0, 0, 0, 255]),
        [1.0; 4],
        SemanticClass::Vehicles,
        motion,
        "box",
    );
    scene
}
