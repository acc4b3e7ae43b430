//! The fused engine: the SAC losses and their gradients written out by hand on preallocated
//! buffers, with burn's autodiff ([`super::burn`]) as its reference.
//!
//! What is fused: the bias and the ReLU into each layer's forward pass (one pass over the
//! output); the ReLU backward into the gradient products (a mask on the output gradient). The
//! actor's loss needs the critics' gradient with respect to the action only, so the critics'
//! input gradient is computed for that one column (a matrix-vector product), and each sample's
//! gradient flows through the one critic that gave `min(Q1, Q2)`: the critics' rows are split
//! by which critic was the smaller, so the actor step back-propagates `n` rows through critics,
//! not `2n`. No tensor is allocated in the update; Adam and the Polyak average are
//! [`crate::agent::Agent::update`]'s, the same code as for burn.
//!
//! The fused engine computes what burn's does, in another order of floating-point operations:
//! the engine test checks parameters, losses and `α` against burn after 1 and 50 updates from
//! the same state on the same minibatches (tolerances stated there).

pub mod actor;
pub mod dense;

use acc_core::random::Gaussian;
use rand_chacha::ChaCha8Rng;

use super::{ActorLoss, Gradients, HALF_LN_2PI, Minibatch, SQUASH_EPS};
use crate::{
    config::{NetworkConfig, SacConfig},
    layout::{ActorLayout, CriticLayout},
    state::{Layouts, SacState},
};
use actor::{ActorPass, Heads};
use dense::{Kernel, relu_mask};

/// One critic's activations.
#[derive(Debug, Default)]
struct CriticPass {
    a1: Vec<f32>,
    a2: Vec<f32>,
    q: Vec<f32>,
}

/// Every buffer of an update, sized for the batch once.
#[derive(Debug, Default)]
struct Scratch {
    n: usize,
    /// The critics' input `[obs, a]`, column-major `[n × (w + 1)]`.
    x: Vec<f32>,
    actor: ActorPass,
    critic: [CriticPass; 2],
    eps: Vec<f32>,
    log_std: Vec<f32>,
    action: Vec<f32>,
    log_pi: Vec<f32>,
    y: Vec<f32>,
    dq: Vec<f32>,
    da: Vec<f32>,
    da_q: Vec<f32>,
    d_mean: Vec<f32>,
    d_log_std: Vec<f32>,
    /// Output gradients of the second and first hidden layers, `[n × width]`.
    d2: Vec<f32>,
    d1: Vec<f32>,
    /// The rows (samples) whose `min(Q1, Q2)` came from each critic, and their compacted copies.
    rows: [Vec<usize>; 2],
    sub_a1: Vec<f32>,
    sub_a2: Vec<f32>,
}

impl Scratch {
    /// The buffers, sized for a batch of `n` (allocating only when `n` changed).
    fn sized(&mut self, n: usize, c: &NetworkConfig) -> &mut Self {
        if self.n != n {
            self.resize(n, c);
        }
        self
    }

    fn resize(&mut self, n: usize, c: &NetworkConfig) {
        let (a1, a2, c1, c2) = (c.actor_hidden1, c.actor_hidden2, c.critic_hidden1, c.critic_hidden2);
        self.n = n;
        self.x = vec![0.0; n * (c.obs_dim() + 1)];
        self.actor =
            ActorPass { h1: vec![0.0; n * a1], h2: vec![0.0; n * a2], mean: vec![0.0; n], log_std_raw: vec![0.0; n] };
        self.critic =
            std::array::from_fn(|_| CriticPass { a1: vec![0.0; n * c1], a2: vec![0.0; n * c2], q: vec![0.0; n] });
        for v in [
            &mut self.eps,
            &mut self.log_std,
            &mut self.action,
            &mut self.log_pi,
            &mut self.y,
            &mut self.dq,
            &mut self.da,
            &mut self.da_q,
            &mut self.d_mean,
            &mut self.d_log_std,
        ] {
            *v = vec![0.0; n];
        }
        let widest = a1.max(a2).max(c1).max(c2);
        self.d2 = vec![0.0; n * widest];
        self.d1 = vec![0.0; n * widest];
        self.rows = [Vec::with_capacity(n), Vec::with_capacity(n)];
        self.sub_a1 = vec![0.0; n * c1];
        self.sub_a2 = vec![0.0; n * c2];
    }
}

/// The fused engine: the networks' layouts, the kernel, and the buffers of its update.
#[derive(Debug)]
pub struct FusedSac {
    /// SAC's settings.
    pub config: SacConfig,
    /// The networks.
    pub network: NetworkConfig,
    layouts: Layouts,
    /// How the matrix products are computed.
    pub kernel: Kernel,
    batch: Scratch,
    single: Scratch,
}

/// A column-major `[n × w]` copy of row-major observations `w` wide, into the first `w` columns
/// of `x`.
fn observations_into(obs: &[f32], n: usize, w: usize, x: &mut [f32]) {
    for (k, o) in obs.chunks_exact(w).enumerate() {
        for (j, &v) in o.iter().enumerate() {
            x[j * n + k] = v;
        }
    }
}

