//! Calibration: the largest magnitudes of the inputs and of each hidden layer's activations
//! seen over a set of observations (the host takes them from closed-loop rollouts of the float
//! policy), which the quantiser turns into scales; and their means ([`Means`]), with which it
//! corrects each bias for the expected error of the rounded weights.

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
        let (h1, h2) = hidden(mlp, x);
        self.hidden1 = h1.iter().fold(self.hidden1, |m, &v| libm::fmaxf(m, v));
        self.hidden2 = h2.iter().fold(self.hidden2, |m, &v| libm::fmaxf(m, v));
        self.count += 1;
    }
}

/// The two hidden layers' activations (after ReLU) for the input `x`: the second and third
/// layers' inputs, as the calibration sees them.
pub fn hidden<const IN: usize, const H1: usize, const H2: usize, const OUT: usize>(
    mlp: &Mlp<IN, H1, H2, OUT>,
    x: &[f32; IN],
) -> ([f32; H1], [f32; H2]) {
    let mut h1 = [0.0; H1];
    mlp.l1.forward(x, &mut h1);
    let h1 = h1.map(|v| libm::fmaxf(v, 0.0));
    let mut h2 = [0.0; H2];
    mlp.l2.forward(&h1, &mut h2);
    (h1, h2.map(|v| libm::fmaxf(v, 0.0)))
}

/// The mean input of each layer over the calibration observations: what the quantiser's bias
/// correction needs (the expected error of a row's rounded weights is their error times the
/// mean input, since the layer is linear before its ReLU).
#[derive(Debug, Clone, PartialEq)]
pub struct Means<const IN: usize, const H1: usize, const H2: usize> {
    /// Sum of the inputs (SI units).
    pub input: [f64; IN],
    /// Sum of the first hidden layer's activations (after ReLU).
    pub hidden1: [f64; H1],
    /// Sum of the second hidden layer's activations (after ReLU).
    pub hidden2: [f64; H2],
    /// Observations summed.
    pub count: u64,
}

impl<const IN: usize, const H1: usize, const H2: usize> Default for Means<IN, H1, H2> {
    fn default() -> Self {
        Means { input: [0.0; IN], hidden1: [0.0; H1], hidden2: [0.0; H2], count: 0 }
    }
}

impl<const IN: usize, const H1: usize, const H2: usize> Means<IN, H1, H2> {
    /// Adds one observation's layer inputs under `mlp`.
    pub fn observe<const OUT: usize>(&mut self, mlp: &Mlp<IN, H1, H2, OUT>, x: &[f32; IN]) {
        let (h1, h2) = hidden(mlp, x);
        self.input.iter_mut().zip(x).for_each(|(s, &v)| *s += v as f64);
        self.hidden1.iter_mut().zip(&h1).for_each(|(s, &v)| *s += v as f64);
        self.hidden2.iter_mut().zip(&h2).for_each(|(s, &v)| *s += v as f64);
        self.count += 1;
    }

    /// The means (all zero before any observation).
    pub fn means(&self) -> ([f64; IN], [f64; H1], [f64; H2]) {
        let n = self.count.max(1) as f64;
        (self.input.map(|v| v / n), self.hidden1.map(|v| v / n), self.hidden2.map(|v| v / n))
    }
}
