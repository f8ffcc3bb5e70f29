//! The cube around the camera centre whose faces hold the visibility buffer.

use svdist_camera::Camera;

use crate::settings::RenderSettings;

/// Beyond this angle of incidence a direction can fall on the back face (−z): at the face's
/// corners, where −z equals |x| = |y|, θ = π − atan(√2) ≈ 125.26°.
pub const BACK_FACE_THETA: f64 = 2.186_276_035_465_284;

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
