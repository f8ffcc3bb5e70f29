//! Kannala–Brandt, as OpenCV's fisheye module and CARLA use it:
//! θ_d = θ·(1 + k1·θ² + k2·θ⁴ + k3·θ⁶ + k4·θ⁸), u = fx·θ_d·x/χ + cx, v = fy·θ_d·y/χ + cy.

use crate::model::{CameraModel, affine_model, check_focal, parameters};
use crate::radial::{THETA_CAP, first_stationary_point, invert_increasing};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KannalaBrandt {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub k4: f64,
    pub width: u32,
    pub height: u32,
}

impl KannalaBrandt {
    fn drho(&self, t: f64) -> f64 {
        let t2 = t * t;
        1.0 + t2 * (3.0 * self.k1 + t2 * (5.0 * self.k2 + t2 * (7.0 * self.k3 + t2 * 9.0 * self.k4)))
    }
}

impl CameraModel for KannalaBrandt {
    affine_model!();

    parameters!("kannala_brandt": fx, fy, cx, cy, k1, k2, k3, k4);

    fn rho(&self, t: f64) -> f64 {
        let t2 = t * t;
        t * (1.0 + t2 * (self.k1 + t2 * (self.k2 + t2 * (self.k3 + t2 * self.k4))))
    }

    fn theta_of_rho(&self, rho: f64, theta_hi: f64) -> Option<f64> {
        invert_increasing(|t| self.rho(t), |t| self.drho(t), rho, theta_hi, rho)
    }

    fn theta_limit(&self) -> f64 {
        first_stationary_point(|t| self.drho(t), THETA_CAP)
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        check_focal(self.fx, self.fy)
    }
}
