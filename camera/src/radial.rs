//! Numerical tools for radial functions that have no closed-form inverse (the WoodScape
//! polynomial, Kannala–Brandt): where ρ stops increasing, and ρ → θ by safeguarded Newton.

/// Largest θ considered by any model: rays at θ = π point straight backwards.
pub const THETA_CAP: f64 = std::f64::consts::PI;

/// The first θ in (0, `upper`] where `derivative` stops being positive, or `upper`.
/// Scans on a fine grid, then bisects the sign change to full precision.
pub fn first_stationary_point(derivative: impl Fn(f64) -> f64, upper: f64) -> f64 {
    const STEPS: usize = 4096;
    let step = upper / STEPS as f64;
    let mut lo = 0.0;
    for i in 1..=STEPS {
        let hi = i as f64 * step;
        let d = derivative(hi);
        if d.is_nan() || d <= 0.0 {
            let mut hi = hi;
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if derivative(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return lo;
        }
        lo = hi;
    }
    upper
}

/// Solves ρ(θ) = `target` for θ ∈ [0, `theta_hi`], where ρ is strictly increasing with ρ(0) = 0.
/// Newton from `guess`, falling back to bisection whenever a step would leave the bracket.
/// Returns `None` if `target` lies beyond ρ(theta_hi).
pub fn invert_increasing(
    rho: impl Fn(f64) -> f64,
    drho: impl Fn(f64) -> f64,
    target: f64,
    theta_hi: f64,
    guess: f64,
) -> Option<f64> {
    if target < 0.0 || !target.is_finite() {
        return None;
    }
    if target == 0.0 {
        return Some(0.0);
    }
    let top = rho(theta_hi);
    if target > top {
        return None;
    }
    if target == top {
        return Some(theta_hi);
    }
    let (mut lo, mut hi) = (0.0, theta_hi);
    let mut theta = guess.clamp(0.0, theta_hi);
    for _ in 0..100 {
        let f = rho(theta) - target;
        if f == 0.0 {
            return Some(theta);
        }
        if f < 0.0 {
            lo = theta;
        } else {
            hi = theta;
        }
        let d = drho(theta);
        let newton = theta - f / d;
        let next = if d > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - theta).abs() <= 1e-16 * theta.max(1.0) || hi - lo <= f64::EPSILON * hi {
            return Some(next);
        }
        theta = next;
    }
    Some(theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stationary_point_of_a_cubic() {
        // ρ = θ − θ³/3 has ρ' = 1 − θ², zero at θ = 1.
        let t = first_stationary_point(|t| 1.0 - t * t, THETA_CAP);
        assert!((t - 1.0).abs() < 1e-14, "{t}");
        assert_eq!(first_stationary_point(|_| 1.0, 2.0), 2.0);
    }

    #[test]
    fn inverts_to_full_precision_and_refuses_out_of_range() {
        let rho = |t: f64| 2.0 * t + 0.5 * t * t * t;
        let drho = |t: f64| 2.0 + 1.5 * t * t;
        for &t in &[1e-9, 0.1, 0.7, 1.3, 2.9] {
            let back = invert_increasing(rho, drho, rho(t), 3.0, 0.0).unwrap();
            assert!((back - t).abs() < 1e-14, "{t} → {back}");
        }
        assert_eq!(invert_increasing(rho, drho, rho(3.0) + 1e-9, 3.0, 1.0), None);
        assert_eq!(invert_increasing(rho, drho, -1.0, 3.0, 1.0), None);
    }
}
