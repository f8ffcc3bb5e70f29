//! The property suite every projection model must pass, then known values per model.

use glam::{DVec2, DVec3};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use std::f64::consts::{FRAC_PI_2, PI};
use svdist_camera::*;

const W: u32 = 1280;
const H: u32 = 966;

/// One realistic lens of every model ([`svdist_camera::fixtures::every_model`]) and a few more
/// parameter regimes, all 1280×966.
fn lenses() -> Vec<(&'static str, Camera)> {
    let mut list = svdist_camera::fixtures::every_model(W, H);
    let regimes: Vec<(&str, Intrinsics)> = vec![
        (
            "radial_poly/aspect",
            RadialPoly {
                aspect_ratio: 1.03,
                cx_offset: -7.0,
                k2: -20.0,
                ..RadialPoly::WOODSCAPE_FRONT
            }
            .into(),
        ),
        (
            "ucm/xi>1",
            Ucm {
                fx: 1000.0,
                fy: 1000.0,
                cx: 641.3,
                cy: 482.2,
                xi: 1.6,
                width: W,
                height: H,
            }
            .into(),
        ),
    ];
    list.extend(
        regimes
            .into_iter()
            .map(|(n, i)| (n, Camera::new(i).unwrap_or_else(|e| panic!("{n}: {e}")))),
    );
    list
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
}

fn random_pixel(rng: &mut ChaCha8Rng, w: u32, h: u32) -> DVec2 {
    DVec2::new(uniform(rng, -0.5, w as f64 - 0.5), uniform(rng, -0.5, h as f64 - 0.5))
}

/// A direction at incidence θ and azimuth φ, scaled to a point at distance `d`.
fn direction(theta: f64, phi: f64, d: f64) -> DVec3 {
    DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()) * d
}

#[test]
fn pixel_round_trip_within_1e_9_px() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for (name, cam) in lenses() {
        let mut valid = 0;
        for _ in 0..20_000 {
            let px = random_pixel(&mut rng, W, H);
            let Some(ray) = cam.unproject(px) else { continue };
            valid += 1;
            assert!((ray.length() - 1.0).abs() < 1e-12, "{name}: ray not unit at {px}");
            let back = cam
                .project(ray * 7.3)
                .unwrap_or_else(|| panic!("{name}: ray of {px} does not project"));
            assert!((back - px).length() < 1e-9, "{name}: {px} → {back}");
        }
        // Only lenses whose model ends inside the image may lose pixels, and never most of them.
        assert!(valid > 15_000, "{name}: only {valid} of 20000 pixels have rays");
        if cam.covers_image() {
            assert_eq!(valid, 20_000, "{name} covers its image but lost pixels");
        }
    }
}

#[test]
fn point_round_trip_is_parallel() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for (name, cam) in lenses() {
        for _ in 0..5_000 {
            let theta = uniform(&mut rng, 0.0, cam.theta_max() * 0.999_999);
            let p = direction(theta, uniform(&mut rng, -PI, PI), uniform(&mut rng, 0.1, 100.0));
            let px = cam
                .project(p)
                .unwrap_or_else(|| panic!("{name}: θ={theta} inside θ_max has no pixel"));
            let ray = cam
                .unproject(px)
                .unwrap_or_else(|| panic!("{name}: pixel {px} has no ray"));
            let u = p.normalize();
            assert!(
                ray.cross(u).length() < 1e-10 && ray.dot(u) > 0.0,
                "{name}: {p} → {px} → {ray}"
            );
        }
        // On the optical axis.
        let c = cam.project(DVec3::new(0.0, 0.0, 3.0)).unwrap();
        assert!((c - cam.principal_point()).length() < 1e-12, "{name}");
    }
}

