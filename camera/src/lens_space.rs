//! A partition of lens space for the lens-diversity experiment: train on lenses from one region,
//! then test on lenses between the training ones (interpolation) and beyond them (extrapolation).
//!
//! A lens is the nominal one with every k scaled by 1 + f, then each of k2, k3, k4 by 1 + c_i
//! (as in [`crate::lens_sets`]). With q = (f/focal_scale, c2/shape_scale, c3/shape_scale,
//! c4/shape_scale) and r = max_i |q_i|, training lenses fill the cube r ≤ 1 less a band
//! i0 ≤ r ≤ i1 held out for interpolation; the shell e0 ≤ r ≤ e1 outside it is for extrapolation.
//! The Chebyshev norm makes each region a difference of cubes, so that rejection sampling from a
//! cube is uniform in it and its shape is easy to state.

use std::fmt;
use std::str::FromStr;

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::CameraError;
use crate::lens_sets::LensSet;
use crate::model::CameraModel;
use crate::models::RadialPoly;
use crate::rig::CameraName;

/// The extent of lens space and its regions, in the normalised coordinates q.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LensSpace {
    /// Half-width of the training range of f, the relative change of every k (the focal length).
    pub focal_scale: f64,
    /// Half-width of the training range of each c_i, the relative change of k2, k3, k4 (the shape).
    pub shape_scale: f64,
    /// The band of r held out of training for interpolation, inside (0, 1).
    pub interpolation: [f64; 2],
    /// The shell of r for extrapolation, beyond the training cube r ≤ 1.
    pub extrapolation: [f64; 2],
    /// Nuisance, the same in every region so that regions differ only in q: principal-point offset
    /// drawn within ± this, pixels at the nominal lens's size.
    pub principal_offset_px: f64,
    /// Nuisance: relative change of the aspect ratio, drawn within ± this.
    pub aspect_ratio: f64,
}

impl LensSpace {
    /// ±20 % in focal length and shape for training; r in [0.4, 0.6] held out; r in [1.3, 1.6]
    /// (up to ±32 %) to extrapolate to. The nuisance is WoodScape's own fleet spread.
    pub const DEFAULT: LensSpace = LensSpace {
        focal_scale: 0.2,
        shape_scale: 0.2,
        interpolation: [0.4, 0.6],
        extrapolation: [1.3, 1.6],
        principal_offset_px: 6.0,
        aspect_ratio: 0.003,
    };

