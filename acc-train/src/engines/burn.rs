//! The burn engine: the SAC losses on burn's modules, their gradients by burn's autodiff. It is
//! the reference the fused engine is checked against, and `--engine burn` trains with it.
//!
//! The modules are built from the engine-neutral [`SacState`] for each loss (a copy of the flat
//! parameters, burn's `[in, out]` weight layout), and the gradients are read back into flat
//! vectors in burn's visit order, which is [`crate::layout`]'s; Adam and the Polyak average are
//! [`crate::agent::Agent::update`]'s. Actions live in `[-1, 1]` inside the agent (what the
//! critics see and the replay buffer stores); the environment receives `action_scale · a`.
//!
//! All randomness (initial weights, exploration noise, the reparameterisation noise of each
//! update) comes from the run's ChaCha streams on the host, so a run is reproducible bit for bit
//! on one machine and burn's own RNG is never used.

use acc_core::random::Gaussian;
use burn::{
    module::{Module, Param, ParamId},
    nn::Linear,
    optim::GradientsParams,
    tensor::{Device, Tensor, TensorData, activation::relu},
};
use rand_chacha::ChaCha8Rng;

use super::{ActorLoss, Gradients, HALF_LN_2PI, Minibatch, SQUASH_EPS};
use crate::{
    config::{NetworkConfig, SacConfig},
    layout::Dense,
    state::{Layouts, SacState},
};

/// A linear layer holding `params[layer]` (burn's layout: `weight[in][out]`), tracked by
/// autodiff when `grad`.
fn linear(params: &[f32], l: &Dense, device: &Device, grad: bool) -> Linear {
    fn param<const D: usize>(v: &[f32], shape: [usize; D], device: &Device, grad: bool) -> Param<Tensor<D>> {
        let t = Tensor::from_data(TensorData::new(v.to_vec(), shape), device);
        Param::initialized(ParamId::new(), if grad { t.require_grad() } else { t })
    }
    Linear {
        weight: param(&params[l.weight()], [l.d_in, l.d_out], device, grad),
        bias: Some(param(&params[l.bias()], [l.d_out], device, grad)),
    }
}

/// The gradient of every parameter of `layers` (a module's, in visit order) into `grad` at the
/// layout's places (zero for a parameter the loss does not reach).
fn gradients_into(grads: &GradientsParams, layers: &[(&Linear, Dense)], grad: &mut [f32]) {
    fn copy<const D: usize>(t: Option<Tensor<D>>, out: &mut [f32]) {
        match t {
            Some(t) => out.copy_from_slice(&t.into_data().convert::<f32>().try_to_vec::<f32>().expect("f32 gradient")),
            None => out.fill(0.0),
        }
    }
    for (lin, l) in layers {
        copy(grads.get::<2>(lin.weight.id), &mut grad[l.weight()]);
        copy(lin.bias.as_ref().and_then(|b| grads.get::<1>(b.id)), &mut grad[l.bias()]);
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
    /// The actor holding `params` (laid out as `layouts.actor`).
    pub fn from_flat(params: &[f32], layouts: &Layouts, device: &Device, grad: bool) -> Self {
        let l = &layouts.actor;
        let lin = |d: &Dense| linear(params, d, device, grad);
        Actor { l1: lin(&l.l1), l2: lin(&l.l2), mean: lin(&l.mean), log_std: lin(&l.log_std) }
    }

    /// Mean and clamped log-std of the pre-tanh Gaussian, each `[batch, 1]`.
    pub fn forward(&self, obs: Tensor<2>, log_std_min: f32, log_std_max: f32) -> (Tensor<2>, Tensor<2>) {
        let h = relu(self.l2.forward(relu(self.l1.forward(obs))));
        (self.mean.forward(h.clone()), self.log_std.forward(h).clamp(log_std_min, log_std_max))
    }

    /// Its layers beside their places in the flat vector, in visit order.
    fn layers<'a>(&'a self, layouts: &Layouts) -> [(&'a Linear, Dense); 4] {
        let l = &layouts.actor;
        [(&self.l1, l.l1), (&self.l2, l.l2), (&self.mean, l.mean), (&self.log_std, l.log_std)]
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
    /// The twin critics holding `params` (laid out as `layouts.critic`).
    pub fn from_flat(params: &[f32], layouts: &Layouts, device: &Device, grad: bool) -> Self {
        let one = |l: &crate::layout::CriticLayout| {
            let lin = |d: &Dense| linear(params, d, device, grad);
            Critic { l1: lin(&l.l1), l2: lin(&l.l2), out: lin(&l.out) }
        };
        let [q1, q2] = &layouts.critic;
        TwinCritic { q1: one(q1), q2: one(q2) }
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

    /// Its layers beside their places in the flat vector, in visit order.
    fn layers<'a>(&'a self, layouts: &Layouts) -> [(&'a Linear, Dense); 6] {
        let [a, b] = &layouts.critic;
        let (q1, q2) = (&self.q1, &self.q2);
        [(&q1.l1, a.l1), (&q1.l2, a.l2), (&q1.out, a.out), (&q2.l1, b.l1), (&q2.l2, b.l2), (&q2.out, b.out)]
    }
}

/// The automatically tuned entropy coefficient `α = exp(log α)`.
#[derive(Module, Debug)]
pub struct EntCoef {
    /// `log α`, shape `[1]`.
    pub log_ent_coef: Param<Tensor<1>>,
}

/// The burn engine: the settings, the networks' layouts and the autodiff device.
pub struct BurnSac {
    /// The settings.
    pub config: SacConfig,
    layouts: Layouts,
    /// The autodiff device.
    pub device: Device,
}

impl std::fmt::Debug for BurnSac {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BurnSac").field("config", &self.config).field("device", &self.device).finish_non_exhaustive()
    }
}

fn host_tensor(data: &[f32], rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data.to_vec(), [rows, cols]), device)
}