#[test]
fn beyond_theta_max_is_none() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (name, cam) in lenses() {
        let t_max = cam.theta_max();
        assert!(t_max > 0.5 && t_max <= PI, "{name}: θ_max {t_max}");
        for _ in 0..1000 {
            let phi = uniform(&mut rng, -PI, PI);
            let beyond = uniform(&mut rng, t_max + 1e-9, PI);
            if beyond < PI {
                assert_eq!(
                    cam.project(direction(beyond, phi, 2.0)),
                    None,
                    "{name}: θ={beyond} > θ_max={t_max}"
                );
            }
            // The pixel just past the edge of the field of view along the same azimuth.
            let rho = cam.model().rho(t_max);
            if rho.is_finite() {
                let a = cam.affine();
                let ab = DVec2::new(phi.cos(), phi.sin()) * rho * (1.0 + 1e-6);
                let px = a.to_pixel(ab);
                assert_eq!(cam.unproject(px), None, "{name}: pixel {px} beyond θ_max has a ray");
            }
        }
        assert_eq!(cam.project(DVec3::new(0.0, 0.0, -1.0)), None, "{name}: straight back");
    }
}

#[test]
fn resize_and_crop_commute_with_projection() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for (name, cam) in lenses() {
        for (w2, h2) in [(640, 483), (1920, 1449), (320, 256)] {
            let small = cam.resized(w2, h2).unwrap();
            let (sx, sy) = (w2 as f64 / W as f64, h2 as f64 / H as f64);
            assert!(
                (small.theta_max() - cam.theta_max()).abs() < 1e-9,
                "{name}: θ_max changed on resize"
            );
            for _ in 0..500 {
                let theta = uniform(&mut rng, 0.0, cam.theta_max() * 0.999);
                let p = direction(theta, uniform(&mut rng, -PI, PI), 5.0);
                let a = cam.project(p).unwrap();
                let b = small.project(p).unwrap();
                let expected = DVec2::new((a.x + 0.5) * sx - 0.5, (a.y + 0.5) * sy - 0.5);
                assert!((b - expected).length() < 1e-9, "{name} @ {w2}×{h2}: {b} vs {expected}");
            }
        }
        let crop = cam.cropped(100, 60, 900, 700).unwrap();
        for _ in 0..500 {
            let theta = uniform(&mut rng, 0.0, crop.theta_max() * 0.999);
            let p = direction(theta, uniform(&mut rng, -PI, PI), 5.0);
            let a = cam.project(p).unwrap();
            let b = crop.project(p).unwrap();
            assert!(
                (b - (a - DVec2::new(100.0, 60.0))).length() < 1e-9,
                "{name} cropped: {b} vs {a}"
            );
        }
    }
}

#[test]
fn woodscape_front_known_values() {
    let cam = Camera::new(RadialPoly::WOODSCAPE_FRONT).unwrap();
    // ρ(π/2) = 339.749·(π/2) − 31.988·(π/2)² + 48.275·(π/2)³ − 7.201·(π/2)⁴
    //        = 533.676481 − 78.927226 + 187.103501 − 43.840179 = 598.012577 px.
    let rho = cam.model().rho(FRAC_PI_2);
    assert!((rho - 598.012_576_6).abs() < 1e-6, "{rho}");
    // Principal point: (1280/2 − 0.5 + 3.942, 966/2 − 0.5 − 3.093) = (643.442, 479.407).
    assert!((cam.principal_point() - DVec2::new(643.442, 479.407)).length() < 1e-12);
    // A point at θ = 90° straight right lands ρ(π/2) right of the principal point.
    let px = cam.project(DVec3::new(1.0, 0.0, 0.0)).unwrap();
    assert!(
        (px - DVec2::new(643.442 + 598.012_576_6, 479.407)).length() < 1e-6,
        "{px}"
    );
    // θ of a pixel 640 px from the principal point, by bisection of ρ(θ) = 640: 1.656040557 rad.
    let t = cam.incidence(cam.principal_point() + DVec2::new(640.0, 0.0)).unwrap();
    assert!((t - 1.656_040_557_3).abs() < 1e-9, "{t}");
    // The corner is within the polynomial's monotonic range, so θ_max is the corner's θ > 90°.
    assert!(cam.covers_image() && cam.theta_max() > FRAC_PI_2);

    // FV's optical axis in the vehicle frame: the third column of R(q), q normalised from
    // (0.5942, −0.5879, 0.3873, −0.3890) (norm 1.0000112):
    // (2(xz + wy), 2(yz − wx), 1 − 2(x² + y²)) = (0.917633, 0.006900, −0.397369): forward, 23.4° down.
    let fv = Mount::nominal(CameraName::FV).pose();
    let axis = fv.transform_vector(DVec3::Z);
    assert!(
        (axis - DVec3::new(0.917_633_0, 0.006_900_1, -0.397_368_9)).length() < 1e-6,
        "{axis}"
    );
    let pitch = (-axis.z).atan2(axis.x.hypot(axis.y)).to_degrees();
    assert!((pitch - 23.4138).abs() < 1e-3, "{pitch}");
}

