//! The randomised lens sampler.

use svdist_camera::*;

fn polynomial(set: &LensSet) -> RadialPoly {
    match set.lens.intrinsics() {
        Intrinsics::RadialPoly(p) => *p,
        other => panic!("not a polynomial: {other:?}"),
    }
}

#[test]
fn fixed_seed_gives_a_fixed_first_lens() {
    let sets = sample_lens_sets(12, &Spread::WOODSCAPE, 7, &RadialPoly::WOODSCAPE_FRONT).unwrap();
    let first = polynomial(&sets[0]);
    // Pinned so that a dataset's lenses never change silently between versions or machines.
    let expected = [
        (first.k1, 332.773_193_969_999_5),
        (first.k2, -30.290_985_230_911_836),
        (first.k3, 48.249_701_683_940_24),
        (first.k4, -7.213_071_360_001_889),
        (first.cx_offset, 5.157_108_183_411_41),
        (first.cy_offset, -4.780_627_573_094_49),
        (first.aspect_ratio, 0.997_498_357_160_820_7),
    ];
    for (got, want) in expected {
        assert!((got - want).abs() < 1e-12, "first lens changed: {first:?}");
    }
    assert_eq!(sets[0].camera, CameraName::FV);
}

#[test]
fn sets_are_valid_tied_to_poses_and_deterministic() {
    for spread in [Spread::WOODSCAPE, Spread::WIDE] {
        let sets = sample_lens_sets(12, &spread, 3, &RadialPoly::WOODSCAPE_FRONT).unwrap();
        assert_eq!(sets.len(), 12);
        for name in CameraName::ALL {
            assert_eq!(sets.iter().filter(|s| s.camera == name).count(), 3, "{name}");
        }
        for s in &sets {
            assert!(s.lens.covers_image(), "lens {} is not monotonic over its image", s.id);
            let p = polynomial(s);
            let n = RadialPoly::WOODSCAPE_FRONT;
            assert!((p.k1 / n.k1 - 1.0).abs() <= spread.focal_scale + 1e-12);
            assert!((p.cx_offset - n.cx_offset).abs() <= spread.principal_offset_px);
        }
        assert_eq!(
            sets,
            sample_lens_sets(12, &spread, 3, &RadialPoly::WOODSCAPE_FRONT).unwrap()
        );
        // Set i does not depend on how many sets are drawn.
        assert_eq!(
            sets[..5],
            sample_lens_sets(5, &spread, 3, &RadialPoly::WOODSCAPE_FRONT).unwrap()[..]
        );
        let other = sample_lens_sets(12, &spread, 4, &RadialPoly::WOODSCAPE_FRONT).unwrap();
        assert!(sets.iter().zip(&other).all(|(a, b)| a.lens != b.lens));
    }
    // The wide spread really is wider: its focal lengths range over more than the woodscape one allows.
    let wide = sample_lens_sets(12, &Spread::WIDE, 3, &RadialPoly::WOODSCAPE_FRONT).unwrap();
    let k1: Vec<f64> = wide
        .iter()
        .map(|s| polynomial(s).k1 / RadialPoly::WOODSCAPE_FRONT.k1)
        .collect();
    let range = k1.iter().cloned().fold(f64::MIN, f64::max) - k1.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        range > 2.0 * Spread::WOODSCAPE.focal_scale,
        "wide spread k1 range {range}"
    );
}

#[test]
fn an_impossible_spread_is_an_error() {
    // Around a lens that turns back inside its image, a narrow spread never reaches a monotonic one.
    let bent = RadialPoly {
        k4: -60.0,
        ..RadialPoly::WOODSCAPE_FRONT
    };
    let err = sample_lens_sets(12, &Spread::WOODSCAPE, 0, &bent).unwrap_err();
    assert!(err.to_string().contains("monotonic"), "{err}");
    let negative = Spread {
        principal_offset_px: -1.0,
        ..Spread::WOODSCAPE
    };
    let err = sample_lens_sets(12, &negative, 0, &RadialPoly::WOODSCAPE_FRONT).unwrap_err();
    assert_eq!(err.field, "spread.principal_offset_px");
}