fn scalar(t: Tensor<1>) -> f32 {
    t.into_scalar::<f32>()
}

/// `n` reparameterisation draws as a `[n, 1]` tensor.
fn noise(rng: &mut Gaussian<ChaCha8Rng>, n: usize, device: &Device) -> Tensor<2> {
    host_tensor(&(0..n).map(|_| rng.sample_f32()).collect::<Vec<_>>(), n, 1, device)
}

impl BurnSac {
    /// The engine for networks of `config`, on burn's pure-Rust CPU backend with autodiff.
    pub fn new(net: &NetworkConfig, config: &SacConfig) -> Self {
        BurnSac { config: config.clone(), layouts: Layouts::of(net), device: Device::flex().autodiff() }
    }
}

impl Gradients for BurnSac {
    fn ent_coef(&self, log_ent_coef: f32) -> f32 {
        let inner = self.device.clone().inner();
        scalar(Tensor::<1>::from_data(TensorData::new(vec![log_ent_coef], [1]), &inner).exp())
    }

    fn act(&mut self, s: &SacState, obs: &[f32], eps: f32) -> f32 {
        let inner = self.device.clone().inner();
        let actor = Actor::from_flat(&s.actor, &self.layouts, &inner, false);
        let (mean, log_std) =
            actor.forward(host_tensor(obs, 1, obs.len(), &inner), self.config.log_std_min, self.config.log_std_max);
        let (a, _) = squashed_sample(mean, log_std, host_tensor(&[eps], 1, 1, &inner));
        a.into_scalar::<f32>()
    }

    fn critic_loss(&mut self, on: Minibatch<'_>, rng: &mut Gaussian<ChaCha8Rng>, grad: &mut [f32]) -> f32 {
        let Minibatch { state: s, batch, ent_coef } = on;
        let (c, l, dev, n) = (&self.config, &self.layouts, &self.device, batch.len());
        let inner = dev.clone().inner();

        // The soft TD target, under no grad (on the inner backend).
        let target_q = {
            let actor = Actor::from_flat(&s.actor, l, &inner, false);
            let critic_target = TwinCritic::from_flat(&s.critic_target, l, &inner, false);
            let next_obs = host_tensor(&batch.next_obs, n, self.layouts.actor.l1.d_in, &inner);
            let (mean, log_std) = actor.forward(next_obs.clone(), c.log_std_min, c.log_std_max);
            let (next_a, next_log_pi) = squashed_sample(mean, log_std, noise(rng, n, &inner));
            let min_q_next = critic_target.min_q(next_obs, next_a);
            let rewards = host_tensor(&batch.rewards, n, 1, &inner);
            let terminated = host_tensor(&batch.terminated, n, 1, &inner);
            soft_target(rewards, terminated, min_q_next, next_log_pi, ent_coef, c.gamma)
        };

        // The critic loss and its gradient.
        let critic = TwinCritic::from_flat(&s.critic, l, dev, true);
        let (q1, q2) = critic.forward(
            host_tensor(&batch.obs, n, self.layouts.actor.l1.d_in, dev),
            host_tensor(&batch.actions, n, 1, dev),
        );
        let loss = critic_loss(q1, q2, target_q);
        let grads = GradientsParams::from_grads(loss.backward(), &critic);
        gradients_into(&grads, &critic.layers(l), grad);
        scalar(loss.inner())
    }

