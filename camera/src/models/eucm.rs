//! Enhanced UCM (Khomutenko et al. 2016):
//! ρ(θ) = sin θ / (cos θ + α·(√(β·sin²θ + cos²θ) − cos θ));
//! u = fx·x/(α·d + (1 − α)·z) + cx with d = √(β·(x² + y²) + z²).

use crate::model::{CameraModel, affine_model, check_focal, parameters};
use crate::radial::{THETA_CAP, first_stationary_point};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eucm {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub alpha: f64,
    pub beta: f64,
    pub width: u32,
    pub height: u32,
}

impl Eucm {
    fn denominator(&self, t: f64) -> f64 {
        let (s, c) = t.sin_cos();
        c + self.alpha * ((self.beta * s * s + c * c).sqrt() - c)
    }
}

impl CameraModel for Eucm {
    affine_model!();

    parameters!("eucm": fx, fy, cx, cy, alpha, beta);

    fn rho(&self, t: f64) -> f64 {
        t.sin() / self.denominator(t)
    }

    // Closed form (Usenko et al. 2018, eUCM unprojection): the ray is (a, b, m_z) with
    // m_z = (1 − β·α²·r²) / (α·√(1 − (2α − 1)·β·r²) + 1 − α).
    fn theta_of_rho(&self, rho: f64, theta_hi: f64) -> Option<f64> {
        let (a, b) = (self.alpha, self.beta);
        let r2 = rho * rho;
        let disc = 1.0 - (2.0 * a - 1.0) * b * r2;
        if rho.is_nan() || rho < 0.0 || disc < 0.0 {
            return None;
        }
        let mz = (1.0 - b * a * a * r2) / (a * disc.sqrt() + 1.0 - a);
        let theta = rho.atan2(mz);
        (theta <= theta_hi).then_some(theta)
    }

    // No simple closed form for the injectivity limit over all (α, β): find where ρ stops
    // increasing or the denominator reaches zero, on ρ's numerical derivative.
    fn theta_limit(&self) -> f64 {
        let h = 1e-7;
        first_stationary_point(
            |t| {
                if self.denominator(t) <= 0.0 {
                    return -1.0;
                }
                let (lo, hi) = (self.rho((t - h).max(0.0)), self.rho(t + h));
                if hi.is_finite() && lo.is_finite() {
                    hi - lo
                } else {
                    -1.0
                }
            },
            THETA_CAP - 1e-6,
        )
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        check_focal(self.fx, self.fy)?;
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(("alpha", format!("must lie in [0, 1], got {}", self.alpha)));
        }
        if self.beta <= 0.0 {
            return Err(("beta", format!("must be positive, got {}", self.beta)));
        }
        Ok(())
    }
}
