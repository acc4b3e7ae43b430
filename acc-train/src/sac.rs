//! Soft Actor-Critic on burn, read top to bottom like CleanRL's `sac_continuous_action.py`:
//! target under no grad, critic loss, actor loss, entropy coefficient, Polyak update.
//!
//! Actions live in `[-1, 1]` inside the agent (what the critics see and the replay buffer
//! stores); the environment receives `action_scale · a`.
//!
//! All randomness (initial weights, exploration noise, the reparameterisation noise of each
//! update) comes from the run's ChaCha streams on the host, so a run is reproducible bit for bit
//! on one machine and burn's own RNG is never used.

use acc_core::random::{self, Gaussian};
use burn::{
    module::{Module, Param, ParamId},
    nn::Linear,
    optim::{GradientsParams, ModuleOptimizer},
    tensor::{Device, Tensor, TensorData, activation::relu},
};
use rand_chacha::ChaCha8Rng;

use crate::{adam::FlushingAdam, config::SacConfig, replay::Batch};

/// `ln(sqrt(2π))`, the Gaussian log-density's constant.
pub(crate) const HALF_LN_2PI: f32 = 0.918_938_5;
/// Added inside `log(1 - tanh(u)²)` as stable-baselines3 does.
pub(crate) const SQUASH_EPS: f32 = 1e-6;

impl SacConfig {
    /// Builds the agent on `device` (an autodiff device), with weights drawn from `rng`; its
    /// optimisers are [`FlushingAdam`] (burn's Adam, subnormal moments flushed to zero).
    pub fn init(&self, device: &Device, rng: &mut ChaCha8Rng) -> Sac {
        self.init_with(device, rng, FlushingAdam::new(self.adam_epsilon))
    }

    /// [`SacConfig::init`] with the given optimiser for the actor, the critics and `log α`
    /// (e.g. with flushing off, for comparisons).
    pub fn init_with(&self, device: &Device, rng: &mut ChaCha8Rng, adam: FlushingAdam) -> Sac {
        let mut ids = IdGen(1);
        let actor = Actor::new(self, device, rng, &mut ids);
        let critic = TwinCritic::new(self, device, rng, &mut ids);
        // The targets start as copies and are never differentiated: keep them off autodiff.
        let critic_target = critic.valid();
        let ent = EntCoef {
            log_ent_coef: Param::initialized(
                ids.next(),
                Tensor::from_data(TensorData::new(vec![self.init_log_ent_coef], [1]), device).require_grad(),
            ),
        };
        Sac {
            config: self.clone(),
            actor,
            critic,
            critic_target,
            ent,
            actor_opt: ModuleOptimizer::from(adam.clone()),
            critic_opt: ModuleOptimizer::from(adam.clone()),
            ent_opt: ModuleOptimizer::from(adam),
            device: device.clone(),
        }
    }
}

/// Hands out deterministic parameter ids, so a checkpoint's optimiser state (keyed by id)
/// matches the parameters of an agent rebuilt on resume.
struct IdGen(u64);

impl IdGen {
    fn next(&mut self) -> ParamId {
        self.0 += 1;
        ParamId::from(self.0)
    }
}

/// A linear layer initialised as PyTorch does (`U(-1/√in, 1/√in)` for weights and biases),
/// from the run's generator. burn's layout: `weight[in][out]`.
fn linear(d_in: usize, d_out: usize, device: &Device, rng: &mut ChaCha8Rng, ids: &mut IdGen) -> Linear {
    let bound = 1.0 / (d_in as f32).sqrt();
    let mut uniform = |n: usize| -> Vec<f32> { (0..n).map(|_| (2.0 * random::unit_f32(rng) - 1.0) * bound).collect() };
    let w = uniform(d_in * d_out);
    let b = uniform(d_out);
    Linear {
        weight: Param::initialized(
            ids.next(),
            Tensor::from_data(TensorData::new(w, [d_in, d_out]), device).require_grad(),
        ),
        bias: Some(Param::initialized(
            ids.next(),
            Tensor::from_data(TensorData::new(b, [d_out]), device).require_grad(),
        )),
    }
}

