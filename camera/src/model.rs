//! The one trait every projection model implements.
//!
//! Every model in this crate is radially symmetric after an affine map: a camera-frame point
//! at incidence angle θ and azimuth φ lands at normalised radius ρ(θ) along φ, and the affine
//! part (focal lengths, principal point) turns that into a pixel. The trait asks each model for
//! just its radial function, its inverse and its limits; projection itself is written once here,
//! so every model follows the same pixel convention (docs/DESIGN.md: origin at the centre of the
//! top-left pixel).

use glam::{DVec2, DVec3};

/// Normalised radial coordinates (a, b) = ρ·(cos φ, sin φ) → pixel (fx·a + cx, fy·b + cy).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Affine {
    pub fn to_pixel(&self, ab: DVec2) -> DVec2 {
        DVec2::new(self.fx * ab.x + self.cx, self.fy * ab.y + self.cy)
    }

    pub fn from_pixel(&self, px: DVec2) -> DVec2 {
        DVec2::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy)
    }

    pub fn principal_point(&self) -> DVec2 {
        DVec2::new(self.cx, self.cy)
    }
}

/// A parameterised lens. Implementors hold only their parameters; [`crate::Camera`] wraps one
/// with its validated limits so that per-pixel work never recomputes them.
///
/// Each model declares its calibration name and its parameters once, with `parameters!`
/// (as basalt's models declare theirs): that one list gives [`CameraModel::model_name`],
/// [`CameraModel::parameters`], [`CameraModel::name`], [`CameraModel::parameter_names`] and
/// [`CameraModel::from_parameters`], from which calibration files are read, written and checked.
pub trait CameraModel {
    /// The `model` value of the calibration JSON.
    fn model_name(&self) -> &'static str;

    /// [`CameraModel::model_name`] without a lens.
    fn name() -> &'static str
    where
        Self: Sized;

