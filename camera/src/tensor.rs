//! The camera geometry tensor C_t (SVDistNet, section "Camera Geometry Tensor C_t"): six
//! channels that tell a network, at every pixel, where it is relative to the principal point and
//! which angle of incidence the lens gives there.
//!
//! - `cc_x`, `cc_y`: centred coordinates u − c_x, v − c_y (pixels of the tensor's own resolution),
//!   divided by [`CC_SCALE`] so that they are of order one;
//! - `a_x`, `a_y`: angle-of-incidence maps: the signed θ of the pixel (u, c_y), and of (c_x, v),
//!   from the inverse of the lens's radial function (for a pinhole this is atan(cc/f), the
//!   paper's equation); capped at θ_max where the lens ends;
//! - `nc_x`, `nc_y`: normalised coordinates, −1 at the first pixel centre and 1 at the last.

use glam::DVec2;

use crate::camera::Camera;
use crate::error::CameraError;
use crate::rays::RayTable;

/// The fixed divisor of the centred-coordinate channels, in pixels.
pub const CC_SCALE: f64 = 256.0;

/// Channel order of [`CameraTensor::data`].
pub const CHANNELS: [&str; 6] = ["cc_x", "cc_y", "a_x", "a_y", "nc_x", "nc_y"];

/// C_t as a plain `[6][height][width]` array of f32, channel-major.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraTensor {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f32>,
}

impl CameraTensor {
    /// C_t of `camera` at its own image size.
    pub fn new(camera: &Camera) -> CameraTensor {
        let (w, h) = camera.size();
        let c = camera.principal_point();
        let signed_theta = |px: DVec2, offset: f64| {
            let theta = camera.incidence(px).unwrap_or(camera.theta_max());
            (theta * offset.signum()) as f32
        };
        let a_x: Vec<f32> = (0..w)
            .map(|u| signed_theta(DVec2::new(u as f64, c.y), u as f64 - c.x))
            .collect();
        let a_y: Vec<f32> = (0..h)
            .map(|v| signed_theta(DVec2::new(c.x, v as f64), v as f64 - c.y))
            .collect();
        let nc = |i: u32, n: u32| {
            if n > 1 {
                (2.0 * i as f64 / (n - 1) as f64 - 1.0) as f32
            } else {
                0.0
            }
        };
        let plane = (w * h) as usize;
        let mut data = vec![0.0f32; 6 * plane];
        for v in 0..h {
            for u in 0..w {
                let i = (v * w + u) as usize;
                data[i] = ((u as f64 - c.x) / CC_SCALE) as f32;
                data[plane + i] = ((v as f64 - c.y) / CC_SCALE) as f32;
                data[2 * plane + i] = a_x[u as usize];
                data[3 * plane + i] = a_y[v as usize];
                data[4 * plane + i] = nc(u, w);
                data[5 * plane + i] = nc(v, h);
            }
        }
        CameraTensor {
            width: w,
            height: h,
            data,
        }
    }

    /// C_t at a network's resolution, from the calibration scaled exactly to that size.
    pub fn at_size(camera: &Camera, width: u32, height: u32) -> Result<CameraTensor, CameraError> {
        Ok(CameraTensor::new(&camera.resized(width, height)?))
    }

    /// One channel, by index in [`CHANNELS`].
    pub fn channel(&self, c: usize) -> &[f32] {
        let plane = (self.width * self.height) as usize;
        &self.data[c * plane..(c + 1) * plane]
    }

    pub fn at(&self, c: usize, u: u32, v: u32) -> f32 {
        self.channel(c)[(v * self.width + u) as usize]
    }
}

/// Channels of [`ray_channels`]: the unit ray (x right, y down, z forward) of each pixel centre.
pub const RAY_CHANNELS: [&str; 3] = ["ray_x", "ray_y", "ray_z"];

/// `[3][height][width]` f32, channel-major, at the camera's own size: the unit ray of each pixel
/// centre from the lens's exact un-projection; zeros where the pixel lies beyond θ_max (no ray).
/// The same rays as the renderer's [`RayTable`], so that a network sees exactly the geometry the
/// images were rendered with.
pub fn ray_channels(camera: &Camera) -> Vec<f32> {
    let table = RayTable::new(camera);
    let plane = table.rays.len();
    let mut data = vec![0.0f32; 3 * plane];
    for (i, r) in table.rays.iter().enumerate() {
        for (c, &x) in r[..3].iter().enumerate() {
            data[c * plane + i] = x;
        }
    }
    data
}
