//! Calibration: the largest magnitudes of the inputs and of each hidden layer's activations
//! seen over a set of observations (the host takes them from closed-loop rollouts of the float
//! policy). The quantiser turns them into scales.

use crate::policy::Mlp;

/// Calibrated ranges are widened by this factor before they become scales.
pub const HEADROOM: f32 = 1.25;

/// The largest absolute values seen per input feature and per hidden layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration<const IN: usize> {
    /// Per input feature (SI units).
    pub input: [f32; IN],
    /// First hidden layer, after ReLU.
    pub hidden1: f32,
    /// Second hidden layer, after ReLU.
    pub hidden2: f32,
    /// Observations seen.
    pub count: u64,
}

impl<const IN: usize> Default for Calibration<IN> {
    fn default() -> Self {
        Calibration { input: [0.0; IN], hidden1: 0.0, hidden2: 0.0, count: 0 }
    }
}

impl<const IN: usize> Calibration<IN> {
    /// Records one observation's input and activation magnitudes under `mlp`.
    pub fn observe<const H1: usize, const H2: usize, const OUT: usize>(
        &mut self,
        mlp: &Mlp<IN, H1, H2, OUT>,
        x: &[f32; IN],
    ) {
        for (m, v) in self.input.iter_mut().zip(x) {
            *m = libm::fmaxf(*m, libm::fabsf(*v));
        }
        let mut h1 = [0.0; H1];
        mlp.l1.forward(x, &mut h1);
        let mut h2 = [0.0; H2];
        let h1 = h1.map(|v| libm::fmaxf(v, 0.0));
        mlp.l2.forward(&h1, &mut h2);
        self.hidden1 = h1.iter().fold(self.hidden1, |m, &v| libm::fmaxf(m, v));
        self.hidden2 = h2.iter().fold(self.hidden2, |m, &v| libm::fmaxf(m, v));
        self.count += 1;
    }
}
