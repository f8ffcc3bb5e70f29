//! What the network is told about the camera, at every pixel and every scale it needs (the
//! stem, every encoder stage, every decoder skip):
//!
//! - `ct`: the camera geometry tensor C_t of SVDistNet (`svdist_camera::tensor`), as svdist
//!   computes it: every scale from the calibration scaled exactly to it;
//! - `ct-paper`: C_t exactly as the paper defines it ([`CameraTensor::paper`]): one map at the
//!   input size, resized to each scale, in input pixels;
//! - `rays`: the exact unit ray of each pixel in the camera frame, from the calibration's
//!   un-projection (how UniDepth-style networks condition on the camera), in the first three of
//!   the six channels, the rest zero;
//! - `none`: the baseline, all six channels zero.
//!
//! All three feed the same six channels, so the networks are the same architecture: the same
//! seed gives the same initial weights, and a comparison differs in what the channels carry only.
//!
//! This is the trainer's one place for C_t: its channel count, its scales, the per-lens host
//! arrays ([`camera_channels`]) and a batch's device tensors ([`camera_tensors`]).

use burn::prelude::*;
use serde::{Deserialize, Serialize};
use svdist_camera::{Camera, CameraTensor, tensor::ray_channels};

use crate::error::TrainError;

/// Channels of the camera input: C_t's six (cc_x, cc_y, a_x, a_y, nc_x, nc_y), whatever it carries.
pub const CT_CHANNELS: usize = svdist_camera::tensor::CHANNELS.len();

/// Scales of the camera input: index k is at 1/2^k of the network's input size, k = 0..=4.
pub const SCALES: usize = 5;

/// A batch's camera input at the scales the network needs, each `[batch, 6, h/2^k, w/2^k]`.
pub type CameraTensors = [Tensor<4>; SCALES];

/// One image's camera input in host memory, [`camera_channels`]' output: scale k is
/// `[6][h/2^k][w/2^k]`.
pub type CameraChannels = [Vec<f32>; SCALES];

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraInput {
    /// Zeros: the network is told nothing about the lens.
    None,
    /// The camera geometry tensor C_t.
    #[default]
    Ct,
    /// C_t as the paper defines it.
    CtPaper,
    /// The unit ray of each pixel.
    Rays,
}

impl CameraInput {
    pub const ALL: [CameraInput; 4] = [
        CameraInput::None,
        CameraInput::Ct,
        CameraInput::CtPaper,
        CameraInput::Rays,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            CameraInput::None => "none",
            CameraInput::Ct => "ct",
            CameraInput::CtPaper => "ct-paper",
            CameraInput::Rays => "rays",
        }
    }

    /// Channels that carry information (the rest are zero, and their weights never learn).
    pub fn informative_channels(self) -> usize {
        match self {
            CameraInput::None => 0,
            CameraInput::Ct | CameraInput::CtPaper => CT_CHANNELS,
            CameraInput::Rays => svdist_camera::tensor::RAY_CHANNELS.len(),
        }
    }
}

impl std::fmt::Display for CameraInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for CameraInput {
    type Err = String;
    fn from_str(s: &str) -> Result<CameraInput, String> {
        CameraInput::ALL
            .into_iter()
            .find(|c| c.as_str() == s)
            .ok_or_else(|| format!("unknown camera input `{s}`; expected none, ct, ct-paper or rays"))
    }
}

/// The camera input of a lens at the five scales, each `[6][h/2^k][w/2^k]`, from the calibration
/// scaled exactly to each scale (never from a resized tensor).
pub fn camera_channels(camera: &Camera, input: CameraInput) -> Result<CameraChannels, TrainError> {
    let (w, h) = camera.size();
    let mut out: CameraChannels = Default::default();
    for (k, slot) in out.iter_mut().enumerate() {
        let (sw, sh) = (w >> k, h >> k);
        let plane = (sw * sh) as usize;
        *slot = match input {
            CameraInput::None => vec![0.0; CT_CHANNELS * plane],
            CameraInput::Ct => CameraTensor::at_size(camera, sw, sh)?.data,
            CameraInput::CtPaper => CameraTensor::paper(camera, sw, sh).data,
            CameraInput::Rays => {
                let scaled = camera.resized(sw, sh)?;
                let mut data = ray_channels(&scaled);
                data.resize(CT_CHANNELS * plane, 0.0);
                data
            }
        };
    }
    Ok(out)
}

/// A batch's camera input on `device`: the [`camera_channels`] of images of `width`×`height`,
/// stacked in order.
pub fn camera_tensors(channels: &[&CameraChannels], width: usize, height: usize, device: &Device) -> CameraTensors {
    std::array::from_fn(|k| {
        let data: Vec<f32> = channels.iter().flat_map(|c| c[k].iter().copied()).collect();
        Tensor::from_data(
            TensorData::new(data, [channels.len(), CT_CHANNELS, height >> k, width >> k]),
            device,
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use svdist_camera::RadialPoly;

    #[test]
    fn rays_are_the_unit_rays_of_each_scale_and_the_rest_is_zero() {
        let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
            .unwrap()
            .resized(64, 48)
            .unwrap();
        let rays = camera_channels(&camera, CameraInput::Rays).unwrap();
        for (k, t) in rays.iter().enumerate() {
            let (w, h) = (64usize >> k, 48usize >> k);
            let plane = w * h;
            assert_eq!(t.len(), CT_CHANNELS * plane);
            let scaled = camera.resized(w as u32, h as u32).unwrap();
            for v in 0..h {
                for u in 0..w {
                    let i = v * w + u;
                    let r = [t[i], t[plane + i], t[2 * plane + i]].map(f64::from);
                    let Some(want) = scaled.unproject(glam::DVec2::new(u as f64, v as f64)) else {
                        assert_eq!(r, [0.0; 3], "no ray beyond θ_max");
                        continue;
                    };
                    let norm = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                    assert!((norm - 1.0).abs() < 1e-6, "scale {k} ({u}, {v}): |ray| = {norm}");
                    assert!((r[0] - want.x).abs() < 1e-6 && (r[2] - want.z).abs() < 1e-6);
                }
            }
            assert!(t[3 * plane..].iter().all(|&x| x == 0.0));
        }
        let none = camera_channels(&camera, CameraInput::None).unwrap();
        assert!(none.iter().all(|t| t.iter().all(|&x| x == 0.0)));
        let ct = camera_channels(&camera, CameraInput::Ct).unwrap();
        assert_ne!(ct[0], rays[0]);
    }

    #[test]
    fn names_round_trip() {
        for c in CameraInput::ALL {
            assert_eq!(c.as_str().parse::<CameraInput>().unwrap(), c);
        }
        assert!(
            "rgb"
                .parse::<CameraInput>()
                .unwrap_err()
                .contains("none, ct, ct-paper or rays")
        );
    }
}
