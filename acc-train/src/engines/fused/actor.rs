//! The actor's forward and backward passes on preallocated buffers, written once for the fused
//! SAC engine and for DAgger's regression: observations `x` column-major `[n × width]` (as
//! [`dense`](super::dense) takes them), two ReLU layers, the mean head, and the log-std head when
//! the loss needs it.

use super::dense::{Kernel, relu_mask};
use crate::layout::ActorLayout;

/// The heads a pass computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heads {
    /// The mean head only (the deterministic command: DAgger).
    Mean,
    /// The mean and the log-std heads (the stochastic policy: SAC).
    MeanAndLogStd,
}

/// The actor's activations for a batch of `n`.
#[derive(Debug, Default)]
pub struct ActorPass {
    /// First hidden layer, `[n × h1]`.
    pub h1: Vec<f32>,
    /// Second hidden layer, `[n × h2]`.
    pub h2: Vec<f32>,
    /// The mean head (pre-tanh), `n` values.
    pub mean: Vec<f32>,
    /// The log-std head's output before the clamp, `n` values (untouched by [`Heads::Mean`]).
    pub log_std_raw: Vec<f32>,
}

impl ActorPass {
    /// The buffers for a batch of `n` of the actor `l` (allocating only where a size changed).
    pub fn resize(&mut self, n: usize, l: &ActorLayout) {
        self.h1.resize(n * l.l1.d_out, 0.0);
        self.h2.resize(n * l.l2.d_out, 0.0);
        self.mean.resize(n, 0.0);
        self.log_std_raw.resize(n, 0.0);
    }

    /// The actor `actor` (laid out as `l`) on the first `width` columns of `x`, `n` samples.
    pub fn forward(&mut self, kern: Kernel, actor: &[f32], l: &ActorLayout, x: &[f32], n: usize, heads: Heads) {
        kern.forward(x, n, actor, &l.l1, &mut self.h1, true);
        kern.forward(&self.h1, n, actor, &l.l2, &mut self.h2, true);
        kern.forward(&self.h2, n, actor, &l.mean, &mut self.mean, false);
        if heads == Heads::MeanAndLogStd {
            kern.forward(&self.h2, n, actor, &l.log_std, &mut self.log_std_raw, false);
        }
    }

    /// Back-propagates the loss's gradients with respect to the mean head (`d_mean`) and, when
    /// the loss reaches it, the log-std head (`d_log_std`) through this pass (of the inputs `x`)
    /// into the actor's parameter gradient `grad`; a parameter the loss does not reach (the
    /// log-std head without `d_log_std`) keeps what `grad` held. `d2` and `d1` are scratch, at
    /// least `n × h2` and `n × max(h1, h2)` long.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        kern: Kernel,
        actor: &[f32],
        l: &ActorLayout,
        x: &[f32],
        n: usize,
        (d_mean, d_log_std): (&[f32], Option<&[f32]>),
        (d2, d1): (&mut [f32], &mut [f32]),
        grad: &mut [f32],
    ) {
        let (a1, a2) = (l.l1.d_out, l.l2.d_out);
        kern.param_grads(&self.h2, n, d_mean, &l.mean, grad);
        kern.input_grad(d_mean, n, actor, &l.mean, d2);
        if let Some(d_log_std) = d_log_std {
            kern.param_grads(&self.h2, n, d_log_std, &l.log_std, grad);
            kern.input_grad(d_log_std, n, actor, &l.log_std, d1);
            for (d, &e) in d2[..n * a2].iter_mut().zip(&d1[..n * a2]) {
                *d += e;
            }
        }
        relu_mask(&mut d2[..n * a2], &self.h2);
        kern.param_grads(&self.h1, n, d2, &l.l2, grad);
        kern.input_grad(d2, n, actor, &l.l2, d1);
        relu_mask(&mut d1[..n * a1], &self.h1);
        kern.param_grads(x, n, d1, &l.l1, grad);
    }
}