/// The squashed-Gaussian actor: observation → two ReLU layers → mean and log-std heads.
#[derive(Module, Debug)]
pub struct Actor {
    /// Observation to first hidden layer.
    pub l1: Linear,
    /// First to second hidden layer.
    pub l2: Linear,
    /// Mean head (pre-tanh).
    pub mean: Linear,
    /// Log-standard-deviation head.
    pub log_std: Linear,
}

impl Actor {
    fn new(c: &SacConfig, device: &Device, rng: &mut ChaCha8Rng, ids: &mut IdGen) -> Self {
        Actor {
            l1: linear(acc_core::OBS_DIM, c.actor_hidden1, device, rng, ids),
            l2: linear(c.actor_hidden1, c.actor_hidden2, device, rng, ids),
            mean: linear(c.actor_hidden2, acc_core::ACT_DIM, device, rng, ids),
            log_std: linear(c.actor_hidden2, acc_core::ACT_DIM, device, rng, ids),
        }
    }

    /// Mean and clamped log-std of the pre-tanh Gaussian, each `[batch, 1]`.
    pub fn forward(&self, obs: Tensor<2>, log_std_min: f32, log_std_max: f32) -> (Tensor<2>, Tensor<2>) {
        let h = relu(self.l2.forward(relu(self.l1.forward(obs))));
        (self.mean.forward(h.clone()), self.log_std.forward(h).clamp(log_std_min, log_std_max))
    }
}

/// Reparameterised sample of the tanh-squashed Gaussian: with `u = mean + std·ε`, the action
/// `a = tanh(u)` in `[-1, 1]` and its log-probability
/// `log N(u; mean, std) - log(1 - a² + 1e-6)` (stable-baselines3's correction), each `[batch, 1]`.
pub fn squashed_sample(mean: Tensor<2>, log_std: Tensor<2>, eps: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
    let u = mean + log_std.clone().exp() * eps.clone();
    let a = u.tanh();
    let gauss = eps.powi_scalar(2).mul_scalar(-0.5) - log_std - HALF_LN_2PI;
    let squash = (a.clone().powi_scalar(2).neg() + (1.0 + SQUASH_EPS)).log();
    (a, (gauss - squash).sum_dim(1))
}

/// One Q-network `Q(obs, a)` on the concatenation `[v, v_lead, d, a]`.
#[derive(Module, Debug)]
pub struct Critic {
    /// Input to first hidden layer.
    pub l1: Linear,
    /// First to second hidden layer.
    pub l2: Linear,
    /// Second hidden layer to the value.
    pub out: Linear,
}

impl Critic {
    fn new(c: &SacConfig, device: &Device, rng: &mut ChaCha8Rng, ids: &mut IdGen) -> Self {
        Critic {
            l1: linear(acc_core::OBS_DIM + acc_core::ACT_DIM, c.critic_hidden1, device, rng, ids),
            l2: linear(c.critic_hidden1, c.critic_hidden2, device, rng, ids),
            out: linear(c.critic_hidden2, 1, device, rng, ids),
        }
    }

    /// `Q(x)` for `x = [obs, a]`, `[batch, 1]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.out.forward(relu(self.l2.forward(relu(self.l1.forward(x)))))
    }
}

/// The two critics of clipped double-Q learning.
#[derive(Module, Debug)]
pub struct TwinCritic {
    /// First critic.
    pub q1: Critic,
    /// Second critic.
    pub q2: Critic,
}

impl TwinCritic {
    fn new(c: &SacConfig, device: &Device, rng: &mut ChaCha8Rng, ids: &mut IdGen) -> Self {
        TwinCritic { q1: Critic::new(c, device, rng, ids), q2: Critic::new(c, device, rng, ids) }
    }

