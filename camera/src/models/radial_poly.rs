//! WoodScape's radial polynomial: ρ(θ) = k1·θ + k2·θ² + k3·θ³ + k4·θ⁴, ρ in pixels;
//! u = ρ·x/χ + cx_offset + W/2 − 0.5, v = ρ·y/χ·aspect_ratio + cy_offset + H/2 − 0.5.

use crate::model::{Affine, CameraModel, parameters, scale_factors};
use crate::radial::{THETA_CAP, first_stationary_point, invert_increasing};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadialPoly {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub k4: f64,
    pub cx_offset: f64,
    pub cy_offset: f64,
    pub aspect_ratio: f64,
    pub width: u32,
    pub height: u32,
}

impl RadialPoly {
    /// WoodScape's published front camera (front.json).
    pub const WOODSCAPE_FRONT: RadialPoly = RadialPoly {
        k1: 339.749,
        k2: -31.988,
        k3: 48.275,
        k4: -7.201,
        cx_offset: 3.942,
        cy_offset: -3.093,
        aspect_ratio: 1.0,
        width: 1280,
        height: 966,
    };

    fn drho(&self, t: f64) -> f64 {
        self.k1 + t * (2.0 * self.k2 + t * (3.0 * self.k3 + t * 4.0 * self.k4))
    }
}

impl CameraModel for RadialPoly {
    parameters!("radial_poly": k1, k2, k3, k4, cx_offset, cy_offset, aspect_ratio);

    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn affine(&self) -> Affine {
        Affine {
            fx: 1.0,
            fy: self.aspect_ratio,
            cx: self.width as f64 / 2.0 - 0.5 + self.cx_offset,
            cy: self.height as f64 / 2.0 - 0.5 + self.cy_offset,
        }
    }

    fn rho(&self, t: f64) -> f64 {
        t * (self.k1 + t * (self.k2 + t * (self.k3 + t * self.k4)))
    }

    fn theta_of_rho(&self, rho: f64, theta_hi: f64) -> Option<f64> {
        invert_increasing(|t| self.rho(t), |t| self.drho(t), rho, theta_hi, rho / self.k1)
    }

    fn theta_limit(&self) -> f64 {
        first_stationary_point(|t| self.drho(t), THETA_CAP)
    }

    fn check(&self) -> Result<(), (&'static str, String)> {
        if self.k1 <= 0.0 {
            return Err((
                "k1",
                format!("ρ(θ) must increase at θ = 0, so k1 must be positive; got {}", self.k1),
            ));
        }
        if self.aspect_ratio <= 0.0 {
            return Err(("aspect_ratio", format!("must be positive, got {}", self.aspect_ratio)));
        }
        Ok(())
    }

    // ρ is in pixels, so a horizontal scale sx scales every k; the vertical scale goes into the
    // aspect ratio. Offsets are measured from the image centre, which scales with the image.
    fn resized(&self, width: u32, height: u32) -> Self {
        let (sx, sy) = scale_factors((self.width, self.height), (width, height));
        RadialPoly {
            k1: self.k1 * sx,
            k2: self.k2 * sx,
            k3: self.k3 * sx,
            k4: self.k4 * sx,
            cx_offset: self.cx_offset * sx,
            cy_offset: self.cy_offset * sy,
            aspect_ratio: self.aspect_ratio * sy / sx,
            width,
            height,
        }
    }

    fn cropped(&self, x0: i64, y0: i64, width: u32, height: u32) -> Self {
        RadialPoly {
            cx_offset: self.cx_offset + (self.width as f64 - width as f64) / 2.0 - x0 as f64,
            cy_offset: self.cy_offset + (self.height as f64 - height as f64) / 2.0 - y0 as f64,
            width,
            height,
            ..*self
        }
    }
}
