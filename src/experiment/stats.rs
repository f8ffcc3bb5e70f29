//! Means over seeds with their 95 % confidence intervals, and paired differences between two
//! settings run on the same seeds and data.
//!
//! A handful of runs is all an experiment can afford, so the interval uses Student's t with n − 1
//! degrees of freedom rather than the normal's 1.96, which would claim nearly twice the precision
//! at n = 3. Pairing by seed removes the part of the spread that both settings share (the split,
//! the initial weights), which is why a difference can be significant where the two intervals
//! overlap.

/// A mean with its two-sided 95 % confidence interval over n runs (Student's t, n − 1 degrees of
/// freedom).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub mean: f64,
    /// NaN when n < 2: one run says nothing about the spread.
    pub half_width: f64,
    pub n: usize,
}

impl Interval {
    /// The lower end, mean − half-width; NaN where the half-width is (n < 2).
    pub fn low(&self) -> f64 {
        self.mean - self.half_width
    }

    /// The upper end, mean + half-width; NaN where the half-width is (n < 2).
    pub fn high(&self) -> f64 {
        self.mean + self.half_width
    }

    /// Whether the interval excludes zero (for a difference: a significant effect at 95 %). False
    /// when n < 2, and wherever an end is not a number: no evidence is not evidence of an effect.
    pub fn excludes_zero(&self) -> bool {
        self.n >= 2 && (self.low() > 0.0 || self.high() < 0.0)
    }

    /// "0.123 ± 0.045" with `digits` decimals; "0.123" when n == 1 (or the half-width is not a
    /// number); "–" when n == 0, so that an empty cell in a table reads as empty, not as zero.
    pub fn display(&self, digits: usize) -> String {
        if self.n == 0 || self.mean.is_nan() {
            return "–".into();
        }
        if self.n == 1 || !self.half_width.is_finite() {
            return format!("{:.digits$}", self.mean);
        }
        format!("{:.digits$} ± {:.digits$}", self.mean, self.half_width)
    }
}

/// t_{0.975, df} for df = 1..=30, to 6 decimals (df = index + 1).
const T_975: [f64; 30] = [
    12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624, 2.306004, 2.262157, 2.228139, 2.200985,
    2.178813, 2.160369, 2.144787, 2.131450, 2.119905, 2.109816, 2.100922, 2.093024, 2.085963, 2.079614, 2.073873,
    2.068658, 2.063899, 2.059539, 2.055529, 2.051831, 2.048407, 2.045230, 2.042272,
];

/// The standard normal's 0.975 quantile.
const Z_975: f64 = 1.959_963_984_540_054;

/// t_{0.975, df}: the exact table for df = 1..=30, then the Cornish-Fisher expansion of t in
/// powers of 1/df about the normal quantile (Hill 1970, terms to 1/df⁴), which is already within
/// 1e-6 of the exact value at df = 30 and only gets better; NaN for df = 0, which has no t.
pub fn t_critical_95(df: usize) -> f64 {
    match df {
        0 => f64::NAN,
        1..=30 => T_975[df - 1],
        _ => {
            let (z, v) = (Z_975, df as f64);
            let z2 = z * z;
            let g1 = z * (z2 + 1.0) / 4.0;
            let g2 = z * ((5.0 * z2 + 16.0) * z2 + 3.0) / 96.0;
            let g3 = z * (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) / 384.0;
            let g4 = z * ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) / 92160.0;
            z + (g1 + (g2 + (g3 + g4 / v) / v) / v) / v
        }
    }
}

/// Mean and interval of the finite values (non-finite ones, runs that failed or cells with no
/// value, are dropped and not counted); sample s.d. with n − 1; half-width NaN when n < 2, and
/// mean NaN when n == 0.
pub fn mean_interval(values: &[f64]) -> Interval {
    let finite = || values.iter().copied().filter(|v| v.is_finite());
    let n = finite().count();
    if n == 0 {
        return Interval {
            mean: f64::NAN,
            half_width: f64::NAN,
            n,
        };
    }
    let mean = finite().sum::<f64>() / n as f64;
    let half_width = if n < 2 {
        f64::NAN
    } else {
        let var = finite().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        t_critical_95(n - 1) * var.sqrt() / (n as f64).sqrt()
    };
    Interval { mean, half_width, n }
}

