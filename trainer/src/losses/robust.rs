//! Barron's general robust loss (CVPR 2019), the paper's eq. robust_loss:
//!
//! ρ(ξ, α, c) = |α − 2|/α · (((ξ/c)²/|α − 2| + 1)^{α/2} − 1),
//!
//! with its removable singularities filled by their limits: α = 2 is L2 (½(ξ/c)²), α = 0 is
//! Cauchy (log(½(ξ/c)² + 1)), α → −∞ is Welsch (1 − exp(−½(ξ/c)²)), α → +∞ is exp(½(ξ/c)²) − 1.
//! α = 1 is Charbonnier (√((ξ/c)² + 1) − 1), α = −2 Geman-McClure.
//!
//! α is fixed, and c is fixed by default. The paper says both can be adapted, but minimising ρ
//! over α and c is not what Barron does: without the negative log-likelihood's normaliser
//! log(c·Z(α)), the loss alone is smallest at α → −∞ (bounded by 1) and c → ∞ (→ 0), so a
//! learned α or c would simply run off. [`RobustLossConfig::learn_scale`] learns c honestly by
//! adding log c (with α fixed, log Z(α) is a constant); learning α would need Z(α), which has no
//! closed form (Barron tabulates it with a spline), and is not offered.

use burn::module::Param;
use burn::prelude::*;

/// ρ(ξ, α, c) element-wise; `alpha` may be ±∞.
pub fn rho<const D: usize>(xi: Tensor<D>, alpha: f64, c: f64) -> Tensor<D> {
    rho_of_scaled(xi.div_scalar(c), alpha)
}

/// ρ as a function of z = ξ/c.
pub fn rho_of_scaled<const D: usize>(z: Tensor<D>, alpha: f64) -> Tensor<D> {
    let half_z2 = z.square().mul_scalar(0.5);
    if alpha == 2.0 {
        half_z2
    } else if alpha == 0.0 {
        half_z2.log1p()
    } else if alpha == 1.0 {
        // Charbonnier: √(z² + 1) − 1, as z² / (√(z² + 1) + 1) so that small z keeps its digits.
        // The same value as the general branch, without its log1p and expm1, the dearest ops of
        // a self-supervised step on a CPU.
        let z2 = half_z2.mul_scalar(2.0);
        z2.clone() / z2.add_scalar(1.0).sqrt().add_scalar(1.0)
    } else if alpha == f64::NEG_INFINITY {
        expm1(half_z2.neg()).neg()
    } else if alpha == f64::INFINITY {
        expm1(half_z2)
    } else {
        let b = (alpha - 2.0).abs();
        // (u + 1)^{α/2} − 1 as expm1((α/2)·log1p(u)): near α = 0 the power is 1 + O(α) and a plain
        // subtraction would lose the digits that the division by α then magnifies.
        expm1(half_z2.mul_scalar(2.0 / b).log1p().mul_scalar(alpha / 2.0)).mul_scalar(b / alpha)
    }
}

/// e^y − 1 without the cancellation of exp(y) − 1 at small y: e^y − 1 = 2·tanh(y/2)/(1 − tanh(y/2)),
/// exact, and accurate where tanh is, i.e. at small |y|. The small branch sees a clamped y so
/// that neither branch can produce an infinity, whose zero gradient would still turn into NaN.
fn expm1<const D: usize>(y: Tensor<D>) -> Tensor<D> {
    const SMALL: f64 = 0.5;
    let small = y.clone().abs().lower_elem(SMALL);
    let t = y.clone().clamp(-SMALL, SMALL).div_scalar(2.0).tanh();
    let near = t.clone().mul_scalar(2.0) / t.neg().add_scalar(1.0);
    let far = y.exp().sub_scalar(1.0);
    far.mask_where(small, near)
}

#[derive(Config, Debug, PartialEq)]
pub struct RobustLossConfig {
    /// Shape α; 1 (Charbonnier, a smooth L1) by default. ±∞ is accepted here but JSON cannot
    /// carry it.
    #[config(default = 1.0)]
    pub alpha: f64,
    /// Scale c, the width of the quadratic bowl, in units of [0, 1] intensity. The paper gives
    /// none: at α = 1, errors below c (25 grey levels at 0.1) are treated quadratically and larger
    /// ones like |ξ|/c. Self-supervised training uses 0.01, measured on the default scenes
    /// (`SelfSupervisedConfig::robust_scale`).
    #[config(default = 0.1)]
    pub scale: f64,
    /// Learn c (from `scale`), adding log c to the loss so that c cannot grow without bound.
    #[config(default = false)]
    pub learn_scale: bool,
}

#[derive(Module, Debug)]
pub struct RobustLoss {
    alpha: f64,
    scale: f64,
    /// log c when c is learned: exp keeps c positive and makes the steps relative.
    log_scale: Option<Param<Tensor<1>>>,
}

impl RobustLossConfig {
    pub fn init(&self, device: &Device) -> RobustLoss {
        assert!(
            self.scale.is_finite() && self.scale > 0.0 && !self.alpha.is_nan(),
            "the robust loss needs c > 0 and a number α, got c = {}, α = {}",
            self.scale,
            self.alpha
        );
        RobustLoss {
            alpha: self.alpha,
            scale: self.scale,
            log_scale: self
                .learn_scale
                .then(|| Param::from_tensor(Tensor::from_floats([self.scale.ln() as f32], device))),
        }
    }
}

impl RobustLoss {
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// c now: the fixed value, or the learned one (read back from the device).
    pub fn scale(&self) -> f64 {
        match &self.log_scale {
            Some(p) => p.val().exp().into_scalar::<f32>() as f64,
            None => self.scale,
        }
    }

