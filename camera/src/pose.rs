//! Rigid transforms. A `Pose` maps points from a child frame into its parent frame:
//! `p_parent = rotation · p_child + translation`. A camera's extrinsic is the pose of the camera
//! frame (OpenCV: x right, y down, z forward) in the vehicle frame (ISO 8855: x forward, y left,
//! z up), exactly as WoodScape's calibration files store it.

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Unit quaternion, child → parent.
    pub rotation: DQuat,
    /// Origin of the child frame in the parent frame, metres.
    pub translation: DVec3,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    pub fn new(rotation: DQuat, translation: DVec3) -> Self {
        Self {
            rotation: rotation.normalize(),
            translation,
        }
    }

    /// From WoodScape's extrinsic fields: quaternion in (x, y, z, w) order, translation in metres.
    pub fn from_xyzw(q: [f64; 4], t: [f64; 3]) -> Self {
        Self::new(DQuat::from_xyzw(q[0], q[1], q[2], q[3]), DVec3::from(t))
    }

    /// The quaternion in WoodScape's (x, y, z, w) order.
    pub fn quaternion_xyzw(&self) -> [f64; 4] {
        let q = self.rotation;
        [q.x, q.y, q.z, q.w]
    }

    /// A camera looking along `forward` (parent frame) with the image's right edge towards `right`;
    /// `right` is made orthogonal to `forward`. Camera axes: x = right, y = forward × right (down
    /// for a level camera), z = forward.
    pub fn looking(translation: DVec3, forward: DVec3, right: DVec3) -> Self {
        let z = forward.normalize();
        let x = (right - z * right.dot(z)).normalize();
        let y = z.cross(x);
        Self::new(DQuat::from_mat3(&DMat3::from_cols(x, y, z)), translation)
    }

    pub fn rotation_matrix(&self) -> DMat3 {
        DMat3::from_quat(self.rotation)
    }

    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    pub fn transform_vector(&self, v: DVec3) -> DVec3 {
        self.rotation * v
    }

    pub fn inverse(&self) -> Pose {
        let r = self.rotation.conjugate();
        Pose {
            rotation: r,
            translation: -(r * self.translation),
        }
    }

    /// `a.compose(&b)` maps points of b's child frame into a's parent frame: first b, then a.
    pub fn compose(&self, child: &Pose) -> Pose {
        Pose {
            rotation: (self.rotation * child.rotation).normalize(),
            translation: self.rotation * child.translation + self.translation,
        }
    }

    /// Column-major 4×4 matrix (glTF, wgpu).
    pub fn to_mat4(&self) -> glam::DMat4 {
        glam::DMat4::from_rotation_translation(self.rotation, self.translation)
    }
}

impl std::ops::Mul for Pose {
    type Output = Pose;
    fn mul(self, rhs: Pose) -> Pose {
        self.compose(&rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_undoes_and_compose_chains() {
        let a = Pose::new(
            DQuat::from_euler(glam::EulerRot::ZYX, 0.3, -0.2, 1.1),
            DVec3::new(1.0, -2.0, 0.5),
        );
        let b = Pose::new(DQuat::from_rotation_z(0.7), DVec3::new(0.0, 3.0, -1.0));
        let p = DVec3::new(0.25, -4.0, 9.0);
        assert!((a.inverse().transform_point(a.transform_point(p)) - p).length() < 1e-12);
        let chained = a.transform_point(b.transform_point(p));
        assert!(((a * b).transform_point(p) - chained).length() < 1e-12);
    }

    #[test]
    fn looking_builds_opencv_axes() {
        // Level camera looking along vehicle +x, image right = vehicle −y: image down must be −z.
        let pose = Pose::looking(DVec3::ZERO, DVec3::X, -DVec3::Y);
        let down = pose.transform_vector(DVec3::Y);
        assert!((down - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        assert!((pose.transform_vector(DVec3::Z) - DVec3::X).length() < 1e-12);
    }
}
