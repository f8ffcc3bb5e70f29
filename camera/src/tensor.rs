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

impl CameraTensor {
    /// C_t exactly as the paper writes it, for comparison with [`CameraTensor::new`]
    /// (docs/training.md, "C_t: the paper's and svdist's"). `camera` is the lens at the network's
    /// input size; the tensor is that of a `width`×`height` feature map (a scale of the network):
    ///
    /// - `cc`: equation (cc): the (w+1)×(h+1) map j − c_x, i − c_y over j = 0..w, i = 0..h, with
    ///   the principal point in the paper's 0..w convention (pixel edges: svdist's pixel-centre
    ///   c_x + ½), in input pixels and not scaled;
    /// - `a`: θ of the radial inverse at ρ = |cc_x| (x_I = cc_x, y_I = 0) and at ρ = |cc_y|
    ///   (x_I = 0, y_I = cc_y): non-negative, the aspect ratio left out of a_y as the paper's
    ///   recipe leaves it, and not capped at the lens's θ_max (the model's own limit caps it);
    /// - `nc`: linear in the image coordinate, −1 at 0 and 1 at w (or h);
    ///
    /// each map resized to `width`×`height` by bilinear interpolation ("we concatenate cc_x and
    /// cc_y by resizing them with bilinear interpolation to match the input feature's size"),
    /// with half-pixel centres (PyTorch's `interpolate(…, align_corners=False)`). Every scale
    /// therefore keeps input-pixel units.
    pub fn paper(camera: &Camera, width: u32, height: u32) -> CameraTensor {
        let (w, h) = camera.size();
        let c = camera.principal_point() + DVec2::splat(0.5);
        let model = camera.model();
        let limit = model.theta_limit();
        // The radial function's argument at |offset| pixels from the principal point along x:
        // a_y takes it too, so that the aspect ratio does not enter.
        let theta = |offset: f64| {
            let px = camera.principal_point() + DVec2::new(offset.abs(), 0.0);
            let rho = camera.affine().from_pixel(px).length();
            model.theta_of_rho(rho, limit).unwrap_or(limit) as f32
        };
        let cc_x: Vec<f64> = (0..=w).map(|j| j as f64 - c.x).collect();
        let cc_y: Vec<f64> = (0..=h).map(|i| i as f64 - c.y).collect();
        let a_x: Vec<f32> = cc_x.iter().map(|&x| theta(x)).collect();
        let a_y: Vec<f32> = cc_y.iter().map(|&y| theta(y)).collect();
        let nc = |i: u32, n: u32| (2.0 * i as f64 / n as f64 - 1.0) as f32;
        // Columns and rows of the (w+1)×(h+1) maps at the output's pixel centres.
        let source = |out: u32, n: u32| -> Vec<(usize, usize, f32)> {
            let scale = (n + 1) as f64 / out as f64;
            (0..out)
                .map(|o| {
                    let x = ((o as f64 + 0.5) * scale - 0.5).clamp(0.0, n as f64);
                    let i0 = (x.floor() as usize).min(n as usize);
                    let i1 = (i0 + 1).min(n as usize);
                    (i0, i1, (x - i0 as f64) as f32)
                })
                .collect()
        };
        let (columns, rows) = (source(width, w), source(height, h));
        let lerp = |v: &dyn Fn(usize) -> f32, (i0, i1, f): (usize, usize, f32)| v(i0) * (1.0 - f) + v(i1) * f;
        let along_x: [Vec<f32>; 3] = [
            columns.iter().map(|&s| lerp(&|j| cc_x[j] as f32, s)).collect(),
            columns.iter().map(|&s| lerp(&|j| a_x[j], s)).collect(),
            columns.iter().map(|&s| lerp(&|j| nc(j as u32, w), s)).collect(),
        ];
        let along_y: [Vec<f32>; 3] = [
            rows.iter().map(|&s| lerp(&|i| cc_y[i] as f32, s)).collect(),
            rows.iter().map(|&s| lerp(&|i| a_y[i], s)).collect(),
            rows.iter().map(|&s| lerp(&|i| nc(i as u32, h), s)).collect(),
        ];
        // Each map varies along one axis only, so its bilinear resize is the 1-D one per axis.
        let plane = (width * height) as usize;
        let mut data = vec![0.0f32; 6 * plane];
        for i in 0..plane {
            let (u, v) = (i % width as usize, i / width as usize);
            for (k, (x, y)) in along_x.iter().zip(&along_y).enumerate() {
                data[2 * k * plane + i] = x[u];
                data[(2 * k + 1) * plane + i] = y[v];
            }
        }
        CameraTensor { width, height, data }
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
