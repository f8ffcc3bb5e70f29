//! The standard distance metrics (Eigen et al.; monodepth's evaluation), on valid pixels with the
//! ground truth capped: 40 m for fisheye, 80 m for pinhole. Computed per image, then averaged.

use serde::{Deserialize, Serialize};

/// The cap the paper evaluates fisheye distance at.
pub const FISHEYE_CAP: f32 = 40.0;
/// The usual cap for pinhole depth (KITTI).
pub const PINHOLE_CAP: f32 = 80.0;
/// Nothing nearer counts (the network's lower bound).
pub const MIN_EVAL_DISTANCE: f32 = 0.1;

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DistanceMetrics {
    pub abs_rel: f64,
    pub sq_rel: f64,
    pub rmse: f64,
    pub rmse_log: f64,
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    /// Images that had at least one pixel to evaluate.
    pub images: usize,
}

impl DistanceMetrics {
    pub const NAMES: [&'static str; 7] = ["abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3"];

    pub fn values(&self) -> [f64; 7] {
        [
            self.abs_rel,
            self.sq_rel,
            self.rmse,
            self.rmse_log,
            self.a1,
            self.a2,
            self.a3,
        ]
    }
}

/// Sums per-image metrics.
#[derive(Clone, Debug, Default)]
pub struct MetricAccumulator {
    sum: [f64; 7],
    images: usize,
}

/// One image's metrics, or `None` when no pixel qualifies. A pixel counts where `valid` and the
/// ground truth lies in (MIN_EVAL_DISTANCE, cap]; predictions are clamped to that range. With
/// `median_scaling`, predictions are first scaled by median(gt)/median(pred) (self-supervised
/// networks know distance only up to scale).
pub fn image_metrics(pred: &[f32], gt: &[f32], valid: &[bool], cap: f32, median_scaling: bool) -> Option<[f64; 7]> {
    let mut pairs: Vec<(f64, f64)> = pred
        .iter()
        .zip(gt)
        .zip(valid)
        .filter(|((_, g), v)| **v && **g > MIN_EVAL_DISTANCE && **g <= cap)
        .map(|((p, g), _)| (*p as f64, *g as f64))
        .collect();
    if pairs.is_empty() {
        return None;
    }
    if median_scaling {
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let ratio = median(pairs.iter().map(|p| p.1).collect()) / median(pairs.iter().map(|p| p.0).collect());
        for p in &mut pairs {
            p.0 *= ratio;
        }
    }
    let n = pairs.len() as f64;
    let mut s = [0.0f64; 7];
    for (p, g) in pairs {
        let p = p.clamp(MIN_EVAL_DISTANCE as f64, cap as f64);
        let d = p - g;
        s[0] += d.abs() / g;
        s[1] += d * d / g;
        s[2] += d * d;
        s[3] += (p.ln() - g.ln()).powi(2);
        let ratio = (p / g).max(g / p);
        s[4] += (ratio < 1.25) as u8 as f64;
        s[5] += (ratio < 1.25f64.powi(2)) as u8 as f64;
        s[6] += (ratio < 1.25f64.powi(3)) as u8 as f64;
    }
    Some([
        s[0] / n,
        s[1] / n,
        (s[2] / n).sqrt(),
        (s[3] / n).sqrt(),
        s[4] / n,
        s[5] / n,
        s[6] / n,
    ])
}

impl MetricAccumulator {
    pub fn add(&mut self, pred: &[f32], gt: &[f32], valid: &[bool], cap: f32, median_scaling: bool) {
        if let Some(m) = image_metrics(pred, gt, valid, cap, median_scaling) {
            for (s, v) in self.sum.iter_mut().zip(m) {
                *s += v;
            }
            self.images += 1;
        }
    }

    pub fn merge(&mut self, other: &MetricAccumulator) {
        for (s, v) in self.sum.iter_mut().zip(other.sum) {
            *s += v;
        }
        self.images += other.images;
    }

    pub fn finish(&self) -> DistanceMetrics {
        let n = self.images.max(1) as f64;
        let m = self.sum.map(|s| s / n);
        DistanceMetrics {
            abs_rel: m[0],
            sq_rel: m[1],
            rmse: m[2],
            rmse_log: m[3],
            a1: m[4],
            a2: m[5],
            a3: m[6],
            images: self.images,
        }
    }
}

/// Semantic segmentation's mean intersection over union, over the classes that occur in the
/// ground truth or the prediction of the evaluated images (a class absent from both has no IoU).
#[derive(Clone, Debug, Default)]
pub struct IouAccumulator {
    intersection: Vec<u64>,
    union: Vec<u64>,
}

impl IouAccumulator {
    pub fn add(&mut self, pred: &[u8], gt: &[u8]) {
        for (&p, &g) in pred.iter().zip(gt) {
            let n = (p.max(g) as usize) + 1;
            if self.union.len() < n {
                self.union.resize(n, 0);
                self.intersection.resize(n, 0);
            }
            if p == g {
                self.intersection[p as usize] += 1;
                self.union[p as usize] += 1;
            } else {
                self.union[p as usize] += 1;
                self.union[g as usize] += 1;
            }
        }
    }

