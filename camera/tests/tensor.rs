//! C_t against hand-computed values.

use glam::DVec2;
use svdist_camera::*;

const CC_X: usize = 0;
const CC_Y: usize = 1;
const A_X: usize = 2;
const A_Y: usize = 3;
const NC_X: usize = 4;
const NC_Y: usize = 5;

fn close(a: f32, b: f64, tol: f64) -> bool {
    (a as f64 - b).abs() <= tol
}

#[test]
fn fisheye_tensor_at_principal_point_and_corners() {
    // Offsets of 0.5 put the principal point on the centre of pixel (640, 483).
    let lens = RadialPoly {
        cx_offset: 0.5,
        cy_offset: 0.5,
        ..RadialPoly::WOODSCAPE_FRONT
    };
    let cam = Camera::new(lens).unwrap();
    assert_eq!(cam.principal_point(), DVec2::new(640.0, 483.0));
    let ct = CameraTensor::new(&cam);
    assert_eq!((ct.width, ct.height, ct.data.len()), (1280, 966, 6 * 1280 * 966));
    for c in [CC_X, CC_Y, A_X, A_Y] {
        assert_eq!(ct.at(c, 640, 483), 0.0, "channel {c} at the principal point");
    }
    // nc at the principal point: 2·640/1279 − 1 and 2·483/965 − 1.
    assert!(close(ct.at(NC_X, 640, 483), 2.0 * 640.0 / 1279.0 - 1.0, 1e-7));
    assert!(close(ct.at(NC_Y, 640, 483), 2.0 * 483.0 / 965.0 - 1.0, 1e-7));
    // Top-left pixel (0, 0): cc = (−640, −483)/256; a_x = −θ(ρ = 640), a_y = −θ(ρ = 483), where θ
    // solves 339.749θ − 31.988θ² + 48.275θ³ − 7.201θ⁴ = ρ (by bisection: 1.6560406, 1.3224868).
    assert!(close(ct.at(CC_X, 0, 0), -640.0 / 256.0, 1e-7));
    assert!(close(ct.at(CC_Y, 0, 0), -483.0 / 256.0, 1e-7));
    assert!(close(ct.at(A_X, 0, 0), -1.656_040_557, 1e-6));
    assert!(close(ct.at(A_Y, 0, 0), -1.322_486_815, 1e-6));
    assert_eq!((ct.at(NC_X, 0, 0), ct.at(NC_Y, 0, 0)), (-1.0, -1.0));
    // Bottom-right pixel (1279, 965): cc = (639, 482)/256; nc = (1, 1).
    assert!(close(ct.at(CC_X, 1279, 965), 639.0 / 256.0, 1e-7));
    assert!(close(ct.at(CC_Y, 1279, 965), 482.0 / 256.0, 1e-7));
    assert_eq!((ct.at(NC_X, 1279, 965), ct.at(NC_Y, 1279, 965)), (1.0, 1.0));
    // a_x depends only on the column: the same in every row.
    assert_eq!(ct.at(A_X, 100, 0), ct.at(A_X, 100, 900));
}

#[test]
fn pinhole_tensor_is_atan_of_cc_over_f_at_any_resolution() {
    let cam = Camera::new(Pinhole {
        fx: 600.0,
        fy: 500.0,
        cx: 640.0,
        cy: 480.0,
        width: 1280,
        height: 960,
    })
    .unwrap();
    // The paper's pinhole equation: a = atan(cc / f).
    let ct = CameraTensor::new(&cam);
    assert!(close(ct.at(A_X, 0, 0), (-640.0f64 / 600.0).atan(), 1e-6));
    assert!(close(ct.at(A_Y, 1279, 959), (479.0f64 / 500.0).atan(), 1e-6));
    // At 320×240 (scale 1/4): fx' = 150, cx' = (640 + 0.5)/4 − 0.5 = 159.625, fy' = 125, cy' = 119.625.
    let small = CameraTensor::at_size(&cam, 320, 240).unwrap();
    assert_eq!(small.data.len(), 6 * 320 * 240);
    assert!(close(small.at(CC_X, 0, 0), -159.625 / 256.0, 1e-7));
    assert!(close(small.at(A_X, 0, 0), (-159.625f64 / 150.0).atan(), 1e-6));
    assert!(close(
        small.at(A_Y, 0, 239),
        ((239.0 - 119.625f64) / 125.0).atan(),
        1e-6
    ));
    assert!(close(
        small.at(A_X, 319, 5),
        ((319.0 - 159.625f64) / 150.0).atan(),
        1e-6
    ));
    assert_eq!(small.at(NC_X, 319, 0), 1.0);
}