    /// Both values for observations `obs` and unit actions `a`.
    pub fn forward(&self, obs: Tensor<2>, a: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        let x = Tensor::cat(vec![obs, a], 1);
        (self.q1.forward(x.clone()), self.q2.forward(x))
    }

    /// `min(Q1, Q2)`.
    pub fn min_q(&self, obs: Tensor<2>, a: Tensor<2>) -> Tensor<2> {
        let (q1, q2) = self.forward(obs, a);
        q1.min_pair(q2)
    }
}

/// The automatically tuned entropy coefficient `α = exp(log α)`.
#[derive(Module, Debug)]
pub struct EntCoef {
    /// `log α`, shape `[1]`.
    pub log_ent_coef: Param<Tensor<1>>,
}

/// What one gradient step measured.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UpdateStats {
    /// `½ (MSE(Q1, y) + MSE(Q2, y))`.
    pub critic_loss: f32,
    /// `mean(α log π - min Q)`.
    pub actor_loss: f32,
    /// `α` used in this step.
    pub ent_coef: f32,
    /// `-mean(log α · (log π + target_entropy))`.
    pub ent_coef_loss: f32,
}

/// The agent: networks, targets, entropy coefficient and their optimisers.
pub struct Sac {
    /// The settings it was built with.
    pub config: SacConfig,
    /// The policy.
    pub actor: Actor,
    /// The online critics.
    pub critic: TwinCritic,
    /// The Polyak-averaged target critics (not differentiated).
    pub critic_target: TwinCritic,
    /// The entropy coefficient.
    pub ent: EntCoef,
    /// Adam over the actor.
    pub actor_opt: ModuleOptimizer,
    /// Adam over both critics.
    pub critic_opt: ModuleOptimizer,
    /// Adam over `log α`.
    pub ent_opt: ModuleOptimizer,
    /// The autodiff device.
    pub device: Device,
}

impl std::fmt::Debug for Sac {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sac").field("config", &self.config).field("device", &self.device).finish_non_exhaustive()
    }
}

fn host_tensor(data: &[f32], rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data.to_vec(), [rows, cols]), device)
}

fn scalar(t: Tensor<1>) -> f32 {
    t.into_scalar::<f32>()
}

impl Sac {
    /// The current `α`.
    pub fn ent_coef(&self) -> f32 {
        scalar(self.ent.log_ent_coef.val().inner().exp())
    }

    /// Samples an exploration action in `[-1, 1]` for one observation, with noise `eps ~ N(0, 1)`.
    pub fn act(&self, obs: [f32; 3], eps: f32) -> f32 {
        let inner = self.device.clone().inner();
        let actor = self.actor.valid();
        let (mean, log_std) =
            actor.forward(host_tensor(&obs, 1, 3, &inner), self.config.log_std_min, self.config.log_std_max);
        let (a, _) = squashed_sample(mean, log_std, host_tensor(&[eps], 1, 1, &inner));
        a.into_scalar::<f32>()
    }

    /// The deterministic action `tanh(mean)` in `[-1, 1]` for one observation.
    pub fn act_deterministic(&self, obs: [f32; 3]) -> f32 {
        let inner = self.device.clone().inner();
        let (mean, _) = self.actor.valid().forward(
            host_tensor(&obs, 1, 3, &inner),
            self.config.log_std_min,
            self.config.log_std_max,
        );
        mean.tanh().into_scalar::<f32>()
    }

