//! Camera models in tensor ops, for view synthesis: every lens of `svdist_camera` is ρ(θ) and an
//! affine map, so projection is written once (as `svdist_camera::model::project` is) and only ρ is
//! per model. The formulas are those of `camera/src/models/*.rs`, evaluated on f32 tensors.
//!
//! Gradients must stay finite for every input a network can produce, including points on the
//! optical axis (χ = 0, where √ and ρ/χ have no derivative), behind the camera and far outside
//! the field of view (where ρ may be infinite). Each such place is guarded by replacing the
//! *input* of the dangerous op, not only its output: a branch that `mask_where` discards still
//! back-propagates, and 0 · ∞ is NaN.

use burn::prelude::*;
use svdist_camera::{Camera, Intrinsics, RayTable};

/// χ² (or ‖p‖²) at or below this counts as zero: the point is on the axis (or at the centre).
/// Far below any real geometry in metres, far above f32's denormals.
const ZERO_SQUARED: f64 = 1e-30;

/// Clamped ρ lands this many times beyond the image's farthest corner: outside the image for
/// sure, and still small enough for f32 and for grid sampling's index arithmetic.
const CLAMPED_RADIUS_FACTOR: f64 = 4.0;

/// A `Camera` ready for tensor projection: its model and parameters, affine part, θ_max and
/// image size, plus the two constants the guards need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LensTensor {
    camera: Camera,
    /// ρ'(0): the limit of ρ(θ)/χ·z on the axis, where ρ/χ itself is 0/0.
    rho_slope: f64,
    /// θ is clamped here before ρ: either θ_max or, where ρ grows without bound before θ_max,
    /// the angle whose ρ is far outside the image (so that the mask is unchanged).
    theta_clamp: f64,
}