/// The paired difference a_i − b_i over pairs where both are finite (same seed, same data): mean
/// and interval of the differences. Pairs are matched by index; where one slice is longer, its
/// extra values have no partner and are left out.
pub fn paired_difference(a: &[f64], b: &[f64]) -> Interval {
    let diffs: Vec<f64> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| x - y)
        .collect();
    mean_interval(&diffs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn t_critical_values_match_the_table() {
        for (df, t) in [
            (1, 12.706),
            (2, 4.303),
            (4, 2.776),
            (30, 2.042),
            (60, 2.000),
            (120, 1.980),
            (1000, 1.962),
        ] {
            assert!(
                close(t_critical_95(df), t, 5e-4),
                "t(0.975, {df}) = {}",
                t_critical_95(df)
            );
        }
        assert!(t_critical_95(0).is_nan());
        // The expansion takes over from the table without a step, and falls towards z.
        assert!(close(t_critical_95(31), 2.039513, 1e-5), "{}", t_critical_95(31));
        assert!(t_critical_95(31) < t_critical_95(30));
        assert!(close(t_critical_95(1_000_000), Z_975, 1e-5));
    }

    #[test]
    fn mean_interval_of_one_two_three() {
        let i = mean_interval(&[1.0, 2.0, 3.0]);
        assert_eq!(i.n, 3);
        assert!(close(i.mean, 2.0, 1e-12));
        // s = 1, so the half-width is t(0.975, 2) / √3.
        assert!(close(i.half_width, 4.302653 / 3f64.sqrt(), 1e-9), "{}", i.half_width);
        assert!(close(i.low(), 2.0 - i.half_width, 1e-12) && close(i.high(), 2.0 + i.half_width, 1e-12));
        // 2 ± 2.48 reaches below zero: three runs this spread do not show the mean is positive.
        assert!(!i.excludes_zero());
        assert!(mean_interval(&[1.0, 1.1, 0.9]).excludes_zero());
    }

    #[test]
    fn non_finite_values_are_dropped_and_not_counted() {
        let i = mean_interval(&[1.0, f64::NAN, 2.0, f64::INFINITY, 3.0, f64::NEG_INFINITY]);
        assert_eq!(i, mean_interval(&[1.0, 2.0, 3.0]));

        let one = mean_interval(&[f64::NAN, 0.5]);
        assert_eq!(one.n, 1);
        assert_eq!(one.mean, 0.5);
        assert!(one.half_width.is_nan() && !one.excludes_zero());

        let none = mean_interval(&[f64::NAN]);
        assert_eq!(none.n, 0);
        assert!(none.mean.is_nan() && none.half_width.is_nan() && !none.excludes_zero());
        assert_eq!(mean_interval(&[]).n, 0);
    }

    #[test]
    fn a_constant_paired_difference_is_exact_and_significant() {
        let d = paired_difference(&[1.0, 2.0, 3.0], &[0.5, 1.5, 2.5]);
        assert_eq!(d.n, 3);
        assert_eq!(d.mean, 0.5);
        assert_eq!(d.half_width, 0.0);
        assert!(d.excludes_zero());
        // The same values unpaired overlap widely: pairing is what makes the effect visible.
        let (a, b) = (mean_interval(&[1.0, 2.0, 3.0]), mean_interval(&[0.5, 1.5, 2.5]));
        assert!(a.low() < b.high());
    }

    #[test]
    fn paired_difference_skips_pairs_with_a_missing_side() {
        let d = paired_difference(&[1.0, f64::NAN, 3.0, 4.0, 9.0], &[0.0, 1.0, f64::INFINITY, 2.0]);
        // Pairs 0 and 3 remain (differences 1 and 2); 9.0 has no partner.
        assert_eq!(d.n, 2);
        assert!(close(d.mean, 1.5, 1e-12));
        // s = √0.5, so the half-width is 12.706 · √0.5 / √2 = 12.706 / 2.
        assert!(close(d.half_width, 12.706205 / 2.0, 1e-9), "{}", d.half_width);
        assert!(!d.excludes_zero());
        // An interval below zero excludes it too.
        assert!(paired_difference(&[0.0, 0.0, 0.0], &[1.0, 1.1, 0.9]).excludes_zero());
    }

    #[test]
    fn display_formats() {
        let i = Interval {
            mean: 0.12345,
            half_width: 0.04512,
            n: 3,
        };
        assert_eq!(i.display(3), "0.123 ± 0.045");
        assert_eq!(i.display(1), "0.1 ± 0.0");
        assert_eq!(mean_interval(&[0.12345]).display(3), "0.123");
        assert_eq!(mean_interval(&[]).display(3), "–");
        assert_eq!(mean_interval(&[1.0, 2.0, 3.0]).display(2), "2.00 ± 2.48");
    }
}
