//! Unified Camera Model (Mei's ξ form): ρ(θ) = sin θ / (cos θ + ξ);
//! u = fx·x/(z + ξ·‖p‖) + cx, v = fy·y/(z + ξ·‖p‖) + cy.

use crate::model::{CameraModel, affine_model, check_focal, parameters};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ucm {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub xi: f64,
    pub width: u32,
    pub height: u32,
}

impl CameraModel for Ucm {
    affine_model!();

    parameters!("ucm": fx, fy, cx, cy, xi);

    fn rho(&self, t: f64) -> f64 {
        t.sin() / (t.cos() + self.xi)
    }

    // Mei's closed-form lifting onto the unit sphere.
    fn theta_of_rho(&self, rho: f64, theta_hi: f64) -> Option<f64> {
        let r2 = rho * rho;
        let disc = 1.0 + (1.0 - self.xi * self.xi) * r2;
        if rho.is_nan() || rho < 0.0 || disc < 0.0 {
            return None;
        }
        let factor = (self.xi + disc.sqrt()) / (1.0 + r2);
        let theta = (factor * rho).atan2(factor - self.xi);
        (theta <= theta_hi).then_some(theta)
    }

    // ξ ≤ 1: the denominator vanishes at cos θ = −ξ; ξ > 1: ρ peaks at cos θ = −1/ξ.
    fn theta_limit(&self) -> f64 {
        let c = if self.xi <= 1.0 { self.xi } else { 1.0 / self.xi };
        (-c).acos()
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        check_focal(self.fx, self.fy)?;
        if self.xi < 0.0 {
            return Err(("xi", format!("must be ≥ 0, got {}", self.xi)));
        }
        Ok(())
    }
}
