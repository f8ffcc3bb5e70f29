//! Self-supervised view synthesis: the target image I_t rebuilt from a source frame I_t' with the
//! predicted distance and the relative pose, Î_{t'→t} = I_t'⟨π_t'(T_{t→t'} · D_t · ray_t)⟩.
//!
//! The chain is the paper's: back-project every target pixel along its exact ray by its
//! (Euclidean) distance, move the point into the source camera's frame, project it with the
//! source lens, and sample the source there bilinearly. Pixels whose ray is outside the target
//! lens's field of view, or whose point leaves the source image or its lens's field of view, are
//! masked, not clamped to a border: a border colour would be a wrong target the loss could fit.

use burn::prelude::*;
use burn::tensor::ops::{GridSampleOptions, GridSamplePaddingMode, InterpolateMode};
use svdist_camera::Pose;

use crate::error::TrainError;
use crate::projection::{LensTensor, back_project, grid_to_pixel};

/// T·p for points `[n, 3, h, w]`, with `rotation` `[n or 1, 3, 3]` and `translation` `[n or 1, 3]`
/// mapping the points' frame into the new one (`svdist_camera::Pose`'s convention).
pub fn transform(points: Tensor<4>, rotation: Tensor<3>, translation: Tensor<2>) -> Tensor<4> {
    let [n, c, h, w] = points.dims();
    let [tn, _] = translation.dims();
    let moved = rotation.matmul(points.reshape([n, c, h * w])) + translation.reshape([tn, 3, 1]);
    moved.reshape([n, c, h, w])
}

/// Rotation matrices `[n, 3, 3]` and translations `[n, 3]` of `poses`, one per batch item.
/// For the datasets reader's `NeighbourMotion::camera_to_neighbour`, that is T_{t→t'}: target
/// camera frame → neighbour (source) camera frame, the transform `synthesise` needs.
pub fn pose_tensors(poses: &[Pose], device: &Device) -> (Tensor<3>, Tensor<2>) {
    let n = poses.len();
    let mut r = Vec::with_capacity(9 * n);
    let mut t = Vec::with_capacity(3 * n);
    for pose in poses {
        // glam is column-major; the tensor is row-major, R[i][j] at 3i + j.
        r.extend(pose.rotation_matrix().transpose().to_cols_array().map(|x| x as f32));
        t.extend(pose.translation.to_array().map(|x| x as f32));
    }
    (
        Tensor::from_data(TensorData::new(r, [n, 3, 3]), device),
        Tensor::from_data(TensorData::new(t, [n, 3]), device),
    )
}

/// Bilinear sampling of `source` `[n, c, H, W]` at `grid` `[n, h, w, 2]` (`LensTensor::project`'s
/// coordinates), zeros outside the image: `[n, c, h, w]`. Differentiable in both.
pub fn warp(source: Tensor<4>, grid: Tensor<4>) -> Tensor<4> {
    let options = GridSampleOptions::new(InterpolateMode::Bilinear)
        .with_padding_mode(GridSamplePaddingMode::Zeros)
        .with_align_corners(false);
    source.grid_sample_2d(grid, options)
}

/// Nearest-pixel sampling, for label maps (class ids must not be blended), zeros outside the
/// image. Written with a gather rather than `grid_sample_2d`'s nearest mode, which burn's
/// autodiff reference decomposition does not implement. Not differentiable in the grid.
pub fn warp_nearest(source: Tensor<4>, grid: Tensor<4>) -> Tensor<4> {
    let [n, c, h_in, w_in] = source.dims();
    let [_, h, w, _] = grid.dims();
    let pixels = grid_to_pixel(grid.detach(), w_in as u32, h_in as u32);
    // The nearest pixel centre; a coordinate half-way between two takes the higher one.
    let iu = pixels.clone().narrow(1, 0, 1).add_scalar(0.5).floor();
    let iv = pixels.narrow(1, 1, 1).add_scalar(0.5).floor();
    let inside = index_in_range(iu.clone(), w_in).bool_and(index_in_range(iv.clone(), h_in));
    let index = (iv.clamp(0.0, (h_in - 1) as f64).mul_scalar(w_in as f64) + iu.clamp(0.0, (w_in - 1) as f64))
        .int()
        .reshape([n, 1, h * w])
        .expand([n, c, h * w]);
    let sampled = source
        .reshape([n, c, h_in * w_in])
        .gather(2, index)
        .reshape([n, c, h, w]);
    sampled * inside.float()
}

