//! The exact-ground-truth cases (`exact_cases/mod.rs`) on the adapter `Renderer::new` picks.

#[macro_use]
mod exact_cases;

macro_rules! on_the_default_adapter {
    ($($case:ident),* $(,)?) => {
        $(
            #[test]
            fn $case() {
                exact_cases::$case(None);
            }
        )*
    };
}

every_case!(on_the_default_adapter);

/// A scene handed over by a library user with a texture whose bytes do not match its size is an
/// error that names the texture, not a panic (the mip chains read every texel).
#[test]
fn a_texture_of_the_wrong_size_is_refused_on_upload() {
    use svdist_renderer::{RenderSettings, Renderer};
    use svdist_scenes::{Mesh, Motion, Scene, SemanticClass, Texture};
    let mut scene = Scene::empty();
    scene.add_object(
        Mesh::plane(2.0, 2.0),
        Texture::solid([9, 9, 9, 255]),
        [1.0; 4],
        SemanticClass::Road,
        Motion::Static(svdist_camera::Pose::IDENTITY),
        "plane",
    );
    scene.textures[0] = Texture {
        width: 8,
        height: 8,
        rgba8: vec![0; 12],
    };
    let r = Renderer::new(RenderSettings::default()).unwrap();
    let e = r.upload(&scene).err().expect("refused").to_string();
    assert!(e.contains("texture 0") && e.contains("8×8"), "{e}");
}
