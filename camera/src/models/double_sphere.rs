//! Double sphere (Usenko, Demmel, Cremers 2018):
//! ρ(θ) = sin θ / (α·√(sin²θ + (ξ + cos θ)²) + (1 − α)·(ξ + cos θ)).

use crate::model::{CameraModel, affine_model, check_focal, parameters};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoubleSphere {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub xi: f64,
    pub alpha: f64,
    pub width: u32,
    pub height: u32,
}

impl CameraModel for DoubleSphere {
    affine_model!();

    parameters!("double_sphere": fx, fy, cx, cy, xi, alpha);

    fn rho(&self, t: f64) -> f64 {
        let (s, c) = t.sin_cos();
        let e = self.xi + c;
        s / (self.alpha * (s * s + e * e).sqrt() + (1.0 - self.alpha) * e)
    }

    // The paper's closed-form unprojection, reduced to the angle of the ray.
    fn theta_of_rho(&self, rho: f64, theta_hi: f64) -> Option<f64> {
        let (xi, a) = (self.xi, self.alpha);
        let r2 = rho * rho;
        let disc = 1.0 - (2.0 * a - 1.0) * r2;
        if rho.is_nan() || rho < 0.0 || disc < 0.0 {
            return None;
        }
        let mz = (1.0 - a * a * r2) / (a * disc.sqrt() + 1.0 - a);
        let inner = mz * mz + (1.0 - xi * xi) * r2;
        if inner < 0.0 {
            return None;
        }
        let k = (mz * xi + inner.sqrt()) / (mz * mz + r2);
        let theta = (k * rho).atan2(k * mz - xi);
        (theta <= theta_hi).then_some(theta)
    }

    // The paper's projection domain z > −w₂·‖p‖.
    fn theta_limit(&self) -> f64 {
        let (xi, a) = (self.xi, self.alpha);
        let w1 = if a <= 0.5 { a / (1.0 - a) } else { (1.0 - a) / a };
        let w2 = (w1 + xi) / (2.0 * w1 * xi + xi * xi + 1.0).sqrt();
        (-w2).acos()
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        check_focal(self.fx, self.fy)?;
        if !(0.0..1.0).contains(&self.alpha) {
            return Err(("alpha", format!("must lie in [0, 1), got {}", self.alpha)));
        }
        if !(-1.0..=1.0).contains(&self.xi) {
            return Err(("xi", format!("must lie in [−1, 1], got {}", self.xi)));
        }
        Ok(())
    }
}