    /// The learned c as a tensor without gradient, for the log; None when c is fixed.
    pub fn learned_scale(&self) -> Option<Tensor<1>> {
        self.log_scale.as_ref().map(|p| p.val().detach().exp())
    }

    /// ρ(ξ, α, c) element-wise, plus log c when c is learned.
    pub fn forward<const D: usize>(&self, xi: Tensor<D>) -> Tensor<D> {
        match &self.log_scale {
            None => rho(xi, self.alpha, self.scale),
            Some(p) => {
                let log_c = p.val().reshape([1; D]);
                rho_of_scaled(xi / log_c.clone().exp(), self.alpha) + log_c
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XI: [f32; 9] = [-3.0, -1.2, -0.3, -0.01, 0.0, 0.02, 0.5, 1.0, 4.0];

    fn at(alpha: f64, c: f64) -> Vec<f32> {
        let device = Device::flex();
        rho(Tensor::<1>::from_floats(XI, &device), alpha, c)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap()
    }

    fn check(alpha: f64, c: f64, reference: impl Fn(f64) -> f64) {
        for (x, got) in XI.iter().zip(at(alpha, c)) {
            let want = reference(*x as f64 / c);
            assert!(
                (got as f64 - want).abs() <= 1e-5 * (1.0 + want.abs()),
                "α = {alpha}, ξ = {x}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn robust_loss_is_barrons_named_special_cases() {
        for c in [0.5, 1.0, 2.0] {
            check(2.0, c, |z| 0.5 * z * z);
            check(0.0, c, |z| (0.5 * z * z + 1.0).ln());
            check(-2.0, c, |z| 2.0 * z * z / (z * z + 4.0));
            check(1.0, c, |z| (z * z + 1.0).sqrt() - 1.0);
            check(f64::NEG_INFINITY, c, |z| 1.0 - (-0.5 * z * z).exp());
            check(f64::INFINITY, c, |z| (0.5 * z * z).exp() - 1.0);
        }
    }

    #[test]
    fn robust_loss_is_continuous_at_its_limits() {
        // Just beside each singular α the general formula must already agree with the limit.
        check(1e-6, 1.0, |z| (0.5 * z * z + 1.0).ln());
        check(-1e-6, 1.0, |z| (0.5 * z * z + 1.0).ln());
        check(2.0 + 1e-6, 1.0, |z| 0.5 * z * z);
        check(2.0 - 1e-6, 1.0, |z| 0.5 * z * z);
        check(1.0 + 1e-6, 1.0, |z| (z * z + 1.0).sqrt() - 1.0);
        check(1.0 - 1e-6, 0.3, |z| (z * z + 1.0).sqrt() - 1.0);
        check(-1e6, 1.0, |z| 1.0 - (-0.5 * z * z).exp());
        // And agree with the closed form at an α that is no special case.
        check(0.5, 0.7, |z| {
            let b = 1.5f64;
            b / 0.5 * ((z * z / b + 1.0).powf(0.25) - 1.0)
        });
    }

    #[test]
    fn robust_loss_gradient_matches_finite_differences() {
        let device = Device::flex().autodiff();
        let h = 1e-3f32;
        for alpha in [2.0, 1.0, 0.5, 0.0, -2.0, f64::NEG_INFINITY] {
            let c = 0.8;
            let xi = Tensor::<1>::from_floats(XI, &device).require_grad();
            let grads = rho(xi.clone(), alpha, c).sum().backward();
            let analytic = xi.grad(&grads).unwrap().into_data().try_to_vec::<f32>().unwrap();
            let shifted = |d: f32| {
                let x: Vec<f32> = XI.iter().map(|x| x + d).collect();
                rho(Tensor::<1>::from_floats(x.as_slice(), &device), alpha, c)
                    .into_data()
                    .try_to_vec::<f32>()
                    .unwrap()
            };
            let (up, down) = (shifted(h), shifted(-h));
            for i in 0..XI.len() {
                let numeric = (up[i] - down[i]) / (2.0 * h);
                assert!(analytic[i].is_finite(), "α = {alpha}, ξ = {}: {}", XI[i], analytic[i]);
                assert!(
                    (analytic[i] - numeric).abs() < 2e-3 * (1.0 + numeric.abs()),
                    "α = {alpha}, ξ = {}: {} vs {numeric}",
                    XI[i],
                    analytic[i]
                );
            }
        }
    }

    #[test]
    fn learned_scale_stays_put_where_the_likelihood_is_flat() {
        // With log c in the loss, dρ/dc + 1/c = 0 at the maximum-likelihood c; without it the
        // gradient would always push c up. At α = 2 the optimum is c² = mean(ξ²).
        let device = Device::flex().autodiff();
        let loss = RobustLossConfig::new()
            .with_alpha(2.0)
            .with_scale(0.5)
            .with_learn_scale(true)
            .init(&device);
        let xi = Tensor::<1>::from_floats([0.5, -0.5, 0.5, -0.5], &device);
        let grads = loss.forward(xi).mean().backward();
        let g = loss.log_scale.as_ref().unwrap().val().grad(&grads).unwrap();
        assert!(g.into_scalar::<f32>().abs() < 1e-6);
        let fixed = RobustLossConfig::new().with_alpha(2.0).with_scale(0.5).init(&device);
        assert!(fixed.log_scale.is_none());
        let xi = Tensor::<1>::from_floats([0.5], &device);
        assert!((fixed.forward(xi).into_scalar::<f32>() - 0.5).abs() < 1e-6);
    }
}
