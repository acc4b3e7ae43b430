//! Adam over a network's one flat parameter vector: the optimiser of both engines.
//!
//! The arithmetic is burn's `AdaptiveMomentum` (no weight decay, no AMSGrad), operation for
//! operation in `f32`, so that it is what burn's `Adam` computes — a test steps burn's own
//! optimiser beside it and fails, naming the step, if a burn upgrade changed that — except that
//! every [`FLUSH_EVERY`] updates the moments whose magnitude fell below the smallest normal
//! `f32` are set to zero.
//!
//! Why the flush: a parameter whose gradient is exactly zero (a dead ReLU unit) keeps its
//! moments, which decay by `β₁ = 0.9` and `β₂ = 0.999` per step and cross into the subnormal
//! range after about 800 (first moment) and tens of thousands (second moment) of steps.
//! Arithmetic on subnormal `f32` is many times slower on some CPUs (Intel's microcode assists),
//! and it grows with the run. Flushing them at the source removes the tax without touching the
//! CPU's floating-point mode (no `unsafe`).
//!
//! Why the results do not change: a subnormal first moment `m < 1.2·10⁻³⁸` moves a parameter by
//! `lr · m̂ / (√v̂ + ε) < 3·10⁻⁴ · 10⁻³⁷ / 10⁻⁸`, below `10⁻³²`, which rounds away against any
//! parameter larger than `10⁻²⁵`; a subnormal second moment adds `√v < 1.1·10⁻¹⁹` to a
//! denominator that holds `ε = 10⁻⁸`, below half its unit in the last place (`≈ 8·10⁻¹⁶`).
//! docs/SEMANTICS.md §7 states the rule; a test checks the parameters' bits with and without it.

use serde::{Deserialize, Serialize};

/// Magnitudes below this (the smallest normal `f32`) are flushed to zero in the moments.
pub const FLUSH_BELOW: f32 = f32::MIN_POSITIVE;

/// The flush runs on every `FLUSH_EVERY`-th update. A moment that decays without a gradient
/// spends about 150 steps in the subnormal range before it underflows to 0 by itself; flushing
/// every 8th step cuts that to at most 8, at an eighth of the flush's cost.
pub const FLUSH_EVERY: usize = 8;

/// Decay of the first moment (PyTorch's and burn's default).
pub const BETA_1: f32 = 0.9;
/// Decay of the second moment (PyTorch's and burn's default).
pub const BETA_2: f32 = 0.999;

/// The moments of every parameter of one optimiser, and its update count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// First moments, one per parameter value.
    pub moment_1: Vec<f32>,
    /// Second moments, one per parameter value.
    pub moment_2: Vec<f32>,
    /// Updates taken (0: no state yet).
    pub time: usize,
}

impl Adam {
    /// No state yet, for `len` parameter values.
    pub fn new(len: usize) -> Self {
        Adam { moment_1: vec![0.0; len], moment_2: vec![0.0; len], time: 0 }
    }