impl LensTensor {
    pub fn new(camera: &Camera) -> LensTensor {
        let model = camera.model();
        let h = 1e-7;
        let rho_slope = model.rho(h) / h;
        let bound = CLAMPED_RADIUS_FACTOR * model.corner_radius();
        let fits = |t: f64| {
            let r = model.rho(t);
            r.is_finite() && r <= bound
        };
        let theta_max = camera.theta_max();
        let theta_clamp = if fits(theta_max) {
            theta_max
        } else {
            // ρ is increasing on [0, θ_max], so the set where it fits is an interval from 0.
            let (mut lo, mut hi) = (0.0, theta_max);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if fits(mid) { lo = mid } else { hi = mid }
            }
            lo
        };
        LensTensor {
            camera: *camera,
            rho_slope,
            theta_clamp,
        }
    }

    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Image width and height in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.camera.size()
    }

    pub fn theta_max(&self) -> f64 {
        self.camera.theta_max()
    }

    /// ρ(θ), elementwise, in the normalised units of the lens's affine map. Exact formula of each
    /// model; finite for θ in [0, θ_max] (callers clamp).
    pub fn rho(&self, theta: Tensor<4>) -> Tensor<4> {
        match *self.camera.intrinsics() {
            Intrinsics::RadialPoly(m) => theta.clone() * horner(theta, &[m.k1, m.k2, m.k3, m.k4]),
            Intrinsics::KannalaBrandt(m) => {
                let t2 = theta.clone() * theta.clone();
                theta * horner(t2, &[1.0, m.k1, m.k2, m.k3, m.k4])
            }
            Intrinsics::Ucm(m) => theta.clone().sin() / theta.cos().add_scalar(m.xi),
            Intrinsics::Eucm(m) => {
                let (s, c) = (theta.clone().sin(), theta.cos());
                let d = (s.clone() * s.clone()).mul_scalar(m.beta) + c.clone() * c.clone();
                s / (c.clone() + (d.sqrt() - c).mul_scalar(m.alpha))
            }
            Intrinsics::DoubleSphere(m) => {
                let (s, c) = (theta.clone().sin(), theta.cos());
                let e = c.add_scalar(m.xi);
                // ξ = −1 makes √(s² + e²) zero at θ = 0: keep its derivative finite.
                let d = (s.clone() * s.clone() + e.clone() * e.clone()).clamp_min(ZERO_SQUARED);
                s / (d.sqrt().mul_scalar(m.alpha) + e.mul_scalar(1.0 - m.alpha))
            }
            Intrinsics::Pinhole(_) => theta.tan(),
            Intrinsics::Stereographic(_) => theta.mul_scalar(0.5).tan().mul_scalar(2.0),
        }
    }

    /// Pixels (u, v) of camera-frame points `[n, 3, h, w]`, as `[n, 2, h, w]`, and the in-view
    /// mask `[n, 1, h, w]` (1: θ ≤ θ_max, not on the axis behind the camera, inside the image).
    /// Where the mask is 0 the pixel is finite but meaningless.
    pub fn pixels(&self, points: Tensor<4>) -> (Tensor<4>, Tensor<4>) {
        let x = points.clone().narrow(1, 0, 1);
        let y = points.clone().narrow(1, 1, 1);
        let z = points.narrow(1, 2, 1);
        let chi2 = x.clone() * x.clone() + y.clone() * y.clone();
        let on_axis = chi2.clone().lower_equal_elem(ZERO_SQUARED);
        let at_centre = (chi2.clone() + z.clone() * z.clone()).lower_equal_elem(ZERO_SQUARED);
        let z = z.mask_fill(at_centre.clone(), 1.0);
        let chi = chi2.mask_fill(on_axis.clone(), 1.0).sqrt();
        let theta = chi.clone().mask_fill(on_axis.clone(), 0.0).atan2(z.clone());
        let rho = self.rho(theta.clone().clamp(0.0, self.theta_clamp));
        // On the axis ρ(θ)/χ → ρ'(0)/z: the value there is the principal point either way, but
        // the limit keeps the Jacobian right.
        let z_on_axis = z.clone().mask_fill(on_axis.clone().bool_not(), 1.0);
        let scale = (rho / chi).mask_where(on_axis.clone(), z_on_axis.recip().mul_scalar(self.rho_slope));
        let a = self.camera.affine();
        let u = (x * scale.clone()).mul_scalar(a.fx).add_scalar(a.cx);
        let v = (y * scale).mul_scalar(a.fy).add_scalar(a.cy);
        let (w, h) = self.size();
        let behind_on_axis = on_axis.bool_and(z.lower_equal_elem(0.0));
        let in_view = theta
            .lower_equal_elem(self.theta_max())
            .bool_and(behind_on_axis.bool_not())
            .bool_and(at_centre.bool_not())
            .bool_and(in_range(u.clone(), w))
            .bool_and(in_range(v.clone(), h));
        (Tensor::cat(vec![u, v], 1), in_view.float())
    }

    /// Where camera-frame points `[n, 3, h, w]` land in this lens's image, as a sampling grid
    /// `[n, h, w, 2]` for `grid_sample_2d` with `align_corners = false` (DESIGN's pixel centre u is
    /// x = (2u + 1)/W − 1), and the in-view mask `[n, 1, h, w]` as 0/1.
    pub fn project(&self, points: Tensor<4>) -> (Tensor<4>, Tensor<4>) {
        let (pixels, in_view) = self.pixels(points);
        let (w, h) = self.size();
        (pixel_to_grid(pixels, w, h), in_view)
    }
}

/// c₀ + x·(c₁ + x·(c₂ + …)).
fn horner(x: Tensor<4>, c: &[f64]) -> Tensor<4> {
    let (last, rest) = match c.split_last() {
        Some(split) => split,
        None => return x.zeros_like(),
    };
    rest.iter().rev().fold(x.zeros_like().add_scalar(*last), |acc, &k| {
        (acc * x.clone()).add_scalar(k)
    })
}

/// A pixel coordinate whose centre lies within the outer pixel edges of an `n`-pixel axis
/// (`Camera::in_image`).
fn in_range(p: Tensor<4>, n: u32) -> Tensor<4, Bool> {
    p.clone()
        .greater_equal_elem(-0.5)
        .bool_and(p.lower_elem(n as f64 - 0.5))
}