    fn actor_loss(&mut self, on: Minibatch<'_>, rng: &mut Gaussian<ChaCha8Rng>, grad: &mut [f32]) -> ActorLoss {
        let Minibatch { state: s, batch, ent_coef } = on;
        let (c, l, dev, n) = (&self.config, &self.layouts, &self.device, batch.len());
        let obs = host_tensor(&batch.obs, n, self.layouts.actor.l1.d_in, dev);

        // The actor loss through critics whose weights are not tracked: the gradient reaches ã.
        let actor = Actor::from_flat(&s.actor, l, dev, true);
        let (mean, log_std) = actor.forward(obs.clone(), c.log_std_min, c.log_std_max);
        let (a_pi, log_pi) = squashed_sample(mean, log_std, noise(rng, n, dev));
        let min_q_pi = TwinCritic::from_flat(&s.critic, l, dev, false).min_q(obs, a_pi);
        let actor_loss = (log_pi.clone().mul_scalar(ent_coef) - min_q_pi).mean();
        let grads = GradientsParams::from_grads(actor_loss.backward(), &actor);
        gradients_into(&grads, &actor.layers(l), grad);

        // The entropy coefficient's loss, log π detached, and its gradient.
        let log_alpha = Tensor::from_data(TensorData::new(vec![s.log_ent_coef], [1]), dev).require_grad();
        let ent = EntCoef { log_ent_coef: Param::initialized(ParamId::new(), log_alpha) };
        let ent_loss = ent_coef_loss(ent.log_ent_coef.val(), log_pi.inner(), c.target_entropy);
        let ent_grads = GradientsParams::from_grads(ent_loss.backward(), &ent);
        let ent_coef_grad = ent_grads.get::<1>(ent.log_ent_coef.id).map_or(0.0, scalar);
        ActorLoss { actor_loss: scalar(actor_loss.inner()), ent_coef_loss: scalar(ent_loss.inner()), ent_coef_grad }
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;

    /// Every float parameter of a module, in burn's visit order.
    fn params_of<M: Module>(m: &M) -> Vec<Vec<f32>> {
        struct Collect(Vec<Vec<f32>>);
        impl burn::module::ModuleVisitor for Collect {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                self.0.push(p.val().inner().into_data().convert::<f32>().try_to_vec::<f32>().expect("f32 data"));
            }
        }
        let mut c = Collect(Vec::new());
        m.visit(&mut c);
        c.0
    }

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
    fn burn_visits_the_parameters_in_the_layouts_order() {
        // Distinct values at every place of the flat vectors: burn's visit order must give them
        // back in order, parameter by parameter (weight, bias, weight, ...), each `[in, out]`.
        let cfg = NetworkConfig {
            actor_hidden1: 5,
            actor_hidden2: 7,
            critic_hidden1: 6,
            critic_hidden2: 4,
            ..NetworkConfig::default()
        };
        let l = Layouts::of(&cfg);
        let d = device();
        for (what, net, visited) in [
            ("actor", &l.actor_net, {
                let v: Vec<f32> = (0..l.actor_net.len()).map(|i| i as f32).collect();
                (v.clone(), params_of(&Actor::from_flat(&v, &l, &d, false)))
            }),
            ("twin critic", &l.critic_net, {
                let v: Vec<f32> = (0..l.critic_net.len()).map(|i| i as f32).collect();
                (v.clone(), params_of(&TwinCritic::from_flat(&v, &l, &d, false)))
            }),
        ] {
            let (flat, params) = visited;
            let expected = net.split(&flat);
            assert_eq!(
                params.len(),
                expected.len(),
                "burn's {what} has {} parameters, the layout {}",
                params.len(),
                expected.len()
            );
            for (k, (p, e)) in params.iter().zip(&expected).enumerate() {
                assert_eq!(
                    p, e,
                    "burn's visit order or weight layout changed: {what} parameter {k} is not the layout's"
                );
            }
        }
        // A weight is `[in, out]`: the first layer's first row is the weights out of input 0.
        let actor = Actor::from_flat(&(0..l.actor_net.len()).map(|i| i as f32).collect::<Vec<_>>(), &l, &d, false);
        assert_eq!(actor.l1.weight.val().dims(), [3, 5]);
    }

    #[test]
    fn actor_loss_leaves_critic_weights_without_gradient() {
        let d = device();
        let cfg = NetworkConfig::default().with_hidden(4);
        let l = Layouts::of(&cfg);
        let s = SacState::init(&cfg, &SacConfig::default(), &mut ChaCha8Rng::seed_from_u64(3));
        let (actor, critic) =
            (Actor::from_flat(&s.actor, &l, &d, true), TwinCritic::from_flat(&s.critic, &l, &d, false));
        let obs = host_tensor(&[10.0, 10.0, 17.5, 9.0, 11.0, 20.0], 2, 3, &d);
        let (mean, log_std) = actor.forward(obs.clone(), -20.0, 2.0);
        let (a, _) = squashed_sample(mean, log_std, t2(&[0.1, -0.1], &d));
        let loss = critic.min_q(obs, a).mean().neg();
        let grads = loss.backward();
        assert_eq!(GradientsParams::from_grads(grads, &critic).len(), 0, "critic weights got gradients");
    }
}