#[test]
fn pinhole_and_stereographic_closed_forms() {
    let pin = Camera::new(Pinhole {
        fx: 600.0,
        fy: 500.0,
        cx: 320.0,
        cy: 240.0,
        width: 640,
        height: 480,
    })
    .unwrap();
    // u = fx·x/z + cx = 600·1/4 + 320 = 470; v = 500·2/4 + 240 = 490.
    assert_eq!(pin.project(DVec3::new(1.0, 2.0, 4.0)), Some(DVec2::new(470.0, 490.0)));
    // θ_max is the far corner: (−0.5 − 320)/600, (−0.5 − 240)/500 → atan(√(0.534167² + 0.481²)).
    let r = (320.5f64 / 600.0).hypot(240.5 / 500.0);
    assert!((pin.theta_max() - r.atan()).abs() < 1e-12);
    // Horizontal field of view: atan(320.5/600) + atan(319.5/600).
    let fov = pin.field_of_view();
    assert!((fov.horizontal - ((320.5f64 / 600.0).atan() + (319.5f64 / 600.0).atan())).abs() < 1e-12);

    let st = Camera::new(Stereographic {
        fx: 250.0,
        fy: 250.0,
        cx: 640.0,
        cy: 480.0,
        width: 1280,
        height: 960,
    })
    .unwrap();
    // A point at θ = 60° along +x: u = cx + 2f·tan(30°) = 640 + 500/√3.
    let px = st.project(direction(PI / 3.0, 0.0, 3.0)).unwrap();
    assert!(
        (px - DVec2::new(640.0 + 500.0 / 3f64.sqrt(), 480.0)).length() < 1e-9,
        "{px}"
    );
}

#[test]
fn ucm_with_zero_xi_is_a_pinhole_and_limits_are_analytic() {
    let ucm = Camera::new(Ucm {
        fx: 400.0,
        fy: 400.0,
        cx: 320.0,
        cy: 240.0,
        xi: 0.0,
        width: 640,
        height: 480,
    })
    .unwrap();
    let pin = Camera::new(Pinhole {
        fx: 400.0,
        fy: 400.0,
        cx: 320.0,
        cy: 240.0,
        width: 640,
        height: 480,
    })
    .unwrap();
    let p = DVec3::new(0.3, -0.7, 2.0);
    assert!((ucm.project(p).unwrap() - pin.project(p).unwrap()).length() < 1e-12);
    // ξ = 1.6: ρ peaks at cos θ = −1/ξ.
    let u = Ucm {
        fx: 1.0,
        fy: 1.0,
        cx: 0.0,
        cy: 0.0,
        xi: 1.6,
        width: 10_000,
        height: 10_000,
    };
    assert!((u.theta_limit() - (-1.0f64 / 1.6).acos()).abs() < 1e-15);
    // Double sphere with α = 0.5, ξ = 0 is stereographic-like: w1 = 1, w2 = 1 → θ_limit = π.
    let ds = DoubleSphere {
        fx: 1.0,
        fy: 1.0,
        cx: 0.0,
        cy: 0.0,
        xi: 0.0,
        alpha: 0.5,
        width: 10,
        height: 10,
    };
    assert!((ds.theta_limit() - PI).abs() < 1e-12);
}

