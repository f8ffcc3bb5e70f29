//! `Camera`: one lens of any model, validated once, with its field-of-view limit cached so that
//! per-pixel projection never recomputes it.

use glam::{DVec2, DVec3};

use crate::error::CameraError;
use crate::model::{self, Affine, CameraModel};
use crate::models::*;

/// The parameters of one lens, of any supported model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Intrinsics {
    RadialPoly(RadialPoly),
    Ucm(Ucm),
    Eucm(Eucm),
    DoubleSphere(DoubleSphere),
    KannalaBrandt(KannalaBrandt),
    Pinhole(Pinhole),
    Stereographic(Stereographic),
}

/// Calls `$body` with `$m` bound to the model inside any `Intrinsics` variant.
macro_rules! each_model {
    ($value:expr, $m:ident => $body:expr) => {
        match $value {
            Intrinsics::RadialPoly($m) => $body,
            Intrinsics::Ucm($m) => $body,
            Intrinsics::Eucm($m) => $body,
            Intrinsics::DoubleSphere($m) => $body,
            Intrinsics::KannalaBrandt($m) => $body,
            Intrinsics::Pinhole($m) => $body,
            Intrinsics::Stereographic($m) => $body,
        }
    };
}

/// Calls `$body` with `$m` bound to the model and rewraps the resulting model in its variant.
macro_rules! map_model {
    ($value:expr, $m:ident => $body:expr) => {
        match $value {
            Intrinsics::RadialPoly($m) => Intrinsics::RadialPoly($body),
            Intrinsics::Ucm($m) => Intrinsics::Ucm($body),
            Intrinsics::Eucm($m) => Intrinsics::Eucm($body),
            Intrinsics::DoubleSphere($m) => Intrinsics::DoubleSphere($body),
            Intrinsics::KannalaBrandt($m) => Intrinsics::KannalaBrandt($body),
            Intrinsics::Pinhole($m) => Intrinsics::Pinhole($body),
            Intrinsics::Stereographic($m) => Intrinsics::Stereographic($body),
        }
    };
}

impl Intrinsics {
    /// The `CameraModel` view of whichever model this is.
    pub fn model(&self) -> &dyn CameraModel {
        each_model!(self, m => m as &dyn CameraModel)
    }

    pub fn resized(&self, width: u32, height: u32) -> Intrinsics {
        map_model!(self, m => m.resized(width, height))
    }

    pub fn cropped(&self, x0: i64, y0: i64, width: u32, height: u32) -> Intrinsics {
        map_model!(self, m => m.cropped(x0, y0, width, height))
    }
}

/// `From` every model, and the dispatch by calibration name, for the listed variants (each
/// named as its model type), in the order of the enum.
macro_rules! impl_models {
    ($($t:ident),*) => {
        $(
            impl From<$t> for Intrinsics {
                fn from(m: $t) -> Self {
                    Intrinsics::$t(m)
                }
            }
        )*

        impl Intrinsics {
            /// The calibration name of every model, in the order of the enum.
            pub fn model_names() -> Vec<&'static str> {
                vec![$(<$t as CameraModel>::name()),*]
            }

            /// The lens of the model whose calibration name is `model`, for a `width`×`height`
            /// image, its parameters read one by one by `read` in their declared order (the first
            /// error stops the reading); `None` for a name no model has. Not yet validated.
            pub fn from_named_parameters<E>(
                model: &str,
                width: u32,
                height: u32,
                mut read: impl FnMut(&'static str) -> Result<f64, E>,
            ) -> Option<Result<Intrinsics, E>> {
                $(
                    if model == <$t as CameraModel>::name() {
                        return Some(read_parameters::<$t, E>(width, height, &mut read));
                    }
                )*
                None
            }
        }
    };
}

fn read_parameters<M: CameraModel + Into<Intrinsics>, E>(
    width: u32,
    height: u32,
    read: &mut impl FnMut(&'static str) -> Result<f64, E>,
) -> Result<Intrinsics, E> {
    let values = M::parameter_names()
        .iter()
        .map(|&name| read(name))
        .collect::<Result<Vec<f64>, E>>()?;
    Ok(M::from_parameters(&values, width, height).into())
}

impl_models!(
    RadialPoly,
    Ucm,
    Eucm,
    DoubleSphere,
    KannalaBrandt,
    Pinhole,
    Stereographic
);

/// The largest magnitude of any lens parameter (pixels, pixel offsets, coefficients): far beyond
/// any real lens, and small enough that projection stays finite for every accepted lens.
pub const MAX_PARAMETER: f64 = 1.0e6;

/// A validated lens: project, unproject, and its valid maximum incidence angle θ_max.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    intrinsics: Intrinsics,
    affine: Affine,
    theta_max: f64,
}

