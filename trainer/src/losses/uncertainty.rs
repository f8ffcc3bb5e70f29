//! Kendall's homoscedastic-uncertainty weighting of the two tasks, in the paper's form ("Joint
//! Optimization", eq. mtl_loss):
//!
//! (1/(2σ1²))·L_tot + (1/(2σ2²))·L_ce + log(1 + σ1) + log(1 + σ2).
//!
//! σ1 weighs the distance loss L_tot, σ2 the semantic cross-entropy L_ce. A larger σ lowers its
//! task's weight; the regulariser log(1 + σ) keeps σ from growing without bound. For a fixed
//! task loss L the optimum is where d/dσ = −L/σ³ + 1/(1 + σ) = 0, i.e. σ³ = L·(1 + σ): the
//! larger the loss, the larger σ and the smaller the weight.
//!
//! σ is learned as s = log σ: σ = e^s is positive for every s an optimiser can reach, and a step
//! in s changes σ relatively, which suits a parameter whose useful range spans orders of
//! magnitude. (A clamp would stop gradients at the bound; softplus would make small σ sluggish.)

use burn::module::Param;
use burn::prelude::*;

/// The weighted total for given σ1, σ2 (each `[1]`, positive).
pub fn kendall(l_tot: Tensor<1>, l_ce: Tensor<1>, sigma_1: Tensor<1>, sigma_2: Tensor<1>) -> Tensor<1> {
    task_term(l_tot, sigma_1) + task_term(l_ce, sigma_2)
}

/// (1/(2σ²))·L + log(1 + σ).
fn task_term(loss: Tensor<1>, sigma: Tensor<1>) -> Tensor<1> {
    loss / sigma.clone().square().mul_scalar(2.0) + sigma.log1p()
}

#[derive(Config, Debug, PartialEq)]
pub struct UncertaintyWeightingConfig {
    /// σ1 at the start (distance).
    #[config(default = 1.0)]
    pub sigma_distance: f64,
    /// σ2 at the start (semantics).
    #[config(default = 1.0)]
    pub sigma_semantic: f64,
}

#[derive(Module, Debug)]
pub struct UncertaintyWeighting {
    /// log σ1.
    log_sigma_1: Param<Tensor<1>>,
    /// log σ2.
    log_sigma_2: Param<Tensor<1>>,
}

impl UncertaintyWeightingConfig {
    pub fn init(&self, device: &Device) -> UncertaintyWeighting {
        assert!(
            self.sigma_distance > 0.0 && self.sigma_semantic > 0.0,
            "σ must start positive, got {} and {}",
            self.sigma_distance,
            self.sigma_semantic
        );
        let log = |s: f64| Param::from_tensor(Tensor::from_floats([s.ln() as f32], device));
        UncertaintyWeighting {
            log_sigma_1: log(self.sigma_distance),
            log_sigma_2: log(self.sigma_semantic),
        }
    }
}

impl UncertaintyWeighting {
    pub fn sigma_1(&self) -> Tensor<1> {
        self.log_sigma_1.val().exp()
    }

    pub fn sigma_2(&self) -> Tensor<1> {
        self.log_sigma_2.val().exp()
    }

    /// The weights 1/(2σ²) of (L_tot, L_ce), read back for logging.
    pub fn weights(&self) -> (f32, f32) {
        let w = |s: Tensor<1>| 1.0 / (2.0 * s.into_scalar::<f32>().powi(2));
        (w(self.sigma_1()), w(self.sigma_2()))
    }

    /// The total objective from the distance loss L_tot and the cross-entropy L_ce (each `[1]`).
    pub fn forward(&self, l_tot: Tensor<1>, l_ce: Tensor<1>) -> Tensor<1> {
        kendall(l_tot, l_ce, self.sigma_1(), self.sigma_2())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::optim::{GradientsParams, SgdConfig};

    /// The root of σ³ = L·(1 + σ), by Newton from above (the cubic is convex there).
    fn stationary(l: f64) -> f64 {
        let mut s = 1.0 + l;
        for _ in 0..100 {
            s -= (s.powi(3) - l * (1.0 + s)) / (3.0 * s * s - l);
        }
        s
    }

    #[test]
    fn sigma_grows_for_the_harder_task_and_settles_where_the_formula_is_stationary() {
        let device = Device::flex().autodiff();
        let (l1, l2) = (0.2f32, 2.0f32);
        let mut model = UncertaintyWeightingConfig::new().init(&device);
        let (w1_start, w2_start) = model.weights();
        assert_eq!((w1_start, w2_start), (0.5, 0.5));
        let mut optimizer = SgdConfig::new().init();
        for _ in 0..1000 {
            let loss = model.forward(Tensor::from_floats([l1], &device), Tensor::from_floats([l2], &device));
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optimizer.step(0.05, model, grads);
        }
        let (s1, s2) = (
            model.sigma_1().into_scalar::<f32>() as f64,
            model.sigma_2().into_scalar::<f32>() as f64,
        );
        let (w1, w2) = model.weights();
        // The larger loss's σ grew and its weight fell, below the easier task's.
        assert!(
            s2 > 1.0 && w2 < w2_start && w2 < w1,
            "σ = ({s1}, {s2}), w = ({w1}, {w2})"
        );
        // The smaller loss's σ shrank: its task gains weight.
        assert!(s1 < 1.0 && w1 > w1_start, "σ = ({s1}, {s2}), w = ({w1}, {w2})");
        for (s, l) in [(s1, l1), (s2, l2)] {
            let want = stationary(l as f64);
            assert!((s - want).abs() < 1e-3, "L = {l}: σ = {s}, stationary at {want}");
            assert!((-(l as f64) / s.powi(3) + 1.0 / (1.0 + s)).abs() < 1e-3);
        }
    }

    #[test]
    fn kendall_is_the_papers_formula() {
        let device = Device::flex();
        let t = |v: f32| Tensor::<1>::from_floats([v], &device);
        let got = kendall(t(3.0), t(0.5), t(2.0), t(0.5)).into_scalar::<f32>();
        let want = 3.0 / 8.0 + 0.5 / 0.5 + 3f32.ln() + 1.5f32.ln();
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
}
