//! Randomised intrinsic sets: lenses drawn from a seed around WoodScape's nominal lens, each tied
//! to one mounting pose, so that a network can be tested on lenses it never saw.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::CameraError;
use crate::models::RadialPoly;
use crate::rig::CameraName;

/// How far drawn lenses stray from the nominal one. Each draw is uniform in ±the given amount.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spread {
    /// Relative scale of every k (the focal length): k_i ← k_i·s, s ∈ [1 − a, 1 + a].
    pub focal_scale: f64,
    /// Relative change of each higher coefficient k2, k3, k4 on its own (the lens's shape).
    pub coefficient_scale: f64,
    /// Principal-point offset added to cx_offset and cy_offset, pixels at the nominal size.
    pub principal_offset_px: f64,
    /// Relative change of the aspect ratio.
    pub aspect_ratio: f64,
}

impl Spread {
    /// Like the real fleet: WoodScape's cameras differ by a few per cent.
    pub const WOODSCAPE: Spread = Spread {
        focal_scale: 0.03,
        coefficient_scale: 0.05,
        principal_offset_px: 6.0,
        aspect_ratio: 0.003,
    };
    /// A hard generalisation test: focal length ±25 %, lens shape ±30 %, principal point ±40 px.
    pub const WIDE: Spread = Spread {
        focal_scale: 0.25,
        coefficient_scale: 0.3,
        principal_offset_px: 40.0,
        aspect_ratio: 0.04,
    };

    /// WOODSCAPE with every lens's aspect ratio exactly 1: OmniDet's distortion LUT divides x by
    /// the aspect ratio where the model multiplies, so only 1 projects the same in both (a 0.3 %
    /// change moves a pixel up to 1.7 px).
    pub const OMNIDET: Spread = Spread {
        aspect_ratio: 0.0,
        ..Spread::WOODSCAPE
    };

    /// The named spreads: `woodscape`, `wide`, `omnidet`.
    pub const NAMES: [&str; 3] = ["woodscape", "wide", "omnidet"];

    pub fn preset(name: &str) -> Option<Spread> {
        match name {
            "woodscape" => Some(Spread::WOODSCAPE),
            "wide" => Some(Spread::WIDE),
            "omnidet" => Some(Spread::OMNIDET),
            _ => None,
        }
    }
}

/// One randomised lens and the camera (mounting position) it belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct LensSet {
    pub id: usize,
    pub camera: CameraName,
    pub lens: Camera,
}

/// A spread so wide that this many draws in a row give no usable lens is a configuration error.
const MAX_DRAWS: usize = 1000;

/// `count` lenses from `seed`, set i tied to pose `CameraName::ALL[i % 4]` (twelve sets: three per
/// pose). Set i depends only on (seed, i, spread, nominal), not on `count`. Every lens is
/// strictly monotonic over its whole image.
pub fn sample_lens_sets(
    count: usize,
    spread: &Spread,
    seed: u64,
    nominal: &RadialPoly,
) -> Result<Vec<LensSet>, CameraError> {
    for (field, v) in [
        ("focal_scale", spread.focal_scale),
        ("coefficient_scale", spread.coefficient_scale),
        ("principal_offset_px", spread.principal_offset_px),
        ("aspect_ratio", spread.aspect_ratio),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(CameraError::new(
                format!("spread.{field}"),
                format!("must be a finite number ≥ 0, got {v}"),
            ));
        }
    }
    if spread.focal_scale >= 1.0 || spread.aspect_ratio >= 1.0 {
        return Err(CameraError::new(
            "spread",
            "focal_scale and aspect_ratio must be below 1 (a scale of zero is no lens)",
        ));
    }
    (0..count)
        .map(|id| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(id as u64);
            let lens = draw_lens(&mut rng, spread, nominal).ok_or_else(|| {
                CameraError::new(
                    "spread",
                    format!("{MAX_DRAWS} draws gave no lens that is monotonic over its whole image; narrow the spread"),
                )
            })?;
            Ok(LensSet {
                id,
                camera: CameraName::ALL[id % 4],
                lens,
            })
        })
        .collect()
}

fn draw_lens(rng: &mut ChaCha8Rng, spread: &Spread, nominal: &RadialPoly) -> Option<Camera> {
    for _ in 0..MAX_DRAWS {
        let s = 1.0 + symmetric(rng, spread.focal_scale);
        let mut k = [nominal.k1, nominal.k2, nominal.k3, nominal.k4].map(|k| k * s);
        for ki in &mut k[1..] {
            *ki *= 1.0 + symmetric(rng, spread.coefficient_scale);
        }
        let lens = RadialPoly {
            k1: k[0],
            k2: k[1],
            k3: k[2],
            k4: k[3],
            cx_offset: nominal.cx_offset + symmetric(rng, spread.principal_offset_px),
            cy_offset: nominal.cy_offset + symmetric(rng, spread.principal_offset_px),
            aspect_ratio: nominal.aspect_ratio * (1.0 + symmetric(rng, spread.aspect_ratio)),
            ..*nominal
        };
        if let Ok(camera) = Camera::new(lens)
            && camera.covers_image()
        {
            return Some(camera);
        }
    }
    None
}

/// Uniform in [−a, a], from the top 53 bits: the same numbers on every machine and every
/// version of this crate's dependencies.
fn symmetric(rng: &mut ChaCha8Rng, a: f64) -> f64 {
    let unit = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    a * (2.0 * unit - 1.0)
}
