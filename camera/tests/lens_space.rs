//! The lens-space partition: regions, their sampler and its validation.

use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use svdist_camera::*;

/// The nominal lens at the size datasets render lenses at (datasets/src/plan.rs).
fn nominal() -> RadialPoly {
    let mut n = RadialPoly::WOODSCAPE_FRONT;
    (n.width, n.height) = (1280, 966);
    n
}

fn polynomial(camera: &Camera) -> RadialPoly {
    match camera.intrinsics() {
        Intrinsics::RadialPoly(p) => *p,
        other => panic!("not a polynomial: {other:?}"),
    }
}

fn draw(region: LensRegion, seed: u64, i: u64) -> RadialPoly {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i);
    polynomial(&LensSpace::DEFAULT.draw(region, &nominal(), &mut rng).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn every_draw_lies_in_its_region(seed in any::<u64>(), i in 0u64..1 << 20) {
        let space = LensSpace::DEFAULT;
        for region in LensRegion::ALL {
            let lens = draw(region, seed, i);
            prop_assert_eq!(space.region_of(&nominal(), &lens), Some(region), "{:?}", lens);
            let r = space.radius(space.coordinates(&nominal(), &lens));
            match region {
                LensRegion::Train => prop_assert!(r <= 1.0 && !(0.4..=0.6).contains(&r), "r = {}", r),
                LensRegion::Interpolation => prop_assert!((0.4..=0.6).contains(&r), "r = {}", r),
                LensRegion::Extrapolation => prop_assert!((1.3..=1.6).contains(&r), "r = {}", r),
            }
            let n = nominal();
            prop_assert!((lens.cx_offset - n.cx_offset).abs() <= space.principal_offset_px);
            prop_assert!((lens.aspect_ratio / n.aspect_ratio - 1.0).abs() <= space.aspect_ratio);
            prop_assert!(Camera::new(lens).unwrap().covers_image());
        }
    }

    #[test]
    fn coordinates_invert_the_construction(q in prop::array::uniform4(-1.6f64..1.6)) {
        let space = LensSpace::DEFAULT;
        let lens = space.lens_at(&nominal(), q);
        let back = space.coordinates(&nominal(), &lens);
        for (a, b) in q.iter().zip(&back) {
            prop_assert!((a - b).abs() < 1e-9, "{:?} → {:?}", q, back);
        }
        // A lens resized to a network's resolution keeps its coordinates.
        let small = CameraModel::resized(&lens, 320, 241);
        let back = space.coordinates(&nominal(), &small);
        for (a, b) in q.iter().zip(&back) {
            prop_assert!((a - b).abs() < 1e-9, "resized: {:?} → {:?}", q, back);
        }
    }
}

