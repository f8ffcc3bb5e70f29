//! The pose network: a target frame, a source frame and C_t → the 6-DoF relative pose T_{t→t'}
//! that maps points of the target camera frame into the source camera frame (the convention of
//! the datasets reader's `camera_to_neighbour`). SVDistNet feeds C_t to the pose encoder too.
//! Metric scale comes from the ego speed (FisheyeDistanceNet's scale recovery): the predicted
//! translation is rescaled to the distance the vehicle travelled between the two frames.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::prelude::*;

use crate::camera_input::CameraTensors;
use crate::encoder::{ResnetEncoder, widths};

/// monodepth2's output scale: the raw outputs are small, so that an untrained network predicts
/// almost no motion rather than a random large one.
const OUTPUT_SCALE: f64 = 0.01;

#[derive(Module, Debug)]
pub struct PoseNet {
    encoder: ResnetEncoder,
    head: Conv2d,
    camera_tensor: bool,
}

/// A batch of rigid transforms: p' = R·p + t.
#[derive(Clone, Debug)]
pub struct RelativePose {
    /// `[n, 3, 3]`.
    pub rotation: Tensor<3>,
    /// `[n, 3]`.
    pub translation: Tensor<2>,
}

impl PoseNet {
    pub fn new(base: usize, camera_tensor: bool, device: &Device) -> Self {
        PoseNet {
            encoder: ResnetEncoder::new(6, base, [1, 1, 1, 1], device),
            head: Conv2dConfig::new([widths(base)[4], 6], [1, 1]).init(device),
            camera_tensor,
        }
    }

    /// `target`, `source`: `[n, 3, h, w]`, normalised.
    pub fn forward(&self, target: Tensor<4>, source: Tensor<4>, ct: &CameraTensors) -> RelativePose {
        let ct = if self.camera_tensor {
            ct.clone()
        } else {
            ct.clone().map(|t| t.zeros_like())
        };
        let features = self.encoder.forward(Tensor::cat(vec![target, source], 1), &ct);
        let out = self
            .head
            .forward(features[4].clone())
            .mean_dims(&[2, 3])
            .mul_scalar(OUTPUT_SCALE);
        let [n, _, _, _] = out.dims();
        let out: Tensor<2> = out.reshape([n, 6]);
        RelativePose {
            rotation: rotation_from_axis_angle(out.clone().slice([0..n, 0..3])),
            translation: out.slice([0..n, 3..6]),
        }
    }
}

/// Rodrigues' formula, R = I + sin θ·K + (1 − cos θ)·K², for axis-angle vectors ω `[n, 3]`
/// (θ = |ω|, K the cross-product matrix of ω/θ). A tiny ε under the root keeps θ = 0
/// differentiable.
pub fn rotation_from_axis_angle(omega: Tensor<2>) -> Tensor<3> {
    let [n, _] = omega.dims();
    let device = omega.device();
    let theta = omega.clone().square().sum_dim(1).add_scalar(1e-12).sqrt();
    let axis = omega / theta.clone();
    let k = |i: usize| axis.clone().slice([0..n, i..i + 1]);
    let (x, y, z) = (k(0), k(1), k(2));
    let zero = Tensor::<2>::zeros([n, 1], &device);
    let cross: Tensor<3> = Tensor::cat(
        vec![
            zero.clone(),
            z.clone().neg(),
            y.clone(),
            z,
            zero.clone(),
            x.clone().neg(),
            y.neg(),
            x,
            zero,
        ],
        1,
    )
    .reshape([n, 3, 3]);
    let eye = Tensor::<2>::eye(3, &device).unsqueeze::<3>().repeat_dim(0, n);
    let s = theta.clone().sin().reshape([n, 1, 1]);
    let c = theta.cos().reshape([n, 1, 1]).neg().add_scalar(1.0);
    eye + cross.clone() * s + cross.clone().matmul(cross) * c
}

/// Rescales each predicted translation to a known length (metres travelled, from the ego speed
/// and the frames' timestamps), so that distance comes out metric.
pub fn scale_translation(translation: Tensor<2>, length: Tensor<1>) -> Tensor<2> {
    let [n, _] = translation.dims();
    let norm = translation.clone().square().sum_dim(1).add_scalar(1e-12).sqrt();
    translation / norm * length.reshape([n, 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn rodrigues_matches_a_rotation_about_z() {
        let device = Device::flex();
        let a = 0.3f32;
        let r = values(rotation_from_axis_angle(Tensor::from_floats([[0.0, 0.0, a]], &device)));
        let want = [a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0];
        for (g, w) in r.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{r:?}");
        }
        // ω = 0 is the identity, with no NaN.
        let r0 = values(rotation_from_axis_angle(Tensor::zeros([1, 3], &device)));
        assert_eq!(r0, [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn rodrigues_gives_orthonormal_matrices() {
        let device = Device::flex();
        let omega = Tensor::<2>::from_floats([[0.4, -1.2, 0.7], [0.01, 0.02, -0.03]], &device);
        let r = rotation_from_axis_angle(omega);
        let rtr = values(r.clone().swap_dims(1, 2).matmul(r));
        for m in rtr.chunks(9) {
            for (i, v) in m.iter().enumerate() {
                let want = if i % 4 == 0 { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 1e-5, "RᵀR = {m:?}");
            }
        }
    }

    #[test]
    fn translation_takes_the_travelled_length() {
        let device = Device::flex();
        let t = scale_translation(
            Tensor::from_floats([[0.0, 0.0, 0.02], [0.03, 0.0, 0.04]], &device),
            Tensor::from_floats([1.5, 10.0], &device),
        );
        let v = values(t);
        let want = [0.0, 0.0, 1.5, 6.0, 0.0, 8.0];
        for (g, w) in v.iter().zip(want) {
            assert!((g - w).abs() < 1e-5, "{v:?}");
        }
    }

    #[test]
    fn pose_sees_the_camera_tensor_only_when_switched_on() {
        let device = Device::flex();
        let img = Tensor::<4>::ones([1, 3, 64, 64], &device);
        let ct =
            |v: f32| -> CameraTensors { std::array::from_fn(|k| Tensor::full([1, 6, 64 >> k, 64 >> k], v, &device)) };
        for (on, differs) in [(true, true), (false, false)] {
            let net = PoseNet::new(8, on, &device);
            let a = values(net.forward(img.clone(), img.clone(), &ct(0.0)).translation);
            let b = values(net.forward(img.clone(), img.clone(), &ct(1.0)).translation);
            assert_eq!(a != b, differs, "camera tensor {on}");
        }
    }
}
