//! The engines of the SAC gradient step: what computes the losses and their gradients from a
//! [`SacState`] ([`Gradients`]), and the factory that builds the one a run names.
//!
//! - [`burn`]: burn's autodiff, the reference. The only module that names burn types; it builds
//!   its own autodiff device.
//! - [`fused`]: the same losses written out by hand on preallocated buffers, with the `gemm`
//!   crate's kernels (`fused`) or plain loops in a fixed order (`portable`).
//!
//! Both read the constants of the tanh-squashed Gaussian from here.

pub mod burn;
pub mod fused;

use acc_core::random::Gaussian;
use rand_chacha::ChaCha8Rng;

use crate::{
    config::{Engine, NetworkConfig, SacConfig},
    replay::Batch,
    state::SacState,
};

/// `ln(sqrt(2π))`, the Gaussian log-density's constant.
pub(crate) const HALF_LN_2PI: f32 = 0.918_938_5;
/// Added inside `log(1 - tanh(u)²)` as stable-baselines3 does.
pub(crate) const SQUASH_EPS: f32 = 1e-6;

/// The engine `engine` for the networks `net` and SAC's settings `sac`.
pub fn new(engine: Engine, net: &NetworkConfig, sac: &SacConfig) -> Box<dyn Gradients> {
    match engine {
        Engine::Burn => Box::new(self::burn::BurnSac::new(net, sac)),
        Engine::Fused => Box::new(fused::FusedSac::new(net, sac, fused::dense::Kernel::Gemm)),
        Engine::Portable => Box::new(fused::FusedSac::new(net, sac, fused::dense::Kernel::Portable)),
    }
}

/// What the actor's step measured, and the entropy coefficient's gradient (from the same
/// `log π`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActorLoss {
    /// `mean(α log π(ã|s) - min Q(s, ã))`.
    pub actor_loss: f32,
    /// `-mean(log α · (log π + target_entropy))`, `log π` detached.
    pub ent_coef_loss: f32,
    /// Its gradient with respect to `log α`: `-mean(log π + target_entropy)`.
    pub ent_coef_grad: f32,
}

/// What a loss is computed on: the state, the minibatch and the `α` of this update.
#[derive(Debug, Clone, Copy)]
pub struct Minibatch<'a> {
    /// The agent's parameters (the critics already stepped when the actor loss is asked for).
    pub state: &'a SacState,
    /// The sampled transitions.
    pub batch: &'a Batch,
    /// `α`, computed once at the start of the update.
    pub ent_coef: f32,
}

/// How an engine computes the SAC losses and their gradients from a [`SacState`].
///
/// The reparameterisation noise is drawn from `rng` in one order for every engine: the next
/// actions' noise (the target), then the current actions' (the actor loss), one value per sample.
pub trait Gradients: std::fmt::Debug {
    /// `α = exp(log α)`.
    fn ent_coef(&self, log_ent_coef: f32) -> f32;

    /// Samples an exploration action in `[-1, 1]` for one observation, with noise `eps ~ N(0, 1)`.
    fn act(&mut self, s: &SacState, obs: &[f32], eps: f32) -> f32;

    /// The soft TD target `y = r + γ (1 - terminated) (min Q'(s', a') - α log π(a'|s'))` under no
    /// grad (truncation is not termination: the target bootstraps through it), then the critic
    /// loss `½ Σ_i MSE(Q_i(s, a), y)`; writes its gradient with respect to `state.critic` into
    /// `grad` and returns the loss.
    fn critic_loss(&mut self, on: Minibatch<'_>, rng: &mut Gaussian<ChaCha8Rng>, grad: &mut [f32]) -> f32;

    /// The actor loss `mean(α log π(ã|s) - min Q(s, ã))`, `ã` reparameterised, through the
    /// critics of `state` (already stepped) whose weights get no gradient; writes its gradient
    /// with respect to `state.actor` into `grad`; with the same `log π`, the entropy coefficient's loss
    /// and gradient.
    fn actor_loss(&mut self, on: Minibatch<'_>, rng: &mut Gaussian<ChaCha8Rng>, grad: &mut [f32]) -> ActorLoss;
}