    /// The calibration field names of the parameters (all but `width` and `height`), in the order
    /// of [`CameraModel::parameters`] and [`CameraModel::from_parameters`].
    fn parameter_names() -> &'static [&'static str]
    where
        Self: Sized;

    /// The lens with these parameter values (in the order of [`CameraModel::parameter_names`])
    /// for a `width`×`height` image; not yet validated (that is [`crate::Camera::new`]'s job).
    ///
    /// # Panics
    /// If `values` does not hold one value per parameter.
    fn from_parameters(values: &[f64], width: u32, height: u32) -> Self
    where
        Self: Sized;

    /// Image width and height in pixels.
    fn size(&self) -> (u32, u32);

    fn affine(&self) -> Affine;

    /// ρ(θ), in the normalised units of [`Affine`].
    fn rho(&self, theta: f64) -> f64;

    /// The inverse of [`CameraModel::rho`] on [0, `theta_hi`] (`theta_hi` ≤ θ_limit, so that the
    /// caller's cached limit bounds the search); `None` where no θ in that range maps to ρ.
    fn theta_of_rho(&self, rho: f64, theta_hi: f64) -> Option<f64>;

    /// The model's own limit: the largest θ up to which ρ is finite and strictly increasing.
    fn theta_limit(&self) -> f64;

    /// Parameter checks beyond finiteness: `Err((field, problem))`.
    fn check(&self) -> Result<(), (&'static str, String)>;

    /// Every parameter, with its calibration field name, for finiteness checks, printing and
    /// calibration files.
    fn parameters(&self) -> Vec<(&'static str, f64)>;

    /// The exact intrinsics of this lens for the image resized to `width`×`height`
    /// (pixel centres map as u' = (u + 0.5)·sx − 0.5).
    fn resized(&self, width: u32, height: u32) -> Self
    where
        Self: Sized;

    /// The exact intrinsics for the `width`×`height` window whose top-left pixel is (x0, y0).
    fn cropped(&self, x0: i64, y0: i64, width: u32, height: u32) -> Self
    where
        Self: Sized;

    fn principal_point(&self) -> DVec2 {
        self.affine().principal_point()
    }

    /// The normalised radius ρ (in the units of [`Affine`]) of the image's farthest corner,
    /// taken at the outer pixel edges.
    fn corner_radius(&self) -> f64 {
        let (w, h) = self.size();
        let affine = self.affine();
        let corners = [
            (-0.5, -0.5),
            (w as f64 - 0.5, -0.5),
            (-0.5, h as f64 - 0.5),
            (w as f64 - 0.5, h as f64 - 0.5),
        ];
        corners
            .iter()
            .map(|&(u, v)| affine.from_pixel(DVec2::new(u, v)).length())
            .fold(0.0, f64::max)
    }

    /// θ of the image's farthest corner (outer pixel edges), or the model's limit if the corner
    /// is beyond it.
    fn corner_theta(&self) -> f64 {
        let r = self.corner_radius();
        let limit = self.theta_limit();
        self.theta_of_rho(r, limit).unwrap_or(limit)
    }
}

/// Pixel of a camera-frame point, given the model and its valid maximum θ.
pub(crate) fn project<M: CameraModel + ?Sized>(model: &M, affine: &Affine, theta_max: f64, p: DVec3) -> Option<DVec2> {
    let chi = p.x.hypot(p.y);
    if chi == 0.0 && p.z <= 0.0 {
        return None;
    }
    let theta = chi.atan2(p.z);
    if theta > theta_max {
        return None;
    }
    if chi == 0.0 {
        return Some(affine.principal_point());
    }
    let rho = model.rho(theta);
    Some(affine.to_pixel(DVec2::new(p.x, p.y) * (rho / chi)))
}

/// Unit ray of a pixel, given the model and its valid maximum θ.
pub(crate) fn unproject<M: CameraModel + ?Sized>(
    model: &M,
    affine: &Affine,
    theta_max: f64,
    px: DVec2,
) -> Option<DVec3> {
    let ab = affine.from_pixel(px);
    let r = ab.length();
    if !r.is_finite() {
        return None;
    }
    let theta = model.theta_of_rho(r, theta_max)?;
    if r == 0.0 {
        return Some(DVec3::Z);
    }
    let (s, c) = theta.sin_cos();
    Some(DVec3::new(s * ab.x / r, s * ab.y / r, c))
}

/// Shared by every model whose intrinsics are (fx, fy, cx, cy): the affine part of a resize.
pub(crate) fn resize_affine(a: Affine, sx: f64, sy: f64) -> Affine {
    Affine {
        fx: a.fx * sx,
        fy: a.fy * sy,
        cx: (a.cx + 0.5) * sx - 0.5,
        cy: (a.cy + 0.5) * sy - 0.5,
    }
}

/// Scale factors of a resize from `from` to `to` pixels.
pub(crate) fn scale_factors(from: (u32, u32), to: (u32, u32)) -> (f64, f64) {
    (to.0 as f64 / from.0 as f64, to.1 as f64 / from.1 as f64)
}

/// Implements the size and affine plumbing for a model struct with fields
/// `fx, fy, cx, cy, width, height`.
macro_rules! affine_model {
    () => {
        fn size(&self) -> (u32, u32) {
            (self.width, self.height)
        }

        fn affine(&self) -> $crate::model::Affine {
            $crate::model::Affine {
                fx: self.fx,
                fy: self.fy,
                cx: self.cx,
                cy: self.cy,
            }
        }

        // Models with no parameters beyond the affine ones make `..*self` redundant.
        #[allow(clippy::needless_update)]
        fn resized(&self, width: u32, height: u32) -> Self {
            let (sx, sy) = $crate::model::scale_factors((self.width, self.height), (width, height));
            let a = $crate::model::resize_affine(self.affine(), sx, sy);
            Self {
                fx: a.fx,
                fy: a.fy,
                cx: a.cx,
                cy: a.cy,
                width,
                height,
                ..*self
            }
        }

        fn cropped(&self, x0: i64, y0: i64, width: u32, height: u32) -> Self {
            Self {
                cx: self.cx - x0 as f64,
                cy: self.cy - y0 as f64,
                width,
                height,
                ..*self
            }
        }
    };
}
pub(crate) use affine_model;

/// Declares a model's calibration name and its parameters, once, inside its `impl CameraModel`:
/// `parameters!("ucm": fx, fy, cx, cy, xi);` names the struct's `f64` fields in calibration
/// order (the struct's other fields are `width` and `height`). It implements
/// [`CameraModel::model_name`], [`CameraModel::name`], [`CameraModel::parameter_names`],
/// [`CameraModel::parameters`] and [`CameraModel::from_parameters`].
macro_rules! parameters {
    ($name:literal: $($p:ident),+ $(,)?) => {
        fn model_name(&self) -> &'static str {
            $name
        }

        fn name() -> &'static str {
            $name
        }

        fn parameter_names() -> &'static [&'static str] {
            &[$(stringify!($p)),+]
        }

        fn parameters(&self) -> Vec<(&'static str, f64)> {
            vec![$((stringify!($p), self.$p)),+]
        }

        fn from_parameters(values: &[f64], width: u32, height: u32) -> Self {
            let &[$($p),+] = values else {
                panic!(
                    "{}: {} parameter values for the {} parameters {:?}",
                    $name,
                    values.len(),
                    Self::parameter_names().len(),
                    Self::parameter_names()
                );
            };
            Self {
                $($p,)+
                width,
                height,
            }
        }
    };
}
pub(crate) use parameters;

/// The checks shared by (fx, fy, cx, cy) models.
pub(crate) fn check_focal(fx: f64, fy: f64) -> Result<(), (&'static str, String)> {
    if fx <= 0.0 {
        return Err(("fx", format!("must be positive, got {fx}")));
    }
    if fy <= 0.0 {
        return Err(("fy", format!("must be positive, got {fy}")));
    }
    Ok(())
}