impl Camera {
    /// Validates the parameters (finite, in range, radial function increasing at θ = 0) and
    /// computes θ_max: where ρ stops increasing or the image's farthest corner, whichever is first.
    pub fn new(intrinsics: impl Into<Intrinsics>) -> Result<Camera, CameraError> {
        let intrinsics = intrinsics.into();
        let m = intrinsics.model();
        for (field, value) in m.parameters() {
            if !value.is_finite() {
                return Err(CameraError::new(field, format!("must be a finite number, got {value}")));
            }
            if value.abs() > MAX_PARAMETER {
                return Err(CameraError::new(
                    field,
                    format!("{value} is beyond ±{MAX_PARAMETER:e}, far outside any real lens"),
                ));
            }
        }
        let (w, h) = m.size();
        if w == 0 {
            return Err(CameraError::new("width", "must be positive"));
        }
        if h == 0 {
            return Err(CameraError::new("height", "must be positive"));
        }
        m.check().map_err(|(field, problem)| CameraError::new(field, problem))?;
        let theta_max = m.theta_limit().min(m.corner_theta());
        if theta_max.is_nan() || theta_max <= 0.0 {
            return Err(CameraError::new("model", "the lens has no valid field of view"));
        }
        Ok(Camera {
            intrinsics,
            affine: m.affine(),
            theta_max,
        })
    }

    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    pub fn model(&self) -> &dyn CameraModel {
        self.intrinsics.model()
    }

    pub fn model_name(&self) -> &'static str {
        self.model().model_name()
    }

    pub fn size(&self) -> (u32, u32) {
        self.model().size()
    }

    pub fn affine(&self) -> Affine {
        self.affine
    }

    pub fn principal_point(&self) -> DVec2 {
        self.affine.principal_point()
    }

    /// The largest valid angle of incidence, radians.
    pub fn theta_max(&self) -> f64 {
        self.theta_max
    }

    /// Whether the model itself stays increasing past the image's farthest corner, i.e. every
    /// pixel of the image has a ray.
    pub fn covers_image(&self) -> bool {
        let m = self.model();
        m.corner_theta() < m.theta_limit()
    }

    /// Pixel of a camera-frame point; `None` beyond θ_max. The pixel may lie outside the image.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        model::project(self.model(), &self.affine, self.theta_max, p)
    }

    /// Unit ray of a pixel, in the camera frame; `None` where the pixel is beyond θ_max.
    pub fn unproject(&self, px: DVec2) -> Option<DVec3> {
        model::unproject(self.model(), &self.affine, self.theta_max, px)
    }

    /// Angle of incidence θ of a pixel's ray.
    pub fn incidence(&self, px: DVec2) -> Option<f64> {
        let r = self.affine.from_pixel(px).length();
        self.model().theta_of_rho(r, self.theta_max)
    }

    /// Whether pixel (u, v) lies inside the image (its centre within the outer pixel edges).
    pub fn in_image(&self, px: DVec2) -> bool {
        let (w, h) = self.size();
        px.x >= -0.5 && px.y >= -0.5 && px.x < w as f64 - 0.5 && px.y < h as f64 - 0.5
    }

    /// The same lens for the image resized to `width`×`height`.
    pub fn resized(&self, width: u32, height: u32) -> Result<Camera, CameraError> {
        Camera::new(self.intrinsics.resized(width, height))
    }

    /// The same lens for a `width`×`height` crop whose top-left pixel is (x0, y0).
    pub fn cropped(&self, x0: i64, y0: i64, width: u32, height: u32) -> Result<Camera, CameraError> {
        Camera::new(self.intrinsics.cropped(x0, y0, width, height))
    }

    /// Horizontal, vertical and diagonal field of view (radians): the sum of the incidence
    /// angles of the two opposite image edges through the principal point (corners for the
    /// diagonal), each capped at θ_max.
    pub fn field_of_view(&self) -> FieldOfView {
        let (w, h) = self.size();
        let (l, r, t, b) = (-0.5, w as f64 - 0.5, -0.5, h as f64 - 0.5);
        let c = self.principal_point();
        let theta = |u: f64, v: f64| self.incidence(DVec2::new(u, v)).unwrap_or(self.theta_max);
        FieldOfView {
            horizontal: theta(l, c.y) + theta(r, c.y),
            vertical: theta(c.x, t) + theta(c.x, b),
            diagonal: (theta(l, t) + theta(r, b)).max(theta(r, t) + theta(l, b)),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldOfView {
    pub horizontal: f64,
    pub vertical: f64,
    pub diagonal: f64,
}
