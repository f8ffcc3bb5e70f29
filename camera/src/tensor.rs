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

#[cfg(test)]
mod tests {
    use glam::{DVec2, DVec3};

    use super::*;
    use crate::camera::Intrinsics;
    use crate::model::CameraModel;
    use crate::models::*;

    /// One lens of every model at a small size (every pixel is checked), plus one that ends
    /// inside its image.
    fn lenses() -> Vec<(&'static str, Camera)> {
        let (w, h, cx, cy) = (160, 121, 80.3, 60.2);
        let list: Vec<(&str, Intrinsics)> = vec![
            ("radial_poly", RadialPoly::WOODSCAPE_FRONT.resized(w, h).into()),
            (
                "radial_poly/bent",
                RadialPoly {
                    k4: -60.0,
                    ..RadialPoly::WOODSCAPE_FRONT
                }
                .resized(w, h)
                .into(),
            ),
            (
                "ucm",
                Ucm {
                    fx: 52.0,
                    fy: 53.0,
                    cx,
                    cy,
                    xi: 0.8,
                    width: w,
                    height: h,
                }
                .into(),
            ),
            (
                "eucm",
                Eucm {
                    fx: 45.0,
                    fy: 45.2,
                    cx,
                    cy,
                    alpha: 0.62,
                    beta: 1.1,
                    width: w,
                    height: h,
                }
                .into(),
            ),
            (
                "double_sphere",
                DoubleSphere {
                    fx: 39.0,
                    fy: 39.1,
                    cx,
                    cy,
                    xi: -0.2,
                    alpha: 0.58,
                    width: w,
                    height: h,
                }
                .into(),
            ),
            (
                "kannala_brandt",
                KannalaBrandt {
                    fx: 41.0,
                    fy: 41.2,
                    cx,
                    cy,
                    k1: 0.02,
                    k2: -0.004,
                    k3: 0.0006,
                    k4: -0.00005,
                    width: w,
                    height: h,
                }
                .into(),
            ),
            (
                "pinhole",
                Pinhole {
                    fx: 75.0,
                    fy: 74.8,
                    cx,
                    cy,
                    width: w,
                    height: h,
                }
                .into(),
            ),
            (
                "stereographic",
                Stereographic {
                    fx: 31.0,
                    fy: 31.2,
                    cx,
                    cy,
                    width: w,
                    height: h,
                }
                .into(),
            ),
        ];
        list.into_iter()
            .map(|(n, i)| (n, Camera::new(i).unwrap_or_else(|e| panic!("{n}: {e}"))))
            .collect()
    }

    #[test]
    fn ray_channels_are_the_exact_unit_rays_of_pixel_centres() {
        for (name, cam) in lenses() {
            let (w, h) = cam.size();
            let plane = (w * h) as usize;
            let data = ray_channels(&cam);
            assert_eq!(data.len(), 3 * plane, "{name}");
            let mut valid = 0;
            for v in 0..h {
                for u in 0..w {
                    let i = (v * w + u) as usize;
                    let px = DVec2::new(u as f64, v as f64);
                    let ray = DVec3::new(data[i] as f64, data[plane + i] as f64, data[2 * plane + i] as f64);
                    let Some(exact) = cam.unproject(px) else {
                        assert_eq!(ray, DVec3::ZERO, "{name}: pixel {px} beyond θ_max has a ray");
                        continue;
                    };
                    valid += 1;
                    assert!(
                        (ray.length() - 1.0).abs() < 1e-6,
                        "{name}: |ray| {} at {px}",
                        ray.length()
                    );
                    assert!((ray - exact).length() < 1e-6, "{name}: ray {ray} ≠ {exact} at {px}");
                    // The f64 ray re-projects exactly; the stored f32 one within its rounding
                    // (~6e-8 rad) times the lens's scale (pixels per radian).
                    let back = cam.project(exact).unwrap();
                    assert!((back - px).length() < 1e-6, "{name}: {px} re-projects to {back}");
                    if let Some(back) = cam.project(ray) {
                        assert!(
                            (back - px).length() < 1e-3,
                            "{name}: f32 ray of {px} re-projects to {back}"
                        );
                    }
                }
            }
            assert!(valid > 0, "{name}: no pixel has a ray");
            if cam.covers_image() {
                assert_eq!(
                    valid, plane,
                    "{name}: a lens that covers its image leaves pixels without rays"
                );
            }
        }
    }

    #[test]
    fn ray_channels_are_zero_where_the_lens_ends() {
        let (_, bent) = lenses().into_iter().find(|(n, _)| *n == "radial_poly/bent").unwrap();
        assert!(!bent.covers_image());
        let (w, h) = bent.size();
        let plane = (w * h) as usize;
        let data = ray_channels(&bent);
        let at = |c: usize, u: u32, v: u32| data[c * plane + (v * w + u) as usize];
        for (u, v) in [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)] {
            assert!(bent.unproject(DVec2::new(u as f64, v as f64)).is_none());
            assert_eq!([at(0, u, v), at(1, u, v), at(2, u, v)], [0.0; 3], "corner ({u}, {v})");
        }
        let c = bent.principal_point().round();
        let (u, v) = (c.x as u32, c.y as u32);
        assert!(at(2, u, v) > 0.99, "the centre looks forward");
    }

    #[test]
    fn ray_channel_order_is_x_y_z() {
        let cam = Camera::new(Pinhole {
            fx: 100.0,
            fy: 100.0,
            cx: 0.0,
            cy: 0.0,
            width: 3,
            height: 2,
        })
        .unwrap();
        let data = ray_channels(&cam);
        // Pixel (2, 1): ray ∝ (0.02, 0.01, 1).
        let n = DVec3::new(0.02, 0.01, 1.0).normalize();
        let i = 5;
        for (c, want) in [n.x, n.y, n.z].into_iter().enumerate() {
            assert!((data[c * 6 + i] as f64 - want).abs() < 1e-7, "{}", RAY_CHANNELS[c]);
        }
    }
}