fn index_in_range(i: Tensor<4>, n: usize) -> Tensor<4, Bool> {
    i.clone().greater_equal_elem(0.0).bool_and(i.lower_elem(n as f64))
}

/// Projects points `[n, 3, h, w]` with one lens per batch item (or one for all): grid
/// `[n, h, w, 2]` and in-view mask `[n, 1, h, w]`.
pub fn project_batch(lenses: &[LensTensor], points: Tensor<4>) -> Result<(Tensor<4>, Tensor<4>), TrainError> {
    let [n, c, _, _] = points.dims();
    if c != 3 {
        return Err(TrainError::Config(format!("points must have 3 channels, got {c}")));
    }
    match lenses {
        [] => Err(TrainError::Config("no lens to project with".into())),
        [lens] => Ok(lens.project(points)),
        _ if lenses.len() == n => {
            let (grids, masks): (Vec<_>, Vec<_>) = lenses
                .iter()
                .enumerate()
                .map(|(i, lens)| lens.project(points.clone().narrow(0, i, 1)))
                .unzip();
            Ok((Tensor::cat(grids, 0), Tensor::cat(masks, 0)))
        }
        _ => Err(TrainError::Config(format!(
            "{} lenses for a batch of {n}: give one lens, or one per batch item",
            lenses.len()
        ))),
    }
}

/// A target frame rebuilt from a source frame.
pub struct Synthesis {
    /// Î_{t'→t}, `[n, c, h, w]`: the source sampled where each target pixel's point lands.
    /// Meaningless where `valid` is 0.
    pub image: Tensor<4>,
    /// Where each target pixel samples the source, `[n, h, w, 2]`; reuse it with `warp_nearest`
    /// to bring the source's labels to the target (M_{t'→t}).
    pub grid: Tensor<4>,
    /// 1 where the target ray is valid and its point is in view of the source, `[n, 1, h, w]`.
    pub valid: Tensor<4>,
}

/// Î_{t'→t} from the source image `[n, c, H, W]` (taken with `source_lenses`: one, or one per
/// item, all of size W×H), the target's unit rays `[n or 1, 3, h, w]` and their validity
/// `[n or 1, 1, h, w]`, its distance `[n, 1, h, w]`, and T_{t→t'} (target camera frame → source
/// camera frame) as `rotation` `[n or 1, 3, 3]` and `translation` `[n or 1, 3]`.
pub fn synthesise(
    source: Tensor<4>,
    source_lenses: &[LensTensor],
    rays: Tensor<4>,
    ray_valid: Tensor<4>,
    distance: Tensor<4>,
    rotation: Tensor<3>,
    translation: Tensor<2>,
) -> Result<Synthesis, TrainError> {
    let shapes = Shapes {
        source: source.dims(),
        rays: rays.dims(),
        ray_valid: ray_valid.dims(),
        distance: distance.dims(),
        rotation: rotation.dims(),
        translation: translation.dims(),
    };
    if let Some(p) = shapes.problem(source_lenses) {
        return Err(TrainError::Config(format!("view synthesis: {p}")));
    }
    let points = transform(back_project(rays, distance), rotation, translation);
    let (grid, in_view) = project_batch(source_lenses, points)?;
    let image = warp(source, grid.clone());
    Ok(Synthesis {
        image,
        grid,
        valid: ray_valid * in_view,
    })
}

/// The tensor shapes `synthesise` was given, checked before burn would panic on them.
struct Shapes {
    source: [usize; 4],
    rays: [usize; 4],
    ray_valid: [usize; 4],
    distance: [usize; 4],
    rotation: [usize; 3],
    translation: [usize; 2],
}

