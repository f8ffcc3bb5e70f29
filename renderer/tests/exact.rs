//! The exact-ground-truth cases (`exact_cases/mod.rs`) on the adapter `Renderer::new` picks.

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

on_the_default_adapter!(
    inside_a_polyhedron_every_pixel_matches_the_cpu_ray_cast,
    ground_plane_is_seen_at_h_over_cos_for_every_model_and_pitch,
    boxes_have_the_class_and_instance_of_a_cpu_ray_cast,
    unshaded_texture_shows_its_value_at_the_exact_hit_uv,
    anti_aliasing_blends_only_across_edges,
    sub_texel_poles_and_lane_marks_are_not_missed,
);
