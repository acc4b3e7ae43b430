//! The fused engine: the SAC update of [`crate::sac::Sac::update`] written out by hand on
//! preallocated buffers, with burn as its reference.
//!
//! What is fused: the bias and the ReLU into each layer's forward pass (one pass over the
//! output); the ReLU backward into the gradient products (a mask on the output gradient); Adam
//! in one pass over each network's flat parameter vector; the Polyak average in place. The
//! actor's loss needs the critics' gradient with respect to the action only, so the critics'
//! input gradient is computed for that one column (a matrix-vector product), and each sample's
//! gradient flows through the one critic that gave `min(Q1, Q2)`: the critics' rows are split
//! by which critic was the smaller, so the actor step back-propagates `n` rows through critics,
//! not `2n`. No tensor is allocated in the update.
//!
//! burn stays the owner of the modules: a fused agent is made from a burn [`Sac`] and written
//! back into one ([`FusedSac::from_sac`], [`FusedSac::write_into`]), parameters and Adam states
//! alike, so checkpoints, `export` and `policy.accp` are the same files whichever engine
//! trained. The fused update computes what burn's does, in another order of floating-point
//! operations: the engine test checks parameters, losses and `α` against burn after 1 and 50
//! updates from the same state on the same minibatches (tolerances stated there).

pub mod adam;
pub mod bridge;
pub mod dense;
pub mod layout;

use acc_core::random::Gaussian;
use burn::tensor::Bytes;
use rand_chacha::ChaCha8Rng;

use crate::{
    checkpoint,
    config::SacConfig,
    replay::Batch,
    sac::{HALF_LN_2PI, SQUASH_EPS, Sac, UpdateStats},
};
use adam::FlatAdam;
use dense::{Kernel, relu_mask};
use layout::{ActorLayout, CriticLayout, NetLayout, join};