#[test]
fn a_polynomial_that_does_not_increase_at_zero_is_rejected() {
    let err = Camera::new(RadialPoly {
        k1: -1.0,
        ..RadialPoly::WOODSCAPE_FRONT
    })
    .unwrap_err();
    assert_eq!(err.field, "k1");
    let err = Camera::new(RadialPoly {
        k3: f64::NAN,
        ..RadialPoly::WOODSCAPE_FRONT
    })
    .unwrap_err();
    assert_eq!(err.field, "k3");
    // A polynomial that turns back inside the image: θ_max is where it stops increasing.
    let bent = Camera::new(RadialPoly {
        k4: -60.0,
        ..RadialPoly::WOODSCAPE_FRONT
    })
    .unwrap();
    assert!(!bent.covers_image());
    let m = bent.model();
    let t = bent.theta_max();
    assert!(m.rho(t + 1e-4) < m.rho(t) + 1e-3, "θ_max {t} is not the turning point");
}

#[test]
fn ray_table_matches_unproject() {
    let cam = Camera::new(RadialPoly::WOODSCAPE_FRONT)
        .unwrap()
        .resized(320, 241)
        .unwrap();
    let table = RayTable::new(&cam);
    assert_eq!(table.rays.len(), 320 * 241);
    assert_eq!(table.valid_count(), 320 * 241);
    let r = table.get(17, 200).unwrap();
    let exact = cam.unproject(DVec2::new(17.0, 200.0)).unwrap();
    assert!((DVec3::new(r[0] as f64, r[1] as f64, r[2] as f64) - exact).length() < 1e-6);
    // A lens that ends inside the image leaves its corners without rays.
    let bent = Camera::new(RadialPoly {
        k4: -60.0,
        ..RadialPoly::WOODSCAPE_FRONT
    })
    .unwrap();
    let t = RayTable::new(&bent);
    assert!(t.get(0, 0).is_none() && t.get(640, 483).is_some());
}

#[test]
fn ray_channels_are_the_exact_unit_rays_of_pixel_centres() {
    for (name, cam) in lenses() {
        // Small, so that every pixel is checked.
        let cam = cam.resized(160, 121).unwrap();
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
    // A lens whose polynomial turns over inside its image: the corners are beyond θ_max.
    let bent = Camera::new(
        RadialPoly {
            k4: -60.0,
            ..RadialPoly::WOODSCAPE_FRONT
        }
        .resized(160, 121),
    )
    .unwrap();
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

#[test]
fn every_model_is_rebuilt_from_its_declared_parameters() {
    let every = svdist_camera::fixtures::every_model(W, H);
    assert_eq!(
        every.iter().map(|(name, _)| *name).collect::<Vec<_>>(),
        Intrinsics::model_names(),
        "the fixture has one lens of every model, in the enum's order"
    );
    for (name, cam) in lenses() {
        let m = cam.model();
        let values = m.parameters();
        let (w, h) = m.size();
        let back = Intrinsics::from_named_parameters(m.model_name(), w, h, |key| {
            values.iter().find(|(k, _)| *k == key).map(|&(_, v)| v).ok_or(key)
        })
        .unwrap_or_else(|| panic!("{name}: no model is called {}", m.model_name()));
        assert_eq!(back.as_ref(), Ok(cam.intrinsics()), "{name}");
    }
    assert_eq!(
        Intrinsics::from_named_parameters("fisheye", 1, 1, |_| Ok::<f64, ()>(0.0)),
        None
    );
}
