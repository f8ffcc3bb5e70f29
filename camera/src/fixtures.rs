//! Test fixtures for this and the dependent crates (feature `test-fixtures`): a lens of every
//! camera model, and the input mutations of the fuzz tests ([`fuzz`]).

use crate::camera::{Camera, Intrinsics};
use crate::model::CameraModel;
use crate::models::*;

pub mod fuzz;

/// The size the reference lenses of [`every_model`] are given for (but WoodScape's front lens,
/// which comes at its published 1280×966).
pub const REFERENCE_SIZE: (u32, u32) = (1280, 960);

/// One realistic lens of every model, for a `width`×`height` image: WoodScape's published front
/// lens for the polynomial and fixed reference parameters for the others, each resized exactly
/// ([`Intrinsics::resized`]) from the size it is given for; a lens already of that size is
/// returned as it is. Named by model, in the order of [`Intrinsics`].
pub fn every_model(width: u32, height: u32) -> Vec<(&'static str, Camera)> {
    let (w, h) = REFERENCE_SIZE;
    // Values in each model's declared order (`CameraModel::parameter_names`).
    let list: Vec<Intrinsics> = vec![
        RadialPoly::WOODSCAPE_FRONT.into(),
        // fx, fy, cx, cy, xi
        Ucm::from_parameters(&[420.5, 421.0, 640.25, 480.0, 0.8], w, h).into(),
        // fx, fy, cx, cy, alpha, beta
        Eucm::from_parameters(&[360.0, 362.0, 640.0, 480.0, 0.62, 1.1], w, h).into(),
        // fx, fy, cx, cy, xi, alpha
        DoubleSphere::from_parameters(&[310.0, 311.0, 640.0, 480.0, -0.2, 0.58], w, h).into(),
        // fx, fy, cx, cy, k1, k2, k3, k4
        KannalaBrandt::from_parameters(&[330.0, 331.0, 640.0, 480.0, 0.02, -0.004, 0.0006, -0.00005], w, h).into(),
        // fx, fy, cx, cy (both)
        Pinhole::from_parameters(&[600.0, 598.0, 639.5, 479.5], w, h).into(),
        Stereographic::from_parameters(&[250.0, 251.0, 639.5, 479.5], w, h).into(),
    ];
    list.into_iter()
        .map(|i| {
            let i = if i.model().size() == (width, height) {
                i
            } else {
                i.resized(width, height)
            };
            let camera = Camera::new(i).unwrap_or_else(|e| panic!("{}: {e}", i.model().model_name()));
            (camera.model_name(), camera)
        })
        .collect()
}