/// Pixels `[n, 2, h, w]` → grid `[n, h, w, 2]` for an image of `width`×`height`.
pub fn pixel_to_grid(pixels: Tensor<4>, width: u32, height: u32) -> Tensor<4> {
    let u = pixels.clone().narrow(1, 0, 1);
    let v = pixels.narrow(1, 1, 1);
    let gx = u.mul_scalar(2.0 / width as f64).add_scalar(1.0 / width as f64 - 1.0);
    let gy = v.mul_scalar(2.0 / height as f64).add_scalar(1.0 / height as f64 - 1.0);
    Tensor::cat(vec![gx, gy], 1).permute([0, 2, 3, 1])
}

/// Grid `[n, h, w, 2]` → pixels `[n, 2, h, w]` for an image of `width`×`height`.
pub fn grid_to_pixel(grid: Tensor<4>, width: u32, height: u32) -> Tensor<4> {
    let g = grid.permute([0, 3, 1, 2]);
    let u = g
        .clone()
        .narrow(1, 0, 1)
        .add_scalar(1.0)
        .mul_scalar(width as f64 / 2.0)
        .sub_scalar(0.5);
    let v = g
        .narrow(1, 1, 1)
        .add_scalar(1.0)
        .mul_scalar(height as f64 / 2.0)
        .sub_scalar(0.5);
    Tensor::cat(vec![u, v], 1)
}

/// The unit ray of every pixel centre, `[1, 3, h, w]`, and its validity `[1, 1, h, w]` (0 outside
/// the lens's field of view, where the ray is zero), from the camera crate's exact ray table.
pub fn rays(camera: &Camera, device: &Device) -> (Tensor<4>, Tensor<4>) {
    let (xyz, valid) = ray_channels(camera);
    let (w, h) = camera.size();
    let (w, h) = (w as usize, h as usize);
    (
        Tensor::from_data(TensorData::new(xyz, [1, 3, h, w]), device),
        Tensor::from_data(TensorData::new(valid, [1, 1, h, w]), device),
    )
}

/// The lenses whose ray channels are kept: every self-supervised step needs the rays of its
/// batch's lenses, and inverting ρ(θ) at every pixel is work the step should not repeat (a
/// training run meets a few lenses, again and again).
const RAY_CACHE: usize = 16;

type RayChannels = (Vec<f32>, Vec<f32>);

