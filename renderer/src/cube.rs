//! The cube around the camera centre whose faces hold the visibility buffer.

use svdist_camera::Camera;

use crate::settings::RenderSettings;

/// Beyond this angle of incidence a direction can fall on the back face (−z): at the face's
/// corners, where −z equals |x| = |y|, θ = π − atan(√2) ≈ 125.26°.
pub const BACK_FACE_THETA: f64 = 2.186_276_035_465_284;

/// The faces as rows (right, down, forward) in the camera frame: the order and axes of
/// `FACE_RIGHT`, `FACE_DOWN` and `FACE_FORWARD` in shared.wgsl (a test compares them).
pub const FACE_AXES: [[[f64; 3]; 3]; 6] = [
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
    [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]],
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]],
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
    [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
];

/// Whether a sphere (centre in the camera frame, radius) reaches face `f`'s 90° frustum beyond
/// `near`: instances that do not are not drawn into that face. Conservative (a sphere near a
/// frustum corner may pass without touching it); culling only saves raster work, it never
/// changes a texel.
pub fn sphere_reaches_face(f: usize, centre: glam::DVec3, radius: f64, near: f64) -> bool {
    let [right, down, forward] = FACE_AXES[f].map(glam::DVec3::from);
    let (x, y, z) = (right.dot(centre), down.dot(centre), forward.dot(centre));
    // Signed distances to the four side planes |x| = z, |y| = z, positive outside.
    let side = |a: f64| (a - z) * std::f64::consts::FRAC_1_SQRT_2;
    z + radius >= near && [x, -x, y, -y].into_iter().all(|a| side(a) <= radius)
}

/// Faces the lens needs: five when no ray can reach the back face, else six.
pub fn face_count(camera: &Camera) -> u32 {
    if camera.theta_max() < BACK_FACE_THETA { 5 } else { 6 }
}

/// Texels per face side so that the cube's angular pitch at a face centre (2/N rad) is
/// `oversampling` times finer than the lens's finest pitch, 1/max(dρ/dθ) rad per pixel.
pub fn face_size(camera: &Camera, settings: &RenderSettings) -> u32 {
    let model = camera.model();
    let a = camera.affine();
    let scale = a.fx.abs().max(a.fy.abs());
    let t_max = camera.theta_max();
    let steps = 512;
    let h = t_max / steps as f64;
    let density = (0..steps)
        .map(|i| {
            let t = i as f64 * h;
            (model.rho(t + h) - model.rho(t)) / h
        })
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max)
        * scale;
    ((2.0 * density * settings.oversampling).ceil() as u32).clamp(16, settings.max_face_size)
}

#[cfg(test)]
mod tests {
    use super::*;
    use svdist_camera::RadialPoly;

    #[test]
    fn face_axes_match_the_shaders() {
        let wgsl = include_str!("shared.wgsl");
        let rows = |name: &str| -> Vec<[f64; 3]> {
            let at = wgsl.find(&format!("const {name}")).expect(name);
            let body = &wgsl[at..at + wgsl[at..].find(");").unwrap()];
            body.split("vec3(")
                .skip(1)
                .map(|v| {
                    let n: Vec<f64> = v
                        .split(')')
                        .next()
                        .unwrap()
                        .split(',')
                        .map(|x| x.trim().parse().unwrap())
                        .collect();
                    [n[0], n[1], n[2]]
                })
                .collect()
        };
        let (r, d, f) = (rows("FACE_RIGHT"), rows("FACE_DOWN"), rows("FACE_FORWARD"));
        for (i, axes) in FACE_AXES.iter().enumerate() {
            assert_eq!(*axes, [r[i], d[i], f[i]], "face {i}");
        }
    }

    #[test]
    fn spheres_reach_the_faces_they_overlap() {
        use glam::DVec3;
        // Straight ahead, 10 m: only the +Z face, however large the face count.
        let ahead = DVec3::new(0.0, 0.0, 10.0);
        let faces: Vec<usize> = (0..6).filter(|&f| sphere_reaches_face(f, ahead, 0.5, 0.01)).collect();
        assert_eq!(faces, [0]);
        // Across the +Z / +X border (x = z): both faces.
        let border = DVec3::new(5.0, 0.0, 5.0);
        let faces: Vec<usize> = (0..6).filter(|&f| sphere_reaches_face(f, border, 0.1, 0.01)).collect();
        assert_eq!(faces, [0, 1]);
        // Around the camera: every face.
        assert!((0..6).all(|f| sphere_reaches_face(f, DVec3::new(0.2, 0.0, 0.0), 1.0, 0.01)));
        // Behind the near plane of the +Z face, and far enough off its side planes.
        assert!(!sphere_reaches_face(0, DVec3::new(0.0, 0.0, -1.0), 0.5, 0.01));
        assert!(!sphere_reaches_face(0, DVec3::new(10.0, 0.0, 5.0), 1.0, 0.01));
        assert!(sphere_reaches_face(0, DVec3::new(10.0, 0.0, 5.0), 3.6, 0.01));
    }

    #[test]
    fn woodscape_lens_needs_five_faces_at_its_peak_pitch() {
        let cam = Camera::new(RadialPoly::WOODSCAPE_FRONT).unwrap();
        assert!(cam.theta_max() < BACK_FACE_THETA);
        assert_eq!(face_count(&cam), 5);
        // ρ'(θ) = k1 + 2k2θ + 3k3θ² + 4k4θ³ peaks near θ_max at about 555 px/rad.
        let n = face_size(
            &cam,
            &RenderSettings {
                oversampling: 1.0,
                ..Default::default()
            },
        );
        assert!((1080..1130).contains(&n), "{n}");
        assert!((BACK_FACE_THETA - (std::f64::consts::PI - std::f64::consts::SQRT_2.atan())).abs() < 1e-15);
    }
}
