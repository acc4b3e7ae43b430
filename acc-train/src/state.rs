//! The training state of SAC, owned by no engine: every parameter as one flat vector per
//! network (in [`crate::layout`]'s order), the Adam moments beside them, and `log α`.
//!
//! Both engines read it and write it through the one update in [`crate::agent`]; checkpoints
//! store it as it is (postcard), and the export reads the actor from it. So a checkpoint of one
//! engine resumes in the other, and `policy.accp` is written by the same code whichever trained.

use acc_core::random;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::{
    adam::Adam,
    config::{NetworkConfig, SacConfig},
    layout::{ActorLayout, CriticLayout, NetLayout},
};

/// The networks' layouts for one configuration.
#[derive(Debug, Clone)]
pub struct Layouts {
    /// The actor's layers.
    pub actor: ActorLayout,
    /// The actor's flat vector.
    pub actor_net: NetLayout,
    /// Both critics' layers (`q1`, `q2`).
    pub critic: [CriticLayout; 2],
    /// The twin critics' flat vector (the target critics have the same).
    pub critic_net: NetLayout,
}

impl Layouts {
    /// The layouts of the networks `c` describes.
    pub fn of(c: &NetworkConfig) -> Self {
        let (actor, actor_net) = ActorLayout::new(c.obs_dim(), c.actor_hidden1, c.actor_hidden2);
        let (critic, critic_net) = CriticLayout::twin(c.obs_dim(), c.critic_hidden1, c.critic_hidden2);
        Layouts { actor, actor_net, critic, critic_net }
    }
}

/// Parameters and optimiser states of the actor, the twin critics, their targets and `log α`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SacState {
    /// The actor's parameters.
    pub actor: Vec<f32>,
    /// Both online critics' parameters (`q1` then `q2`).
    pub critic: Vec<f32>,
    /// The Polyak-averaged target critics' parameters.
    pub critic_target: Vec<f32>,
    /// `log α`, the entropy coefficient's logarithm.
    pub log_ent_coef: f32,
    /// Adam over the actor.
    pub actor_adam: Adam,
    /// Adam over both critics.
    pub critic_adam: Adam,
    /// Adam over `log α`.
    pub ent_adam: Adam,
}

/// A layer's weights then its bias drawn as PyTorch initialises a linear layer:
/// `U(-1/√in, 1/√in)`, in the layout's order (burn's `[in, out]` weight).
fn draw_net(net: &NetLayout, rng: &mut ChaCha8Rng) -> Vec<f32> {
    let mut v = Vec::with_capacity(net.len());
    for l in net.layers() {
        let bound = 1.0 / (l.d_in as f32).sqrt();
        for _ in 0..l.d_in * l.d_out + l.d_out {
            v.push((2.0 * random::unit_f32(rng) - 1.0) * bound);
        }
    }
    v
}

impl SacState {
    /// A fresh agent for the networks `net`: weights drawn from `rng` (the actor's layers, then
    /// `q1`'s, then `q2`'s), the targets copies of the critics, `log α` from `sac`, no Adam state.
    pub fn init(net: &NetworkConfig, sac: &SacConfig, rng: &mut ChaCha8Rng) -> Self {
        let actor = Self::init_actor(net, rng);
        let critic = draw_net(&Layouts::of(net).critic_net, rng);
        SacState {
            actor_adam: Adam::new(actor.len()),
            critic_adam: Adam::new(critic.len()),
            ent_adam: Adam::new(1),
            critic_target: critic.clone(),
            actor,
            critic,
            log_ent_coef: sac.init_log_ent_coef,
        }
    }

    /// The actor of [`SacState::init`] alone: the first draws of `rng`, so the same actor (what
    /// DAgger trains; it has no critics).
    pub fn init_actor(net: &NetworkConfig, rng: &mut ChaCha8Rng) -> Vec<f32> {
        draw_net(&Layouts::of(net).actor_net, rng)
    }

    /// Whether every vector has the length `c`'s layouts give (a checkpoint of another shape
    /// does not): what differs, if anything.
    pub fn check_shape(&self, c: &NetworkConfig) -> Result<(), String> {
        let l = Layouts::of(c);
        let (a, k) = (l.actor_net.len(), l.critic_net.len());
        let lengths = [
            ("actor", self.actor.len(), a),
            ("critic", self.critic.len(), k),
            ("target critic", self.critic_target.len(), k),
            ("actor Adam first moment", self.actor_adam.moment_1.len(), a),
            ("actor Adam second moment", self.actor_adam.moment_2.len(), a),
            ("critic Adam first moment", self.critic_adam.moment_1.len(), k),
            ("critic Adam second moment", self.critic_adam.moment_2.len(), k),
            ("log α Adam first moment", self.ent_adam.moment_1.len(), 1),
            ("log α Adam second moment", self.ent_adam.moment_2.len(), 1),
        ];
        match lengths.iter().find(|(_, have, want)| have != want) {
            Some((what, have, want)) => Err(format!("{what} has {have} values where the configuration has {want}")),
            None => Ok(()),
        }
    }

    /// `θ' ← τ θ + (1 - τ) θ'` for every parameter of the target critics, in place.
    pub fn polyak(&mut self, tau: f32) {
        for (t, &o) in self.critic_target.iter_mut().zip(&self.critic) {
            *t = *t * (1.0 - tau) + o * tau;
        }
    }
}

#[cfg(test)]
mod tests {
    use rand_core::SeedableRng;

    use super::*;

    #[test]
    fn a_fresh_state_draws_pytorchs_bounds_and_copies_the_critics() {
        let c = NetworkConfig {
            actor_hidden1: 5,
            actor_hidden2: 7,
            critic_hidden1: 6,
            critic_hidden2: 4,
            ..Default::default()
        };
        let sac = SacConfig { init_log_ent_coef: -0.5, ..SacConfig::default() };
        let s = SacState::init(&c, &sac, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(
            s.actor,
            SacState::init_actor(&c, &mut ChaCha8Rng::seed_from_u64(3)),
            "the actor's draws come first"
        );
        s.check_shape(&c).unwrap();
        let l = Layouts::of(&c);
        // The first layer has 3 inputs: |w| ≤ 1/√3; the second 5: |w| ≤ 1/√5.
        assert!(s.actor[l.actor.l1.weight()].iter().all(|w| w.abs() <= 1.0 / 3f32.sqrt()));
        assert!(s.actor[l.actor.l2.weight()].iter().any(|w| w.abs() > 1.0 / 5f32.sqrt() * 0.5));
        assert!(s.actor[l.actor.l2.weight()].iter().all(|w| w.abs() <= 1.0 / 5f32.sqrt()));
        assert_eq!(s.critic, s.critic_target);
        assert_eq!((s.actor_adam.time, s.critic_adam.time, s.ent_adam.time), (0, 0, 0));
        assert_eq!(s.log_ent_coef, -0.5);
        let other = NetworkConfig { actor_hidden1: 6, ..c.clone() };
        assert!(s.check_shape(&other).unwrap_err().starts_with("actor has"));
    }

    #[test]
    fn polyak_by_hand() {
        let c = NetworkConfig::default().with_hidden(2);
        let mut s = SacState::init(&c, &SacConfig::default(), &mut ChaCha8Rng::seed_from_u64(1));
        s.critic.iter_mut().for_each(|x| *x = 1.0);
        s.critic_target.iter_mut().for_each(|x| *x = 0.0);
        s.polyak(0.25);
        assert!(s.critic_target.iter().all(|&t| t == 0.25));
    }
}