/// θ with 339.749θ − 31.988θ² + 48.275θ³ − 7.201θ⁴ = ρ (WoodScape's front lens), by bisection.
fn woodscape_theta(rho: f64) -> f64 {
    let poly = |t: f64| 339.749 * t - 31.988 * t * t + 48.275 * t.powi(3) - 7.201 * t.powi(4);
    let (mut lo, mut hi) = (0.0, 2.5);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if poly(mid) < rho { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// The paper's C_t (`CameraTensor::paper`): at (w+1)×(h+1) its maps are the paper's samples
/// j − c_x over j = 0..w exactly, with c_x in the paper's 0..w convention (svdist's pixel-centre
/// c_x + ½); the angle maps are the non-negative θ at ρ = |cc| along each axis, the aspect ratio
/// left out of a_y; and a feature map at 1/16 of the input still holds input pixels.
#[test]
fn paper_tensor_follows_the_papers_equations() {
    let lens = RadialPoly {
        cx_offset: 0.5,
        cy_offset: 0.5,
        aspect_ratio: 1.1,
        ..RadialPoly::WOODSCAPE_FRONT
    };
    let cam = Camera::new(lens).unwrap();
    assert_eq!(cam.principal_point(), DVec2::new(640.0, 483.0));
    let t = CameraTensor::paper(&cam, 1281, 967);
    assert!(close(t.at(CC_X, 0, 5), -640.5, 1e-4));
    assert!(close(t.at(CC_X, 1280, 5), 639.5, 1e-4));
    assert!(close(t.at(CC_Y, 5, 0), -483.5, 1e-4));
    assert!(close(t.at(CC_Y, 5, 966), 482.5, 1e-4));
    assert!(close(t.at(NC_X, 0, 5), -1.0, 1e-6) && close(t.at(NC_X, 1280, 5), 1.0, 1e-6));
    assert!(close(t.at(NC_Y, 5, 0), -1.0, 1e-6) && close(t.at(NC_Y, 5, 966), 1.0, 1e-6));
    for (u, rho) in [(0, 640.5), (640, 0.5), (1280, 639.5)] {
        assert!(
            close(t.at(A_X, u, 7), woodscape_theta(rho), 1e-5),
            "a_x at {u}: {}",
            t.at(A_X, u, 7)
        );
    }
    // ρ = |cc_y| as the paper sets it (x_I = 0, y_I = cc_y), not divided by the aspect ratio.
    assert!(close(t.at(A_Y, 9, 0), woodscape_theta(483.5), 1e-5));
    assert!((0..t.data.len() / 6).all(|i| t.channel(A_X)[i] >= 0.0 && t.channel(A_Y)[i] >= 0.0));

    // 80×60 (1/16): bilinear with half-pixel centres from the 1281-sample map: still pixels of
    // the 1280-wide input, from about −632 to 632, where svdist's own C_t would span ±2.5.
    let small = CameraTensor::paper(&cam, 80, 60);
    for u in 0..80 {
        let src = ((u as f64 + 0.5) * 1281.0 / 80.0 - 0.5).clamp(0.0, 1280.0);
        assert!(close(small.at(CC_X, u, 3), src - 640.5, 1e-3), "cc_x at {u}");
    }
    assert!(small.at(CC_X, 0, 0) < -630.0 && small.at(CC_X, 79, 0) > 630.0);
}