impl FusedSac {
    /// The engine for the networks `net` and SAC's settings `config`, multiplying with `kernel`.
    pub fn new(net: &NetworkConfig, config: &SacConfig, kernel: Kernel) -> Self {
        FusedSac {
            config: config.clone(),
            network: net.clone(),
            layouts: Layouts::of(net),
            kernel,
            batch: Scratch::default(),
            single: Scratch::default(),
        }
    }

    /// The actor's mean and raw log-std for the `n` observations in the first three columns of
    /// `s.x`.
    fn actor_forward(kern: Kernel, actor: &[f32], l: &ActorLayout, s: &mut Scratch) {
        s.actor.forward(kern, actor, l, &s.x, s.n, Heads::MeanAndLogStd);
    }

    /// `a = tanh(mean + std·ε)` and `log π(a)` for the noise in `s.eps` (as [`super::burn::squashed_sample`]).
    fn squashed_sample(c: &SacConfig, s: &mut Scratch) {
        for k in 0..s.n {
            let log_std = s.actor.log_std_raw[k].clamp(c.log_std_min, c.log_std_max);
            let eps = s.eps[k];
            let a = libm::tanhf(s.actor.mean[k] + libm::expf(log_std) * eps);
            let gauss = (eps * eps) * -0.5 - log_std - HALF_LN_2PI;
            let squash = libm::logf(-(a * a) + (1.0 + SQUASH_EPS));
            s.log_std[k] = log_std;
            s.action[k] = a;
            s.log_pi[k] = gauss - squash;
        }
    }

    /// Fills `s.x` with the critics' input for the row-major observations `obs`: the
    /// observations, then a reparameterised action of the actor for each, its noise drawn from
    /// `rng` (`s.action`, `s.log_pi` and the actor's pass kept for the gradients).
    fn sample_critic_input(
        c: &SacConfig,
        kern: Kernel,
        actor: &[f32],
        l: &ActorLayout,
        s: &mut Scratch,
        obs: &[f32],
        rng: &mut Gaussian<ChaCha8Rng>,
    ) {
        let (n, w) = (s.n, l.l1.d_in);
        observations_into(obs, n, w, &mut s.x);
        Self::actor_forward(kern, actor, l, s);
        s.eps.iter_mut().for_each(|e| *e = rng.sample_f32());
        Self::squashed_sample(c, s);
        s.x[w * n..].copy_from_slice(&s.action);
    }

    /// Both critics of `params` on `s.x` (its action column filled), activations kept.
    fn critics_forward(kern: Kernel, params: &[f32], layout: &[CriticLayout; 2], s: &mut Scratch) {
        let n = s.n;
        for (l, c) in layout.iter().zip(&mut s.critic) {
            kern.forward(&s.x, n, params, &l.l1, &mut c.a1, true);
            kern.forward(&c.a1, n, params, &l.l2, &mut c.a2, true);
            kern.forward(&c.a2, n, params, &l.out, &mut c.q, false);
        }
    }
}

impl Gradients for FusedSac {
    fn ent_coef(&self, log_ent_coef: f32) -> f32 {
        libm::expf(log_ent_coef)
    }

    fn act(&mut self, state: &SacState, obs: &[f32], eps: f32) -> f32 {
        let s = self.single.sized(1, &self.network);
        s.x[..obs.len()].copy_from_slice(obs);
        Self::actor_forward(self.kernel, &state.actor, &self.layouts.actor, s);
        s.eps[0] = eps;
        Self::squashed_sample(&self.config, s);
        s.action[0]
    }

    fn critic_loss(&mut self, on: Minibatch<'_>, rng: &mut Gaussian<ChaCha8Rng>, grad: &mut [f32]) -> f32 {
        let Minibatch { state, batch, ent_coef } = on;
        let (c, kern, al, cl) = (&self.config, self.kernel, self.layouts.actor, self.layouts.critic);
        let (n, inv_n) = (batch.len(), 1.0 / batch.len() as f32);
        let s = self.batch.sized(n, &self.network);

        // The soft TD target, y = r + γ (1 - terminated) (min Q'(s', a') - α log π(a'|s')).
        Self::sample_critic_input(c, kern, &state.actor, &al, s, &batch.next_obs, rng);
        Self::critics_forward(kern, &state.critic_target, &cl, s);
        for k in 0..n {
            let (q1, q2) = (s.critic[0].q[k], s.critic[1].q[k]);
            let min_q = if q2 < q1 { q2 } else { q1 };
            let soft_q = min_q - s.log_pi[k] * ent_coef;
            s.y[k] = batch.rewards[k] + (1.0 - batch.terminated[k]) * (soft_q * c.gamma);
        }

        // Critic loss ½ Σ_i MSE(Q_i(s, a), y) and its gradient.
        let w = al.l1.d_in;
        observations_into(&batch.obs, n, w, &mut s.x);
        s.x[w * n..].copy_from_slice(&batch.actions);
        Self::critics_forward(kern, &state.critic, &cl, s);
        let mut critic_loss = 0.0;
        for (l, i) in cl.iter().zip(0..2) {
            let mut sq = 0.0f32;
            for k in 0..n {
                let e = s.critic[i].q[k] - s.y[k];
                sq += e * e;
                s.dq[k] = e * inv_n;
            }
            critic_loss += 0.5 * sq * inv_n;
            let pass = &s.critic[i];
            let (c1, c2) = (l.l1.d_out, l.l2.d_out);
            kern.param_grads(&pass.a2, n, &s.dq, &l.out, grad);
            kern.input_grad(&s.dq, n, &state.critic, &l.out, &mut s.d2);
            relu_mask(&mut s.d2[..n * c2], &pass.a2);
            kern.param_grads(&pass.a1, n, &s.d2, &l.l2, grad);
            kern.input_grad(&s.d2, n, &state.critic, &l.l2, &mut s.d1);
            relu_mask(&mut s.d1[..n * c1], &pass.a1);
            kern.param_grads(&s.x, n, &s.d1, &l.l1, grad);
        }
        critic_loss
    }