/// The actor's activations for a batch of `n`.
#[derive(Debug, Default)]
struct ActorPass {
    h1: Vec<f32>,
    h2: Vec<f32>,
    mean: Vec<f32>,
    /// The log-std head's output before the clamp.
    log_std_raw: Vec<f32>,
}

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
    /// The critics' input `[obs, a]`, column-major `[n × 4]`.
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
    fn resize(&mut self, n: usize, c: &SacConfig) {
        if self.n == n {
            return;
        }
        let (a1, a2, c1, c2) = (c.actor_hidden1, c.actor_hidden2, c.critic_hidden1, c.critic_hidden2);
        self.n = n;
        self.x = vec![0.0; n * 4];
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

/// The fused agent: flat parameters, flat Adam states, and the buffers of its update.
#[derive(Debug)]
pub struct FusedSac {
    /// The settings.
    pub config: SacConfig,
    actor_layout: ActorLayout,
    actor_net: NetLayout,
    critic_layout: [CriticLayout; 2],
    critic_net: NetLayout,
    /// How the matrix products are computed.
    pub kernel: Kernel,
    /// The actor's parameters (burn's visit order and layout).
    pub actor: Vec<f32>,
    /// Both online critics' parameters (`q1` then `q2`).
    pub critic: Vec<f32>,
    /// The target critics' parameters.
    pub critic_target: Vec<f32>,
    /// `log α`.
    pub log_ent_coef: f32,
    actor_adam: FlatAdam,
    critic_adam: FlatAdam,
    ent_adam: FlatAdam,
    actor_grad: Vec<f32>,
    critic_grad: Vec<f32>,
    batch: Scratch,
    single: Scratch,
}

/// A column-major `[n × 3]` copy of row-major observations, into the first three columns of `x`.
fn observations_into(obs: &[f32], n: usize, x: &mut [f32]) {
    for (k, o) in obs.chunks_exact(3).enumerate() {
        for (j, &v) in o.iter().enumerate() {
            x[j * n + k] = v;
        }
    }
}

impl FusedSac {
    /// The fused twin of a burn agent (its parameters and its optimisers' states), multiplying
    /// with `kernel`.
    pub fn from_sac(sac: &Sac, kernel: Kernel) -> Result<Self, String> {
        let c = &sac.config;
        let (actor_layout, actor_net) = ActorLayout::new(c.actor_hidden1, c.actor_hidden2);
        let (critic_layout, critic_net) = CriticLayout::twin(c.critic_hidden1, c.critic_hidden2);
        let opt = |o: &burn::optim::ModuleOptimizer| o.into_bytes().map_err(|e| format!("{e:?}"));
        let actor_adam = bridge::flat_from_burn(&sac.actor, opt(&sac.actor_opt)?, actor_net.segments())?;
        let critic_adam = bridge::flat_from_burn(&sac.critic, opt(&sac.critic_opt)?, critic_net.segments())?;
        let ent_adam = bridge::flat_from_burn(&sac.ent, opt(&sac.ent_opt)?, &[1])?;
        Ok(FusedSac {
            config: c.clone(),
            kernel,
            actor: join(&checkpoint::params_of(&sac.actor), actor_net.segments())?,
            critic: join(&checkpoint::params_of(&sac.critic), critic_net.segments())?,
            critic_target: join(&checkpoint::params_of(&sac.critic_target), critic_net.segments())?,
            log_ent_coef: checkpoint::params_of(&sac.ent)[0][0],
            actor_grad: vec![0.0; actor_net.len()],
            critic_grad: vec![0.0; critic_net.len()],
            actor_layout,
            actor_net,
            critic_layout,
            critic_net,
            actor_adam,
            critic_adam,
            ent_adam,
            batch: Scratch::default(),
            single: Scratch::default(),
        })
    }

    /// Writes the parameters and the optimiser states into `sac` (built with the same config).
    pub fn write_into(&self, sac: &mut Sac) -> Result<(), String> {
        let split_a = |v: &[f32]| layout::split(v, self.actor_net.segments());
        let split_c = |v: &[f32]| layout::split(v, self.critic_net.segments());
        sac.actor = checkpoint::load_params(sac.actor.clone(), &split_a(&self.actor))?;
        sac.critic = checkpoint::load_params(sac.critic.clone(), &split_c(&self.critic))?;
        sac.critic_target = checkpoint::load_params(sac.critic_target.clone(), &split_c(&self.critic_target))?;
        sac.ent = checkpoint::load_params(sac.ent.clone(), &[vec![self.log_ent_coef]])?;
        let load = |o: burn::optim::ModuleOptimizer, b: Vec<u8>| {
            o.from_bytes(Bytes::from_bytes_vec(b)).map_err(|e| format!("{e:?}"))
        };
        let actor = bridge::burn_from_flat(&sac.actor, &self.actor_adam, self.actor_net.segments())?;
        let critic = bridge::burn_from_flat(&sac.critic, &self.critic_adam, self.critic_net.segments())?;
        let ent = bridge::burn_from_flat(&sac.ent, &self.ent_adam, &[1])?;
        sac.actor_opt = load(sac.actor_opt.clone(), actor)?;
        sac.critic_opt = load(sac.critic_opt.clone(), critic)?;
        sac.ent_opt = load(sac.ent_opt.clone(), ent)?;
        Ok(())
    }

    /// The current `α`.
    pub fn ent_coef(&self) -> f32 {
        libm::expf(self.log_ent_coef)
    }

    /// The actor's mean and raw log-std for the `n` observations in the first three columns of
    /// `s.x`.
    fn actor_forward(kern: Kernel, actor: &[f32], l: &ActorLayout, s: &mut Scratch) {
        let n = s.n;
        let p = &mut s.actor;
        kern.forward(&s.x, n, actor, &l.l1, &mut p.h1, true);
        kern.forward(&p.h1, n, actor, &l.l2, &mut p.h2, true);
        kern.forward(&p.h2, n, actor, &l.mean, &mut p.mean, false);
        kern.forward(&p.h2, n, actor, &l.log_std, &mut p.log_std_raw, false);
    }

    /// `a = tanh(mean + std·ε)` and `log π(a)` for the noise in `s.eps` (as [`crate::sac::squashed_sample`]).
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

    /// Both critics of `params` on `s.x` (its action column filled), activations kept.
    fn critics_forward(kern: Kernel, params: &[f32], layout: &[CriticLayout; 2], s: &mut Scratch) {
        let n = s.n;
        for (l, c) in layout.iter().zip(&mut s.critic) {
            kern.forward(&s.x, n, params, &l.l1, &mut c.a1, true);
            kern.forward(&c.a1, n, params, &l.l2, &mut c.a2, true);
            kern.forward(&c.a2, n, params, &l.out, &mut c.q, false);
        }
    }

    /// Samples an exploration action in `[-1, 1]` for one observation, with noise `eps ~ N(0, 1)`.
    pub fn act(&mut self, obs: [f32; 3], eps: f32) -> f32 {
        let s = &mut self.single;
        s.resize(1, &self.config);
        s.x[..3].copy_from_slice(&obs);
        Self::actor_forward(self.kernel, &self.actor, &self.actor_layout, s);
        s.eps[0] = eps;
        Self::squashed_sample(&self.config, s);
        s.action[0]
    }

    /// One gradient step on `batch`; `rng` supplies the reparameterisation noise (drawn in the
    /// order burn's update draws it).
    pub fn update(&mut self, batch: &Batch, rng: &mut Gaussian<ChaCha8Rng>) -> UpdateStats {
        let c = self.config.clone();
        let n = batch.len();
        let ent_coef = self.ent_coef();
        let kern = self.kernel;
        let s = &mut self.batch;
        s.resize(n, &c);
        let (al, cl) = (self.actor_layout, self.critic_layout);
        let inv_n = 1.0 / n as f32;

        // 1. The soft TD target, y = r + γ (1 - terminated) (min Q'(s', a') - α log π(a'|s')).
        observations_into(&batch.next_obs, n, &mut s.x);
        Self::actor_forward(kern, &self.actor, &al, s);
        s.eps.iter_mut().for_each(|e| *e = rng.sample_f32());
        Self::squashed_sample(&c, s);
        s.x[3 * n..].copy_from_slice(&s.action);
        Self::critics_forward(kern, &self.critic_target, &cl, s);
        for k in 0..n {
            let (q1, q2) = (s.critic[0].q[k], s.critic[1].q[k]);
            let min_q = if q2 < q1 { q2 } else { q1 };
            let soft_q = min_q - s.log_pi[k] * ent_coef;
            s.y[k] = batch.rewards[k] + (1.0 - batch.terminated[k]) * (soft_q * c.gamma);
        }

        // 2. Critic loss ½ Σ_i MSE(Q_i(s, a), y) and its gradient, then Adam.
        observations_into(&batch.obs, n, &mut s.x);
        s.x[3 * n..].copy_from_slice(&batch.actions);
        Self::critics_forward(kern, &self.critic, &cl, s);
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
            kern.param_grads(&pass.a2, n, &s.dq, &l.out, &mut self.critic_grad);
            kern.input_grad(&s.dq, n, &self.critic, &l.out, &mut s.d2);
            relu_mask(&mut s.d2[..n * c2], &pass.a2);
            kern.param_grads(&pass.a1, n, &s.d2, &l.l2, &mut self.critic_grad);
            kern.input_grad(&s.d2, n, &self.critic, &l.l2, &mut s.d1);
            relu_mask(&mut s.d1[..n * c1], &pass.a1);
            kern.param_grads(&s.x, n, &s.d1, &l.l1, &mut self.critic_grad);
        }
        self.critic_adam.step(&mut self.critic, &self.critic_grad, c.learning_rate, c.adam_epsilon);

        // 3. Actor loss mean(α log π(ã|s) - min Q(s, ã)), ã reparameterised, through the updated
        //    critics, whose weights get no gradient: only ∂Q/∂ã.
        Self::actor_forward(kern, &self.actor, &al, s);
        s.eps.iter_mut().for_each(|e| *e = rng.sample_f32());
        Self::squashed_sample(&c, s);
        s.x[3 * n..].copy_from_slice(&s.action);
        Self::critics_forward(kern, &self.critic, &cl, s);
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
            kern.input_grad(&s.dq[..m], m, &self.critic, &l.out, &mut s.d2);
            relu_mask(&mut s.d2[..m * c2], &s.sub_a2[..m * c2]);
            kern.input_grad(&s.d2, m, &self.critic, &l.l2, &mut s.d1);
            relu_mask(&mut s.d1[..m * c1], &s.sub_a1[..m * c1]);
            kern.input_column_grad(&s.d1, m, &self.critic, &l.l1, acc_core::OBS_DIM, &mut s.da_q);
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
        let (a1, a2) = (al.l1.d_out, al.l2.d_out);
        let p = &s.actor;
        kern.param_grads(&p.h2, n, &s.d_mean, &al.mean, &mut self.actor_grad);
        kern.param_grads(&p.h2, n, &s.d_log_std, &al.log_std, &mut self.actor_grad);
        kern.input_grad(&s.d_mean, n, &self.actor, &al.mean, &mut s.d2);
        kern.input_grad(&s.d_log_std, n, &self.actor, &al.log_std, &mut s.d1);
        for (d, &e) in s.d2[..n * a2].iter_mut().zip(&s.d1[..n * a2]) {
            *d += e;
        }
        relu_mask(&mut s.d2[..n * a2], &p.h2);
        kern.param_grads(&p.h1, n, &s.d2, &al.l2, &mut self.actor_grad);
        kern.input_grad(&s.d2, n, &self.actor, &al.l2, &mut s.d1);
        relu_mask(&mut s.d1[..n * a1], &p.h1);
        // The first three columns of `s.x` still hold the observations (only the action column
        // changed since the critic step).
        kern.param_grads(&s.x, n, &s.d1, &al.l1, &mut self.actor_grad);
        self.actor_adam.step(&mut self.actor, &self.actor_grad, c.learning_rate, c.adam_epsilon);

        // 4. Entropy coefficient: -mean(log α · (log π + target_entropy)), log π detached.
        let mean_gap = s.log_pi.iter().map(|&l| l + c.target_entropy).sum::<f32>() * inv_n;
        let ent_coef_loss = -(self.log_ent_coef * mean_gap);
        let mut log_alpha = [self.log_ent_coef];
        self.ent_adam.step(&mut log_alpha, &[-mean_gap], c.learning_rate, c.adam_epsilon);
        self.log_ent_coef = log_alpha[0];

        // 5. Polyak update of the target critics, in place.
        for (t, &o) in self.critic_target.iter_mut().zip(&self.critic) {
            *t = *t * (1.0 - c.tau) + o * c.tau;
        }

        UpdateStats { critic_loss, actor_loss, ent_coef, ent_coef_loss }
    }
}

#[cfg(test)]
mod tests;
