//! The agent a run trains, and the SAC update, written once for both engines.
//!
//! The update reads top to bottom like CleanRL's `sac_continuous_action.py`: target under no
//! grad, critic loss, actor loss, entropy coefficient, Polyak update. What an engine does is
//! compute the losses and their gradients ([`Gradients`]): burn by autodiff ([`crate::sac`]), the
//! fused engine by hand on preallocated buffers ([`crate::fused`]). The state they read, the
//! Adam steps on it and the Polyak average are the same code for both ([`SacState`], [`Adam`]).
//!
//! [`Adam`]: crate::adam::Adam

use acc_core::random::Gaussian;
use burn::tensor::Device;
use rand_chacha::ChaCha8Rng;

use crate::{
    config::{Engine, SacConfig},
    fused::{FusedSac, dense::Kernel},
    replay::Batch,
    sac::BurnSac,
    state::SacState,
};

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

/// The training state and the engine that takes its gradient steps.
#[derive(Debug)]
pub struct Agent {
    /// The settings.
    pub config: SacConfig,
    /// Parameters and optimiser states (what checkpoints store).
    pub state: SacState,
    engine: Box<dyn Gradients>,
    actor_grad: Vec<f32>,
    critic_grad: Vec<f32>,
}

impl Agent {
    /// The agent holding `state`, stepped by `engine` (burn's runs on `device`, an autodiff
    /// device; the fused engines use none).
    pub fn new(config: &SacConfig, state: SacState, engine: Engine, device: &Device) -> Self {
        let engine: Box<dyn Gradients> = match engine {
            Engine::Burn => Box::new(BurnSac::new(config, device)),
            Engine::Fused => Box::new(FusedSac::new(config, Kernel::Gemm)),
            Engine::Portable => Box::new(FusedSac::new(config, Kernel::Portable)),
        };
        Agent {
            config: config.clone(),
            actor_grad: vec![0.0; state.actor.len()],
            critic_grad: vec![0.0; state.critic.len()],
            state,
            engine,
        }
    }

    /// Samples an exploration action in `[-1, 1]` for one observation, with noise `eps ~ N(0, 1)`.
    pub fn act(&mut self, obs: &[f32], eps: f32) -> f32 {
        self.engine.act(&self.state, obs, eps)
    }

    /// The current `α`, as the engine computes it.
    pub fn ent_coef(&self) -> f32 {
        self.engine.ent_coef(self.state.log_ent_coef)
    }

    /// One gradient step on `batch`; `rng` supplies the reparameterisation noise.
    pub fn update(&mut self, batch: &Batch, rng: &mut Gaussian<ChaCha8Rng>) -> UpdateStats {
        let c = &self.config;
        let s = &mut self.state;
        let ent_coef = self.engine.ent_coef(s.log_ent_coef);

        // 1–2. The soft TD target under no grad, the critic loss, and Adam on the critics.
        let on = Minibatch { state: s, batch, ent_coef };
        let critic_loss = self.engine.critic_loss(on, rng, &mut self.critic_grad);
        s.critic_adam.step(&mut s.critic, &self.critic_grad, c.learning_rate, c.adam_epsilon);

        // 3. The actor loss through the stepped critics, and Adam on the actor.
        let a = self.engine.actor_loss(Minibatch { state: s, batch, ent_coef }, rng, &mut self.actor_grad);
        s.actor_adam.step(&mut s.actor, &self.actor_grad, c.learning_rate, c.adam_epsilon);

        // 4. The entropy coefficient: Adam on log α.
        let mut log_alpha = [s.log_ent_coef];
        s.ent_adam.step(&mut log_alpha, &[a.ent_coef_grad], c.learning_rate, c.adam_epsilon);
        s.log_ent_coef = log_alpha[0];

        // 5. Polyak update of the target critics.
        s.polyak(c.tau);

        UpdateStats { critic_loss, actor_loss: a.actor_loss, ent_coef, ent_coef_loss: a.ent_coef_loss }
    }
}