    /// One gradient step on `batch`; `rng` supplies the reparameterisation noise.
    pub fn update(&mut self, batch: &Batch, rng: &mut Gaussian<ChaCha8Rng>) -> UpdateStats {
        let c = &self.config;
        let n = batch.len();
        let dev = &self.device;
        let inner = dev.clone().inner();
        let noise = |rng: &mut Gaussian<ChaCha8Rng>, device: &Device| {
            host_tensor(&(0..n).map(|_| rng.sample_f32()).collect::<Vec<_>>(), n, 1, device)
        };
        let obs = host_tensor(&batch.obs, n, 3, dev);
        let actions = host_tensor(&batch.actions, n, 1, dev);
        let ent_coef = self.ent_coef();

        // 1. The soft TD target, under no grad: y = r + γ (1 - terminated) (min Q'(s', a') - α log π(a'|s')).
        //    Truncation (the chunk's time limit) is not termination: the target bootstraps through it.
        let target_q = {
            let next_obs = host_tensor(&batch.next_obs, n, 3, &inner);
            let (mean, log_std) = self.actor.valid().forward(next_obs.clone(), c.log_std_min, c.log_std_max);
            let (next_a, next_log_pi) = squashed_sample(mean, log_std, noise(rng, &inner));
            let min_q_next = self.critic_target.min_q(next_obs, next_a);
            let rewards = host_tensor(&batch.rewards, n, 1, &inner);
            let terminated = host_tensor(&batch.terminated, n, 1, &inner);
            soft_target(rewards, terminated, min_q_next, next_log_pi, ent_coef, c.gamma)
        };

        // 2. Critic loss: ½ Σ_i MSE(Q_i(s, a), y).
        let (q1, q2) = self.critic.forward(obs.clone(), actions);
        let critic_loss = critic_loss(q1, q2, target_q);
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critic);
        self.critic = self.critic_opt.step(c.learning_rate, self.critic.clone(), grads);

        // 3. Actor loss: mean(α log π(ã|s) - min Q(s, ã)), ã reparameterised. The critics are
        //    frozen here: the gradient reaches ã, not their weights.
        let (mean, log_std) = self.actor.forward(obs.clone(), c.log_std_min, c.log_std_max);
        let (a_pi, log_pi) = squashed_sample(mean, log_std, noise(rng, dev));
        let min_q_pi = self.critic.clone().no_grad().min_q(obs, a_pi);
        let actor_loss = (log_pi.clone().mul_scalar(ent_coef) - min_q_pi).mean();
        let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        self.actor = self.actor_opt.step(c.learning_rate, self.actor.clone(), grads);

        // 4. Entropy coefficient: -mean(log α · (log π + target_entropy)), log π detached.
        let ent_coef_loss = ent_coef_loss(self.ent.log_ent_coef.val(), log_pi.inner(), c.target_entropy);
        let grads = GradientsParams::from_grads(ent_coef_loss.backward(), &self.ent);
        self.ent = self.ent_opt.step(c.learning_rate, self.ent.clone(), grads);

        // 5. Polyak update of the target critics.
        self.critic_target = polyak(self.critic_target.clone(), &self.critic.valid(), c.tau);

        UpdateStats {
            critic_loss: scalar(critic_loss.inner()),
            actor_loss: scalar(actor_loss.inner()),
            ent_coef,
            ent_coef_loss: scalar(ent_coef_loss.inner()),
        }
    }
}

/// The soft TD target `y = r + γ (1 - terminated) (min Q' - α log π')`, `[batch, 1]`.
pub fn soft_target(
    rewards: Tensor<2>,
    terminated: Tensor<2>,
    min_q_next: Tensor<2>,
    next_log_pi: Tensor<2>,
    ent_coef: f32,
    gamma: f32,
) -> Tensor<2> {
    let soft_q = min_q_next - next_log_pi.mul_scalar(ent_coef);
    rewards + (terminated.neg() + 1.0) * soft_q.mul_scalar(gamma)
}

/// `½ (MSE(Q1, y) + MSE(Q2, y))`, stable-baselines3's critic loss.
pub fn critic_loss(q1: Tensor<2>, q2: Tensor<2>, target: Tensor<2>) -> Tensor<1> {
    ((q1 - target.clone()).powi_scalar(2).mean() + (q2 - target).powi_scalar(2).mean()).mul_scalar(0.5)
}