    /// One step of `params` along `grad` with learning rate `lr` and `epsilon`.
    ///
    /// # Panics
    /// If the vectors differ in length from the state (a programmer error: the state is sized by
    /// the same layout as the parameters).
    pub fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f64, epsilon: f32) {
        self.step_flushing(params, grad, lr, epsilon, true);
    }

    /// [`Adam::step`], flushing subnormal moments or not (off: exactly burn's `Adam`).
    fn step_flushing(&mut self, params: &mut [f32], grad: &[f32], lr: f64, epsilon: f32, flush: bool) {
        assert!(params.len() == self.moment_1.len() && grad.len() == params.len(), "Adam state of another size");
        let first = self.time == 0;
        self.time += 1;
        let flush = flush && self.time.is_multiple_of(FLUSH_EVERY);
        let time = self.time as i32;
        let bias_correction2_sqrt = (1.0 - BETA_2.powi(time)).sqrt();
        let combined_factor = bias_correction2_sqrt / (1.0 - BETA_1.powi(time));
        let eps = epsilon * bias_correction2_sqrt;
        let lr = lr as f32;
        let flushed = |x: f32| if flush && x.abs() < FLUSH_BELOW { 0.0 } else { x };
        for (((p, &g), m), v) in params.iter_mut().zip(grad).zip(&mut self.moment_1).zip(&mut self.moment_2) {
            let (m1, m2) = if first {
                (g * (1.0 - BETA_1), (g * g) * (1.0 - BETA_2))
            } else {
                (*m * BETA_1 + g * (1.0 - BETA_1), *v * BETA_2 + (g * g) * (1.0 - BETA_2))
            };
            *m = flushed(m1);
            *v = flushed(m2);
            let step = (*m * combined_factor) / (v.sqrt() + eps);
            *p -= step * lr;
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::{
        module::{Module, Param, ParamId},
        optim::{AdamConfig, GradientsParams},
        tensor::{Device, Tensor, TensorData},
    };

    use super::*;

    /// One parameter vector as a burn module.
    #[derive(Module, Debug)]
    struct Vector {
        p: Param<Tensor<1>>,
    }

    fn values(t: Tensor<1>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
    }

    /// Gradients that change sign and scale, some exactly zero after the first steps.
    fn grad(step: usize, i: usize) -> f32 {
        if i.is_multiple_of(3) && step > 2 { 0.0 } else { ((step * 7 + i * 13) % 11) as f32 * 0.03 - 0.15 }
    }

    #[test]
    fn without_flushing_it_is_burns_adam_bit_for_bit() {
        let device = Device::flex().autodiff();
        let start: Vec<f32> = (0..12).map(|i| 0.1 * i as f32 - 0.5).collect();
        let mut module = Vector {
            p: Param::initialized(
                ParamId::new(),
                Tensor::from_data(TensorData::new(start.clone(), [12]), &device).require_grad(),
            ),
        };
        let mut burns = AdamConfig::new().with_epsilon(1e-8).init();
        let (mut ours, mut params) = (Adam::new(12), start);
        for step in 0..300 {
            let g: Vec<f32> = (0..12).map(|i| grad(step, i)).collect();
            // A loss whose gradient with respect to p is g: Σ p·g.
            let gt = Tensor::<1>::from_data(TensorData::new(g.clone(), [12]), &device);
            let loss = (module.p.val() * gt).sum();
            let grads = GradientsParams::from_grads(loss.backward(), &module);
            module = burns.step(3e-4, module, grads);
            ours.step_flushing(&mut params, &g, 3e-4, 1e-8, false);
            assert_eq!(
                values(module.p.val().inner()),
                params,
                "burn's Adam arithmetic changed: it differs from acc-train's Adam after step {}",
                step + 1
            );
        }
    }

    #[test]
    fn the_first_step_moves_each_parameter_by_the_learning_rate_against_its_gradient() {
        // m̂ = g and v̂ = g², so the step is lr · g / (|g| + ε) ≈ lr · sign(g).
        let mut p = [0.0f32, 1.0, -2.0];
        Adam::new(3).step(&mut p, &[0.5, -3.0, 0.0], 3e-4, 1e-8);
        assert!((p[0] + 3e-4).abs() < 1e-9 && (p[1] - (1.0 + 3e-4)).abs() < 1e-7 && p[2] == -2.0, "{p:?}");
    }

    #[test]
    fn flushing_the_subnormal_moments_leaves_the_parameters_unchanged() {
        let (mut on, mut off) = (Adam::new(12), Adam::new(12));
        let start: Vec<f32> = (0..12).map(|i| 0.1 * i as f32 - 0.5).collect();
        let (mut p_on, mut p_off) = (start.clone(), start);
        let mut subnormal = 0;
        for step in 0..3_000 {
            let g: Vec<f32> = (0..12).map(|i| grad(step, i)).collect();
            on.step(&mut p_on, &g, 3e-4, 1e-8);
            off.step_flushing(&mut p_off, &g, 3e-4, 1e-8, false);
            subnormal += off.moment_1.iter().filter(|m| m.is_subnormal()).count();
            assert!(
                on.moment_1
                    .iter()
                    .chain(&on.moment_2)
                    .all(|m| !m.is_subnormal() || !on.time.is_multiple_of(FLUSH_EVERY))
            );
        }
        assert!(subnormal > 0, "no first moment ever went subnormal: the test tests nothing");
        assert_eq!(p_on, p_off, "flushing changed a parameter");
    }
}
