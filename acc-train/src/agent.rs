//! The agent a run trains, and the SAC update, written once for every engine.
//!
//! The update reads top to bottom like CleanRL's `sac_continuous_action.py`: target under no
//! grad, critic loss, actor loss, entropy coefficient, Polyak update. What an engine does is
//! compute the losses and their gradients ([`Gradients`]): burn by autodiff, the fused engines by
//! hand on preallocated buffers ([`crate::engines`]). The state they read, the Adam steps on it
//! and the Polyak average are the same code for all of them ([`SacState`], [`Adam`]).
//!
//! [`Adam`]: crate::adam::Adam

use acc_core::random::Gaussian;
use rand_chacha::ChaCha8Rng;

use crate::{
    config::{Engine, NetworkConfig, SacConfig},
    engines::{self, Gradients, Minibatch},
    replay::Batch,
    state::SacState,
};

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
    /// The agent holding `state` (of the networks `net`), stepped by `engine` with SAC's settings
    /// `config`.
    pub fn new(net: &NetworkConfig, config: &SacConfig, state: SacState, engine: Engine) -> Self {
        let engine = engines::new(engine, net, config);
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