/// `-mean(log α · (log π + target_entropy))` with `log π` treated as a constant; its gradient
/// with respect to `log α` is `-mean(log π + target_entropy)`.
pub fn ent_coef_loss(log_ent_coef: Tensor<1>, log_pi: Tensor<2>, target_entropy: f32) -> Tensor<1> {
    (log_ent_coef.unsqueeze_dim::<2>(0) * (log_pi.detach() + target_entropy)).mean().neg()
}

fn polyak_linear(target: Linear, online: &Linear, tau: f32) -> Linear {
    let mix1 = |t: Tensor<1>, o: Tensor<1>| t.mul_scalar(1.0 - tau) + o.mul_scalar(tau);
    let mix2 = |t: Tensor<2>, o: Tensor<2>| t.mul_scalar(1.0 - tau) + o.mul_scalar(tau);
    let w = online.weight.val();
    let b = online.bias.as_ref().map(Param::val);
    Linear {
        weight: target.weight.map(|t| mix2(t, w)),
        bias: match (target.bias, b) {
            (Some(t), Some(b)) => Some(t.map(|t| mix1(t, b))),
            (t, _) => t,
        },
    }
}

fn polyak_critic(target: Critic, online: &Critic, tau: f32) -> Critic {
    Critic {
        l1: polyak_linear(target.l1, &online.l1, tau),
        l2: polyak_linear(target.l2, &online.l2, tau),
        out: polyak_linear(target.out, &online.out, tau),
    }
}