    pub fn validate(&self) -> Result<(), CameraError> {
        let err = |field: &str, problem: String| Err(CameraError::new(format!("lens_space.{field}"), problem));
        let [i0, i1] = self.interpolation;
        let [e0, e1] = self.extrapolation;
        for (field, v) in [
            ("focal_scale", self.focal_scale),
            ("shape_scale", self.shape_scale),
            ("interpolation", i0),
            ("interpolation", i1),
            ("extrapolation", e0),
            ("extrapolation", e1),
            ("principal_offset_px", self.principal_offset_px),
            ("aspect_ratio", self.aspect_ratio),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(field, format!("must be a finite number ≥ 0, got {v}"));
            }
        }
        // q divides by the scales: a zero one would make every coordinate on its axis 0/0.
        for (field, v) in [("focal_scale", self.focal_scale), ("shape_scale", self.shape_scale)] {
            if v == 0.0 {
                return err(field, "must be positive (q divides by it)".into());
            }
        }
        if !(0.0 < i0 && i0 < i1 && i1 < 1.0) {
            return err(
                "interpolation",
                format!("must be a band [i0, i1] with 0 < i0 < i1 < 1, got [{i0}, {i1}]"),
            );
        }
        if !(1.0 < e0 && e0 < e1) {
            return err(
                "extrapolation",
                format!("must be a shell [e0, e1] with 1 < e0 < e1, got [{e0}, {e1}]"),
            );
        }
        // At or past a relative change of −1 a coefficient vanishes or flips sign: no longer a
        // variant of the nominal lens.
        for (field, v) in [("focal_scale", self.focal_scale), ("shape_scale", self.shape_scale)] {
            if v * e1 >= 1.0 {
                return err(
                    field,
                    format!("times the extrapolation shell's outer radius {e1} must be below 1, got {v}"),
                );
            }
        }
        if self.aspect_ratio >= 1.0 {
            return err("aspect_ratio", format!("must be below 1, got {}", self.aspect_ratio));
        }
        Ok(())
    }

    /// The Chebyshev norm of q; NaN if any coordinate is, so that it lies in no region.
    pub fn radius(&self, q: [f64; 4]) -> f64 {
        if q.iter().any(|x| x.is_nan()) {
            return f64::NAN;
        }
        q.iter().fold(0.0, |m, x| m.max(x.abs()))
    }

    pub fn region_of_radius(&self, r: f64) -> Option<LensRegion> {
        let [i0, i1] = self.interpolation;
        let [e0, e1] = self.extrapolation;
        if i0 <= r && r <= i1 {
            Some(LensRegion::Interpolation)
        } else if (0.0..=1.0).contains(&r) {
            Some(LensRegion::Train)
        } else if e0 <= r && r <= e1 {
            Some(LensRegion::Extrapolation)
        } else {
            None
        }
    }

    /// The nominal lens moved to coordinates q (its principal point and aspect ratio unchanged):
    /// every k scaled by 1 + f, then k2, k3, k4 each by 1 + c_i.
    pub fn lens_at(&self, nominal: &RadialPoly, q: [f64; 4]) -> RadialPoly {
        let s = 1.0 + q[0] * self.focal_scale;
        let mut k = [nominal.k1, nominal.k2, nominal.k3, nominal.k4].map(|k| k * s);
        for (ki, qi) in k[1..].iter_mut().zip(&q[1..]) {
            *ki *= 1.0 + qi * self.shape_scale;
        }
        RadialPoly {
            k1: k[0],
            k2: k[1],
            k3: k[2],
            k4: k[3],
            ..*nominal
        }
    }

    /// q of `lens`, inverting the construction from `nominal`. A lens at another image size is
    /// compared with the nominal one resized to it, so that resizing keeps a lens's region. NaN
    /// where a nominal coefficient is zero (its relative change is undefined).
    pub fn coordinates(&self, nominal: &RadialPoly, lens: &RadialPoly) -> [f64; 4] {
        let n = if (nominal.width, nominal.height) == (lens.width, lens.height) {
            *nominal
        } else {
            nominal.resized(lens.width, lens.height)
        };
        let f = lens.k1 / n.k1 - 1.0;
        let c = |k: f64, kn: f64| (k / (kn * (1.0 + f)) - 1.0) / self.shape_scale;
        [
            f / self.focal_scale,
            c(lens.k2, n.k2),
            c(lens.k3, n.k3),
            c(lens.k4, n.k4),
        ]
    }

    pub fn region_of(&self, nominal: &RadialPoly, lens: &RadialPoly) -> Option<LensRegion> {
        self.region_of_radius(self.radius(self.coordinates(nominal, lens)))
    }

    /// One lens uniform in `region`'s volume of q (less lenses that do not cover their image),
    /// by rejection from the cube around it.
    pub fn draw(&self, region: LensRegion, nominal: &RadialPoly, rng: &mut ChaCha8Rng) -> Result<Camera, CameraError> {
        self.validate()?;
        for (field, k) in [("k2", nominal.k2), ("k3", nominal.k3), ("k4", nominal.k4)] {
            if k == 0.0 || !k.is_finite() {
                return Err(CameraError::new(
                    format!("nominal.{field}"),
                    format!("must be finite and non-zero for its relative change to be a coordinate, got {k}"),
                ));
            }
        }
        let [i0, i1] = self.interpolation;
        let [e0, e1] = self.extrapolation;
        let half = match region {
            LensRegion::Train => 1.0,
            LensRegion::Interpolation => i1,
            LensRegion::Extrapolation => e1,
        };
        for _ in 0..MAX_DRAWS {
            // Seven numbers per try whatever is rejected, so that every try starts at the same
            // place in the stream on every machine.
            let q = [(); 4].map(|_| symmetric(rng, half));
            let cx = symmetric(rng, self.principal_offset_px);
            let cy = symmetric(rng, self.principal_offset_px);
            let aspect = symmetric(rng, self.aspect_ratio);
            let r = self.radius(q);
            let rejected = match region {
                LensRegion::Train => i0 <= r && r <= i1,
                LensRegion::Interpolation => r < i0,
                LensRegion::Extrapolation => r < e0,
            };
            if rejected {
                continue;
            }
            let lens = RadialPoly {
                cx_offset: nominal.cx_offset + cx,
                cy_offset: nominal.cy_offset + cy,
                aspect_ratio: nominal.aspect_ratio * (1.0 + aspect),
                ..self.lens_at(nominal, q)
            };
            // A q within rounding of a region's edge could land outside it once rebuilt from the
            // coefficients; the region is what coordinates() says, so it has the last word.
            if self.region_of(nominal, &lens) != Some(region) {
                continue;
            }
            if let Ok(camera) = Camera::new(lens)
                && camera.covers_image()
            {
                return Ok(camera);
            }
        }
        Err(CameraError::new(
            "lens_space",
            format!("{MAX_DRAWS} draws gave no {region} lens that is monotonic over its whole image; narrow the space"),
        ))
    }
}