impl Shapes {
    fn problem(&self, source_lenses: &[LensTensor]) -> Option<String> {
        let [n, _, src_h, src_w] = self.source;
        let [dn, dc, h, w] = self.distance;
        let batch_ok = |m: usize| m == n || m == 1;
        let [rn, rc, rh, rw] = self.rays;
        let [vn, vc, vh, vw] = self.ray_valid;
        let [qn, q1, q2] = self.rotation;
        let [tn, t1] = self.translation;
        if dn != n || dc != 1 {
            return Some(format!("distance is {:?}, expected [{n}, 1, h, w]", self.distance));
        }
        if rc != 3 || (rh, rw) != (h, w) || !batch_ok(rn) {
            return Some(format!("rays are {:?}, expected [{n} or 1, 3, {h}, {w}]", self.rays));
        }
        if vc != 1 || (vh, vw) != (h, w) || !batch_ok(vn) {
            return Some(format!(
                "ray validity is {:?}, expected [{n} or 1, 1, {h}, {w}]",
                self.ray_valid
            ));
        }
        if (q1, q2) != (3, 3) || !batch_ok(qn) || t1 != 3 || !batch_ok(tn) {
            return Some(format!(
                "rotation {:?} and translation {:?} must be [{n} or 1, 3, 3] and [{n} or 1, 3]",
                self.rotation, self.translation
            ));
        }
        source_lenses
            .iter()
            .find(|l| l.size() != (src_w as u32, src_h as u32))
            .map(|l| {
                format!(
                    "a source lens is {:?} pixels but the source image is {src_w}×{src_h}",
                    l.size()
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::projection::rays;
    use svdist_camera::{Camera, RadialPoly};

    fn values(t: Tensor<4>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    fn pattern(c: usize, h: usize, w: usize, device: &Device) -> Tensor<4> {
        let data: Vec<f32> = (0..c * h * w).map(|i| ((i * 7919) % 101) as f32 / 101.0).collect();
        Tensor::from_data(TensorData::new(data, [1, c, h, w]), device)
    }

    #[test]
    fn identity_pose_reproduces_the_source_at_every_valid_pixel() {
        let device = Device::flex();
        let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
            .unwrap()
            .resized(64, 48)
            .unwrap();
        let (ray, ray_valid) = rays(&camera, &device);
        let source = pattern(3, 48, 64, &device);
        let distance = Tensor::<4>::ones([1, 1, 48, 64], &device).mul_scalar(5.0);
        let (rotation, translation) = pose_tensors(&[Pose::IDENTITY], &device);
        let s = synthesise(
            source.clone(),
            &[LensTensor::new(&camera)],
            ray,
            ray_valid.clone(),
            distance,
            rotation,
            translation,
        )
        .unwrap();
        // Bilinear weights at exact pixel centres are 1 and 0: the grid convention matches burn's.
        let (got, want, valid) = (values(s.image), values(source.clone()), values(s.valid));
        let n = 48 * 64;
        for i in 0..n {
            if valid[i] > 0.0 {
                for c in 0..3 {
                    assert!((got[c * n + i] - want[c * n + i]).abs() < 1e-4, "pixel {i}");
                }
            }
        }
        assert_eq!(valid, values(ray_valid));
        assert_eq!(values(warp_nearest(source.clone(), s.grid)), want);
    }

    #[test]
    fn transform_follows_pose_convention() {
        let device = Device::flex();
        let pose = Pose::from_xyzw([0.1, -0.3, 0.2, 0.9], [1.0, -2.0, 0.5]);
        let (r, t) = pose_tensors(&[pose], &device);
        let p = [0.3, -1.2, 4.0];
        let points = Tensor::<1>::from_floats(p.map(|x| x as f32), &device).reshape([1, 3, 1, 1]);
        let got = values(transform(points, r, t));
        let want = pose.transform_point(p.into()).to_array();
        for c in 0..3 {
            assert!((got[c] as f64 - want[c]).abs() < 1e-5, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn bad_shapes_are_errors_not_panics() {
        let device = Device::flex();
        let camera = Camera::new(RadialPoly::WOODSCAPE_FRONT)
            .unwrap()
            .resized(64, 48)
            .unwrap();
        let (ray, ray_valid) = rays(&camera, &device);
        let (rotation, translation) = pose_tensors(&[Pose::IDENTITY], &device);
        let lens = LensTensor::new(&camera);
        let wrong_source = Tensor::<4>::zeros([1, 3, 24, 32], &device);
        let distance = Tensor::<4>::ones([1, 1, 48, 64], &device);
        let r = synthesise(wrong_source, &[lens], ray, ray_valid, distance, rotation, translation);
        assert!(matches!(r, Err(TrainError::Config(_))));
        let points = Tensor::<4>::zeros([2, 3, 4, 4], &device);
        assert!(project_batch(&[lens, lens, lens], points.clone()).is_err());
        assert!(project_batch(&[], points).is_err());
    }
}