/// x, y, z channel-major and the validity of every pixel's ray (copies), from a small per-thread
/// cache.
fn ray_channels(camera: &Camera) -> RayChannels {
    thread_local! {
        static CACHE: std::cell::RefCell<Vec<(Camera, RayChannels)>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    CACHE.with_borrow_mut(|cache| {
        if let Some(i) = cache.iter().position(|(c, _)| c == camera) {
            let hit = cache.remove(i);
            let rays = hit.1.clone();
            cache.push(hit);
            return rays;
        }
        let table = RayTable::new(camera);
        let n = table.rays.len();
        let mut xyz = vec![0.0f32; 3 * n];
        let mut valid = vec![0.0f32; n];
        for (i, r) in table.rays.iter().enumerate() {
            for c in 0..3 {
                xyz[c * n + i] = r[c];
            }
            valid[i] = r[3];
        }
        if cache.len() == RAY_CACHE {
            cache.remove(0);
        }
        cache.push((*camera, (xyz.clone(), valid.clone())));
        (xyz, valid)
    })
}

/// Camera-frame points of the target pixels: unit ray × Euclidean distance (DESIGN: distance is
/// along the ray, not planar depth). `rays` `[1 or n, 3, h, w]`, `distance` `[n, 1, h, w]`.
pub fn back_project(rays: Tensor<4>, distance: Tensor<4>) -> Tensor<4> {
    rays * distance
}

#[cfg(test)]
mod tests {
    use super::*;
    use svdist_camera::{Pinhole, RadialPoly, Ucm};

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    fn points(device: &Device, p: &[[f64; 3]]) -> Tensor<4> {
        let n = p.len();
        let mut data = vec![0.0f32; 3 * n];
        for (i, q) in p.iter().enumerate() {
            for c in 0..3 {
                data[c * n + i] = q[c] as f32;
            }
        }
        Tensor::from_data(TensorData::new(data, [1, 3, 1, n]), device)
    }

    fn awkward_points() -> Vec<[f64; 3]> {
        vec![
            [0.0, 0.0, 2.0],
            [0.0, 0.0, -2.0],
            [0.0, 0.0, 0.0],
            [1e-20, 0.0, 1.0],
            [3.0, -1.0, -5.0],
            [1e3, 2e3, 1e-3],
            [0.5, 0.2, 4.0],
            [-40.0, 0.0, 0.0],
        ]
    }

    #[test]
    fn projection_has_finite_values_and_gradients_on_the_axis_and_outside_the_view() {
        let device = Device::flex().autodiff();
        let lenses = [
            Camera::new(RadialPoly::WOODSCAPE_FRONT).unwrap(),
            // ξ < 1: ρ is infinite at the model's limit, which is inside the image's corners.
            Camera::new(Ucm {
                fx: 200.0,
                fy: 200.0,
                cx: 639.5,
                cy: 479.5,
                xi: 0.6,
                width: 1280,
                height: 960,
            })
            .unwrap(),
            Camera::new(Pinhole {
                fx: 600.0,
                fy: 598.0,
                cx: 639.5,
                cy: 479.5,
                width: 1280,
                height: 960,
            })
            .unwrap(),
        ];
        let p = awkward_points();
        for camera in lenses {
            let lens = LensTensor::new(&camera);
            let pts = points(&device, &p).require_grad();
            let (grid, in_view) = lens.project(pts.clone());
            let g = values(grid.clone());
            assert!(g.iter().all(|x| x.is_finite()), "{}: grid {g:?}", camera.model_name());
            let mask = values(in_view);
            let expected: Vec<f32> = p
                .iter()
                .map(|q| {
                    let px = camera.project((*q).into());
                    px.is_some_and(|px| camera.in_image(px)) as u8 as f32
                })
                .collect();
            assert_eq!(mask, expected, "{}", camera.model_name());
            let grads = grid.sum().backward();
            let d = values(pts.grad(&grads).unwrap());
            assert!(
                d.iter().all(|x| x.is_finite()),
                "{}: gradient {d:?}",
                camera.model_name()
            );
        }
    }

    #[test]
    fn projection_jacobian_matches_the_f64_model() {
        let device = Device::flex().autodiff();
        let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT).unwrap();
        let lens = LensTensor::new(&camera);
        // Including a point on the axis, where the tensor code uses the limit ρ'(0)/z.
        let p = [[0.0, 0.0, 3.0], [0.7, -0.4, 2.0], [-2.0, 1.0, 0.5]];
        let pts = points(&device, &p).require_grad();
        let (pixels, _) = lens.pixels(pts.clone());
        let grads = pixels.narrow(1, 0, 1).sum().backward();
        let du = values(pts.grad(&grads).unwrap());
        let n = p.len();
        for (i, q) in p.iter().enumerate() {
            for c in 0..3 {
                let h = 1e-6;
                let (mut a, mut b) = (*q, *q);
                a[c] += h;
                b[c] -= h;
                let u = |p: [f64; 3]| camera.project(p.into()).unwrap().x;
                let fd = (u(a) - u(b)) / (2.0 * h);
                let got = du[c * n + i] as f64;
                assert!(
                    (got - fd).abs() <= 1e-3 * (1.0 + fd.abs()),
                    "∂u/∂p{c} at {q:?}: autodiff {got}, f64 finite differences {fd}"
                );
            }
        }
    }

    #[test]
    fn grid_and_pixels_follow_design_pixel_centres() {
        let device = Device::flex();
        let px = Tensor::<1>::from_floats([0.0, -0.5, 0.0, -0.5], &device).reshape([1, 2, 1, 2]);
        // u = 0 is the centre of the first of 4 pixels: x = (2·0 + 1)/4 − 1; u = −0.5 its edge.
        let g = values(pixel_to_grid(px.clone(), 4, 2));
        assert_eq!(g, vec![-0.75, -0.5, -1.0, -1.0]);
        let back = values(grid_to_pixel(pixel_to_grid(px.clone(), 4, 2), 4, 2));
        assert_eq!(back, values(px));
    }
}
