//! Stereographic: ρ(θ) = 2·tan(θ/2).

use crate::model::{CameraModel, affine_model, check_focal, parameters};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stereographic {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

impl CameraModel for Stereographic {
    affine_model!();

    parameters!("stereographic": fx, fy, cx, cy);

    fn rho(&self, t: f64) -> f64 {
        2.0 * (0.5 * t).tan()
    }

    fn theta_of_rho(&self, rho: f64, theta_hi: f64) -> Option<f64> {
        let theta = 2.0 * (0.5 * rho).atan();
        (rho >= 0.0 && theta <= theta_hi).then_some(theta)
    }

    fn theta_limit(&self) -> f64 {
        std::f64::consts::PI
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        check_focal(self.fx, self.fy)
    }
}