    pub fn miou(&self) -> Option<f64> {
        let ious: Vec<f64> = self
            .intersection
            .iter()
            .zip(&self.union)
            .filter(|(_, u)| **u > 0)
            .map(|(i, u)| *i as f64 / *u as f64)
            .collect();
        (!ious.is_empty()).then(|| ious.iter().sum::<f64>() / ious.len() as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn each_metric_on_a_hand_made_image() {
        // Ground truth 2, 4, 10 m; predictions 2.2 (ratio 1.1), 5.2 (1.3), 10 (1.0).
        let gt = [2.0f32, 4.0, 10.0];
        let pred = [2.2f32, 5.2, 10.0];
        let m = image_metrics(&pred, &gt, &[true; 3], FISHEYE_CAP, false).unwrap();
        let (d0, d1) = (2.2f32 as f64 - 2.0, 5.2f32 as f64 - 4.0);
        assert!(close(m[0], (d0 / 2.0 + d1 / 4.0) / 3.0), "abs_rel {}", m[0]);
        assert!(close(m[1], (d0 * d0 / 2.0 + d1 * d1 / 4.0) / 3.0), "sq_rel {}", m[1]);
        assert!(close(m[2], ((d0 * d0 + d1 * d1) / 3.0).sqrt()), "rmse {}", m[2]);
        let l = |p: f32, g: f32| (p as f64).ln() - (g as f64).ln();
        assert!(
            close(m[3], ((l(2.2, 2.0).powi(2) + l(5.2, 4.0).powi(2)) / 3.0).sqrt()),
            "rmse_log {}",
            m[3]
        );
        // δ < 1.25: 1.1 and 1.0 pass, 1.3 fails; δ < 1.5625 all pass.
        assert!(close(m[4], 2.0 / 3.0) && close(m[5], 1.0) && close(m[6], 1.0), "{m:?}");
    }

    #[test]
    fn cap_invalid_pixels_and_median_scaling() {
        // The 50 m pixel is beyond the 40 m cap, the second pixel is invalid: only the first counts.
        let m = image_metrics(
            &[3.0, 1.0, 60.0],
            &[2.0, 7.0, 50.0],
            &[true, false, true],
            FISHEYE_CAP,
            false,
        )
        .unwrap();
        assert!(close(m[0], 0.5));
        // A prediction beyond the cap is clamped to it: |40 − 30| / 30.
        let m = image_metrics(&[90.0], &[30.0], &[true], FISHEYE_CAP, false).unwrap();
        assert!(close(m[0], 1.0 / 3.0));
        // With the 80 m pinhole cap the same prediction clamps to 80.
        let m = image_metrics(&[90.0], &[30.0], &[true], PINHOLE_CAP, false).unwrap();
        assert!(close(m[0], 50.0 / 30.0));
        // Everything off by the same factor is perfect after median scaling.
        let m = image_metrics(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0], &[true; 3], FISHEYE_CAP, true).unwrap();
        assert!(m[0] < 1e-12 && close(m[4], 1.0));
        assert_eq!(image_metrics(&[1.0], &[1.0], &[false], FISHEYE_CAP, false), None);
    }

    #[test]
    fn accumulator_averages_per_image() {
        let mut acc = MetricAccumulator::default();
        acc.add(&[3.0], &[2.0], &[true], FISHEYE_CAP, false); // abs_rel 0.5
        acc.add(&[2.0], &[2.0], &[true], FISHEYE_CAP, false); // abs_rel 0
        acc.add(&[2.0], &[2.0], &[false], FISHEYE_CAP, false); // nothing to evaluate
        let m = acc.finish();
        assert_eq!(m.images, 2);
        assert!(close(m.abs_rel, 0.25));
    }

    #[test]
    fn miou_on_a_hand_made_map() {
        // Class 0: 1 of 2 pixels in the union; class 1: 1 of 2; class 2: 1 of 1.
        let mut acc = IouAccumulator::default();
        acc.add(&[0, 1, 1, 2], &[0, 0, 1, 2]);
        let want = (1.0 / 2.0 + 1.0 / 2.0 + 1.0) / 3.0;
        assert!(close(acc.miou().unwrap(), want), "{:?}", acc.miou());
        assert_eq!(IouAccumulator::default().miou(), None);
    }
}
