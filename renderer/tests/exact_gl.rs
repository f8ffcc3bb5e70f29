//! The exact-ground-truth cases (`exact_cases/mod.rs`) on an OpenGL adapter, which users without
//! a Vulkan driver get (Mesa's llvmpipe here; `.ci/run` installs it). Where the machine has no
//! OpenGL adapter at all, each case says so and passes: there is nothing to check.

use svdist_renderer::{Backends, RenderError, Renderer};

mod exact_cases;

fn have_gl() -> bool {
    match Renderer::on(Backends::GL, Default::default()) {
        Ok(_) => true,
        Err(RenderError::NoAdapter(e)) => {
            eprintln!("no OpenGL adapter on this machine ({e}); the GL cases are skipped");
            false
        }
        Err(e) => panic!("an OpenGL adapter exists and fails: {e}"),
    }
}

macro_rules! on_opengl {
    ($($case:ident),* $(,)?) => {
        $(
            #[test]
            fn $case() {
                if have_gl() {
                    exact_cases::$case(Some(Backends::GL));
                }
            }
        )*
    };
}

on_opengl!(
    inside_a_polyhedron_every_pixel_matches_the_cpu_ray_cast,
    ground_plane_is_seen_at_h_over_cos_for_every_model_and_pitch,
    boxes_have_the_class_and_instance_of_a_cpu_ray_cast,
    unshaded_texture_shows_its_value_at_the_exact_hit_uv,
    anti_aliasing_blends_only_across_edges,
    sub_texel_poles_and_lane_marks_are_not_missed,
);