impl Default for LensSpace {
    fn default() -> Self {
        LensSpace::DEFAULT
    }
}

/// Where a lens lies in [`LensSpace`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LensRegion {
    Train,
    Interpolation,
    Extrapolation,
}

impl LensRegion {
    pub const ALL: [LensRegion; 3] = [LensRegion::Train, LensRegion::Interpolation, LensRegion::Extrapolation];

    pub fn as_str(self) -> &'static str {
        match self {
            LensRegion::Train => "train",
            LensRegion::Interpolation => "interpolation",
            LensRegion::Extrapolation => "extrapolation",
        }
    }

    /// Part of each region's RNG stream number: pinned, so never derived from the declaration order.
    fn stream_tag(self) -> u64 {
        match self {
            LensRegion::Train => 1,
            LensRegion::Interpolation => 2,
            LensRegion::Extrapolation => 3,
        }
    }
}

impl fmt::Display for LensRegion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for LensRegion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        LensRegion::ALL
            .into_iter()
            .find(|r| r.as_str().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown lens region `{s}`; expected train, interpolation or extrapolation"))
    }
}

/// A space so narrow, or so far out, that this many draws in a row give no usable lens is a
/// configuration error.
const MAX_DRAWS: usize = 1000;

/// `count` lenses of `region`, set i tied to pose `CameraName::ALL[i % 4]`. Set i depends only on
/// (seed, region, i, space, nominal), not on `count`; each region has its own streams, none of
/// them shared with [`crate::sample_lens_sets`], so that no test lens repeats a training draw.
pub fn sample_region_lens_sets(
    count: usize,
    space: &LensSpace,
    region: LensRegion,
    seed: u64,
    nominal: &RadialPoly,
) -> Result<Vec<LensSet>, CameraError> {
    space.validate()?;
    (0..count)
        .map(|id| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream((region.stream_tag() << 32) | id as u64);
            Ok(LensSet {
                id,
                camera: CameraName::ALL[id % 4],
                lens: space.draw(region, nominal, &mut rng)?,
            })
        })
        .collect()
}

/// Uniform in [−a, a], from the top 53 bits: the same numbers on every machine and every
/// version of this crate's dependencies.
fn symmetric(rng: &mut ChaCha8Rng, a: f64) -> f64 {
    let unit = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    a * (2.0 * unit - 1.0)
}
