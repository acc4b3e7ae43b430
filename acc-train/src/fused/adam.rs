//! Adam in one pass over a network's flat parameter vector: the same operations in the same
//! order as [`crate::adam::FlushingAdam`] (and so burn's Adam), subnormal moments flushed every
//! [`FLUSH_EVERY`] updates.

use crate::adam::{FLUSH_BELOW, FLUSH_EVERY};

/// The moments of every parameter of one optimiser, and its update count.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatAdam {
    /// First moments, one per parameter value.
    pub moment_1: Vec<f32>,
    /// Second moments.
    pub moment_2: Vec<f32>,
    /// Updates taken (0: no state yet, as before burn's first step).
    pub time: usize,
}

/// The decays and epsilon (PyTorch's and burn's betas).
const BETA_1: f32 = 0.9;
const BETA_2: f32 = 0.999;

impl FlatAdam {
    /// No state yet, for `len` parameter values.
    pub fn new(len: usize) -> Self {
        FlatAdam { moment_1: vec![0.0; len], moment_2: vec![0.0; len], time: 0 }
    }

    /// One step of `params` along `grad` with learning rate `lr` and `epsilon`.
    ///
    /// # Panics
    /// If the three vectors differ in length from the state.
    pub fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f64, epsilon: f32) {
        assert!(params.len() == self.moment_1.len() && grad.len() == params.len(), "Adam state of another size");
        let first = self.time == 0;
        self.time += 1;
        let flush = self.time.is_multiple_of(FLUSH_EVERY);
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