#[test]
fn regions_mean_the_chebyshev_radius_of_q() {
    let space = LensSpace::DEFAULT;
    let n = nominal();
    let focal = |f: f64| RadialPoly {
        k1: n.k1 * (1.0 + f),
        k2: n.k2 * (1.0 + f),
        k3: n.k3 * (1.0 + f),
        k4: n.k4 * (1.0 + f),
        ..n
    };
    assert_eq!(space.region_of(&n, &n), Some(LensRegion::Train));
    let half = focal(0.5 * space.focal_scale);
    assert!((space.radius(space.coordinates(&n, &half)) - 0.5).abs() < 1e-12);
    assert_eq!(space.region_of(&n, &half), Some(LensRegion::Interpolation));
    assert_eq!(
        space.region_of(&n, &focal(-0.5 * space.focal_scale)),
        Some(LensRegion::Interpolation)
    );
    assert_eq!(
        space.region_of(&n, &focal(0.9 * space.focal_scale)),
        Some(LensRegion::Train)
    );
    assert_eq!(
        space.region_of(&n, &focal(1.4 * space.focal_scale)),
        Some(LensRegion::Extrapolation)
    );
    assert_eq!(space.region_of(&n, &focal(1.1 * space.focal_scale)), None);
    assert_eq!(space.region_of(&n, &focal(1.7 * space.focal_scale)), None);
    // The largest |q_i| decides: a shape change alone does too, and a small one does not hide a large one.
    let shape = RadialPoly {
        k3: n.k3 * (1.0 + 1.4 * space.shape_scale),
        ..focal(0.1 * space.focal_scale)
    };
    let shape = RadialPoly {
        k3: shape.k3 * (1.0 + 0.1 * space.focal_scale),
        ..shape
    };
    assert!((space.coordinates(&n, &shape)[2] - 1.4).abs() < 1e-12);
    assert_eq!(space.region_of(&n, &shape), Some(LensRegion::Extrapolation));
    for (r, want) in [
        (0.0, Some(LensRegion::Train)),
        (0.4, Some(LensRegion::Interpolation)),
        (0.6, Some(LensRegion::Interpolation)),
        (1.0, Some(LensRegion::Train)),
        (1.3, Some(LensRegion::Extrapolation)),
        (1.6, Some(LensRegion::Extrapolation)),
        (1.61, None),
        (f64::NAN, None),
    ] {
        assert_eq!(space.region_of_radius(r), want, "r = {r}");
    }
    assert!(space.radius([0.1, f64::NAN, 0.2, 0.0]).is_nan());
}

#[test]
fn validation_names_the_field() {
    assert_eq!(LensSpace::DEFAULT.validate(), Ok(()));
    let field = |space: LensSpace| space.validate().unwrap_err().field;
    let d = LensSpace::DEFAULT;
    for band in [[0.0, 0.5], [0.4, 1.0], [0.6, 0.4], [-0.1, 0.5], [0.5, 1.2]] {
        assert_eq!(
            field(LensSpace {
                interpolation: band,
                ..d
            }),
            "lens_space.interpolation",
            "{band:?}"
        );
    }
    for shell in [[0.9, 1.5], [1.0, 1.5], [1.5, 1.3]] {
        assert_eq!(
            field(LensSpace {
                extrapolation: shell,
                ..d
            }),
            "lens_space.extrapolation",
            "{shell:?}"
        );
    }
    assert_eq!(
        field(LensSpace {
            focal_scale: f64::NAN,
            ..d
        }),
        "lens_space.focal_scale"
    );
    assert_eq!(
        field(LensSpace {
            principal_offset_px: f64::INFINITY,
            ..d
        }),
        "lens_space.principal_offset_px"
    );
    assert_eq!(
        field(LensSpace {
            interpolation: [f64::NAN, 0.5],
            ..d
        }),
        "lens_space.interpolation"
    );
    // ±0.7·1.6 would flip the sign of a coefficient.
    assert_eq!(field(LensSpace { shape_scale: 0.7, ..d }), "lens_space.shape_scale");
    assert_eq!(field(LensSpace { aspect_ratio: 1.0, ..d }), "lens_space.aspect_ratio");
    let bad = LensSpace {
        extrapolation: [0.9, 1.5],
        ..d
    };
    let err = sample_region_lens_sets(4, &bad, LensRegion::Train, 1, &nominal()).unwrap_err();
    assert_eq!(err.field, "lens_space.extrapolation");
}