    fn actor_loss(&mut self, on: Minibatch<'_>, rng: &mut Gaussian<ChaCha8Rng>, grad: &mut [f32]) -> ActorLoss {
        let Minibatch { state, batch, ent_coef } = on;
        let (c, kern, al, cl) = (&self.config, self.kernel, self.layouts.actor, self.layouts.critic);
        let (n, inv_n) = (batch.len(), 1.0 / batch.len() as f32);
        let s = self.batch.sized(n, &self.network);

        // The critics' input: the observations and their reparameterised actions.
        Self::sample_critic_input(c, kern, &state.actor, &al, s, &batch.obs, rng);
        Self::critics_forward(kern, &state.critic, &cl, s);
        let mut actor_loss = 0.0f32;
        let [r1, r2] = &mut s.rows;
        r1.clear();
        r2.clear();
        for k in 0..n {
            let (q1, q2) = (s.critic[0].q[k], s.critic[1].q[k]);
            let min_q = if q2 < q1 { q2 } else { q1 };
            actor_loss += s.log_pi[k] * ent_coef - min_q;
            if q2 < q1 { r2.push(k) } else { r1.push(k) }
        }
        actor_loss *= inv_n;
        // ∂L/∂ã through min Q: -1/n on each row, through the critic that gave the minimum.
        for (i, l) in cl.iter().enumerate() {
            let rows = &s.rows[i];
            let m = rows.len();
            if m == 0 {
                continue;
            }
            let (c1, c2) = (l.l1.d_out, l.l2.d_out);
            let pass = &s.critic[i];
            for (src, dst, w) in [(&pass.a1, &mut s.sub_a1, c1), (&pass.a2, &mut s.sub_a2, c2)] {
                for j in 0..w {
                    for (r, &k) in rows.iter().enumerate() {
                        dst[j * m + r] = src[j * n + k];
                    }
                }
            }
            s.dq[..m].fill(-inv_n);
            kern.input_grad(&s.dq[..m], m, &state.critic, &l.out, &mut s.d2);
            relu_mask(&mut s.d2[..m * c2], &s.sub_a2[..m * c2]);
            kern.input_grad(&s.d2, m, &state.critic, &l.l2, &mut s.d1);
            relu_mask(&mut s.d1[..m * c1], &s.sub_a1[..m * c1]);
            kern.input_column_grad(&s.d1, m, &state.critic, &l.l1, l.l1.d_in - 1, &mut s.da_q);
            for (r, &k) in rows.iter().enumerate() {
                s.da[k] = s.da_q[r];
            }
        }
        // Through log π: ∂/∂a of -log(1 - a² + ε) is 2a / (1 - a² + ε); then tanh and u = μ + σε.
        let d_log_pi = ent_coef * inv_n;
        for k in 0..n {
            let a = s.action[k];
            let g_a = s.da[k] + d_log_pi * (2.0 * a / (-(a * a) + (1.0 + SQUASH_EPS)));
            let g_u = g_a * (1.0 - a * a);
            s.d_mean[k] = g_u;
            let raw = s.actor.log_std_raw[k];
            let inside = (c.log_std_min..=c.log_std_max).contains(&raw);
            s.d_log_std[k] = if inside { g_u * libm::expf(s.log_std[k]) * s.eps[k] - d_log_pi } else { 0.0 };
        }
        // The first columns of `s.x` still hold the observations (only the action column changed
        // since the actor's forward pass).
        let heads = (s.d_mean.as_slice(), Some(s.d_log_std.as_slice()));
        s.actor.backward(kern, &state.actor, &al, &s.x, n, heads, (&mut s.d2, &mut s.d1), grad);

        // The entropy coefficient's loss -mean(log α · (log π + target_entropy)), log π detached.
        let mean_gap = s.log_pi.iter().map(|&l| l + c.target_entropy).sum::<f32>() * inv_n;
        ActorLoss { actor_loss, ent_coef_loss: -(state.log_ent_coef * mean_gap), ent_coef_grad: -mean_gap }
    }
}

#[cfg(test)]
mod tests;