/// `θ' ← τ θ + (1 - τ) θ'` for every parameter of the twin critics.
pub fn polyak(target: TwinCritic, online: &TwinCritic, tau: f32) -> TwinCritic {
    TwinCritic { q1: polyak_critic(target.q1, &online.q1, tau), q2: polyak_critic(target.q2, &online.q2, tau) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::checkpoint::params_of;
    use rand_core::SeedableRng;

    fn device() -> Device {
        Device::flex().autodiff()
    }

    fn t2(v: &[f32], device: &Device) -> Tensor<2> {
        host_tensor(v, v.len(), 1, device)
    }

    fn vals<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.inner().into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
    }

    fn close(a: f32, b: f64, tol: f64) {
        assert!(((a as f64) - b).abs() < tol, "{a} vs {b}");
    }

    #[test]
    fn tanh_gaussian_log_probability_by_hand() {
        let d = device();
        let (mean, log_std, eps) = ([0.5f32, -1.0, 0.0], [-1.0f32, 0.3, -20.0], [0.3f32, -2.0, 1.0]);
        let (a, logp) = squashed_sample(t2(&mean, &d), t2(&log_std, &d), t2(&eps, &d));
        let (a, logp) = (vals(a), vals(logp));
        for i in 0..3 {
            let (m, ls, e) = (mean[i] as f64, log_std[i] as f64, eps[i] as f64);
            let u = m + ls.exp() * e;
            let act = u.tanh();
            let expected = -0.5 * e * e - ls - 0.5 * (2.0 * std::f64::consts::PI).ln() - (1.0 - act * act + 1e-6).ln();
            close(a[i], act, 1e-6);
            close(logp[i], expected, 1e-4);
        }
    }

    #[test]
    fn soft_target_bootstraps_unless_terminated() {
        let d = device();
        let y = vals(soft_target(
            t2(&[1.0, 1.0], &d),
            t2(&[0.0, 1.0], &d),
            t2(&[10.0, 10.0], &d),
            t2(&[-2.0, -2.0], &d),
            0.5,
            0.9,
        ));
        // not terminated: 1 + 0.9 (10 + 0.5·2) = 10.9; terminated: 1
        close(y[0], 10.9, 1e-5);
        close(y[1], 1.0, 1e-6);
        let l = vals(critic_loss(t2(&[1.0, 2.0], &d), t2(&[0.0, 0.0], &d), t2(&[0.0, 1.0], &d)));
        // ½ ((1 + 1)/2 + (0 + 1)/2) = 0.75
        close(l[0], 0.75, 1e-6);
    }

    #[test]
    fn ent_coef_loss_value_and_gradient_by_hand() {
        let d = device();
        let log_alpha = Tensor::<1>::from_data(TensorData::new(vec![0.2f32], [1]), &d).require_grad();
        let log_pi = t2(&[-0.5, 1.5, 0.0], &d);
        let loss = ent_coef_loss(log_alpha.clone(), log_pi, -1.0);
        // mean(log π + target) = (-1.5 + 0.5 - 1) / 3 = -2/3; loss = -0.2 · (-2/3); d/dlog α = 2/3
        close(vals(loss.clone())[0], 0.2 * 2.0 / 3.0, 1e-6);
        let grads = loss.backward();
        close(vals(log_alpha.grad(&grads).unwrap())[0], 2.0 / 3.0, 1e-6);
    }

    #[test]
    fn ent_coef_adam_step_by_hand() {
        // Adam's first step moves a parameter by -lr · g / (|g| + ε) ≈ -lr · sign(g).
        let d = device();
        let cfg = SacConfig {
            critic_hidden1: 2,
            critic_hidden2: 2,
            actor_hidden1: 2,
            actor_hidden2: 2,
            ..SacConfig::default()
        };
        let mut sac = cfg.init(&d, &mut ChaCha8Rng::seed_from_u64(0));
        let loss = ent_coef_loss(sac.ent.log_ent_coef.val(), t2(&[0.5, 0.5], &d), -1.0);
        // gradient = -mean(0.5 - 1) = 0.5 > 0, so log α goes down by lr
        let grads = GradientsParams::from_grads(loss.backward(), &sac.ent);
        sac.ent = sac.ent_opt.step(cfg.learning_rate, sac.ent.clone(), grads);
        close(vals(sac.ent.log_ent_coef.val())[0], -3e-4, 1e-8);
    }

    #[test]
    fn polyak_by_hand() {
        let d = device();
        let cfg = SacConfig {
            critic_hidden1: 3,
            critic_hidden2: 2,
            actor_hidden1: 2,
            actor_hidden2: 2,
            ..SacConfig::default()
        };
        let a = cfg.init(&d, &mut ChaCha8Rng::seed_from_u64(1));
        let b = cfg.init(&d, &mut ChaCha8Rng::seed_from_u64(2));
        let mixed = polyak(a.critic.valid(), &b.critic.valid(), 0.25);
        let (pa, pb, pm) = (params_of(&a.critic), params_of(&b.critic), params_of(&mixed));
        assert_eq!(pm.len(), 12);
        for ((x, y), m) in pa.iter().zip(&pb).zip(&pm) {
            for ((x, y), m) in x.iter().zip(y).zip(m) {
                close(*m, 0.75 * *x as f64 + 0.25 * *y as f64, 1e-6);
            }
        }
    }

    #[test]
    fn actor_loss_leaves_critic_weights_without_gradient() {
        let d = device();
        let cfg = SacConfig {
            critic_hidden1: 4,
            critic_hidden2: 4,
            actor_hidden1: 4,
            actor_hidden2: 4,
            ..SacConfig::default()
        };
        let sac = cfg.init(&d, &mut ChaCha8Rng::seed_from_u64(3));
        let obs = host_tensor(&[10.0, 10.0, 17.5, 9.0, 11.0, 20.0], 2, 3, &d);
        let (mean, log_std) = sac.actor.forward(obs.clone(), -20.0, 2.0);
        let (a, _) = squashed_sample(mean, log_std, t2(&[0.1, -0.1], &d));
        let loss = sac.critic.clone().no_grad().min_q(obs, a).mean().neg();
        let grads = loss.backward();
        assert_eq!(GradientsParams::from_grads(grads, &sac.critic).len(), 0, "critic weights got gradients");
    }
}