#[test]
fn sets_are_deterministic_whatever_the_count() {
    let space = LensSpace::DEFAULT;
    let n = nominal();
    for region in LensRegion::ALL {
        let sets = sample_region_lens_sets(8, &space, region, 11, &n).unwrap();
        assert_eq!(sets.len(), 8);
        for (i, s) in sets.iter().enumerate() {
            assert_eq!((s.id, s.camera), (i, CameraName::ALL[i % 4]));
            assert_eq!(space.region_of(&n, &polynomial(&s.lens)), Some(region));
        }
        assert_eq!(sets, sample_region_lens_sets(8, &space, region, 11, &n).unwrap());
        assert_eq!(
            sets[..3],
            sample_region_lens_sets(3, &space, region, 11, &n).unwrap()[..]
        );
        let other = sample_region_lens_sets(8, &space, region, 12, &n).unwrap();
        assert!(sets.iter().zip(&other).all(|(a, b)| a.lens != b.lens));
    }
    // Regions draw from their own streams: the first train and interpolation lenses share nothing.
    let train = sample_region_lens_sets(1, &space, LensRegion::Train, 11, &n).unwrap();
    let interp = sample_region_lens_sets(1, &space, LensRegion::Interpolation, 11, &n).unwrap();
    let (a, b) = (polynomial(&train[0].lens), polynomial(&interp[0].lens));
    assert_ne!(a.cx_offset, b.cx_offset);
}

#[test]
fn a_fixed_seed_gives_a_fixed_first_lens() {
    let sets = sample_region_lens_sets(1, &LensSpace::DEFAULT, LensRegion::Extrapolation, 7, &nominal()).unwrap();
    let first = polynomial(&sets[0].lens);
    // Pinned so that the experiment's lenses never change silently between versions or machines.
    let expected = [
        (first.k1, 241.112_193_204_502_43),
        (first.k2, -28.192_034_129_610_95),
        (first.k3, 42.101_618_036_893_64),
        (first.k4, -4.398_736_913_490_209),
        (first.cx_offset, 0.358_655_483_491_083_34),
        (first.cy_offset, -7.740_332_390_899_518),
        (first.aspect_ratio, 0.999_796_866_124_968_1),
    ];
    for (got, want) in expected {
        assert!((got - want).abs() < 1e-12, "first lens changed: {first:?}");
    }
}

#[test]
fn region_names_round_trip() {
    for r in LensRegion::ALL {
        assert_eq!(r.as_str().parse::<LensRegion>(), Ok(r));
        assert_eq!(r.to_string(), r.as_str());
        assert_eq!(serde_json::to_string(&r).unwrap(), format!("\"{r}\""));
    }
    let err = "test".parse::<LensRegion>().unwrap_err();
    assert!(err.contains("train") && err.contains("interpolation") && err.contains("extrapolation"));
}

#[test]
fn space_reads_from_json_with_defaults() {
    let space: LensSpace = serde_json::from_str(r#"{"focal_scale": 0.1}"#).unwrap();
    assert_eq!(
        space,
        LensSpace {
            focal_scale: 0.1,
            ..LensSpace::default()
        }
    );
    assert!(serde_json::from_str::<LensSpace>(r#"{"focal": 0.1}"#).is_err());
}

#[test]
fn draws_fill_their_regions() {
    let space = LensSpace::DEFAULT;
    let n = nominal();
    // (low edge, high edge) each region's draws must come near: a sampler stuck in part of a
    // region fails this. Uniform in 4-D, r < 0.4 is 2.9 % of the training volume.
    for (region, lo, hi) in [
        (LensRegion::Train, 0.4, 0.9),
        (LensRegion::Interpolation, 0.45, 0.55),
        (LensRegion::Extrapolation, 1.35, 1.55),
    ] {
        let q: Vec<[f64; 4]> = sample_region_lens_sets(400, &space, region, 5, &n)
            .unwrap()
            .iter()
            .map(|s| space.coordinates(&n, &polynomial(&s.lens)))
            .collect();
        let r: Vec<f64> = q.iter().map(|&q| space.radius(q)).collect();
        assert!(r.iter().any(|&r| r < lo), "{region}: no draw below r = {lo}");
        assert!(r.iter().any(|&r| r > hi), "{region}: no draw above r = {hi}");
        for axis in 0..4 {
            assert!(
                q.iter().any(|q| q[axis] > 0.0) && q.iter().any(|q| q[axis] < 0.0),
                "{region}: axis {axis} one-sided"
            );
        }
    }
}
