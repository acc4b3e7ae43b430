//! The agent a run trains, whichever engine takes its gradient steps.
//!
//! burn's [`Sac`] owns the modules: with [`Engine::Burn`] it is stepped directly; with
//! [`Engine::Fused`] a [`FusedSac`] made from it is stepped, and is written back into it
//! whenever a checkpoint or the exported policy needs the modules. So both engines write the
//! same files.

use acc_core::random::Gaussian;
use rand_chacha::ChaCha8Rng;

use crate::{
    Error, Result,
    config::Engine,
    fused::{FusedSac, dense::Kernel},
    replay::Batch,
    sac::{Sac, UpdateStats},
};

/// A burn agent and, with the fused engine, its fused twin (which then holds the live state).
#[derive(Debug)]
pub struct Agent {
    sac: Sac,
    fused: Option<FusedSac>,
}

impl Agent {
    /// The agent `sac`, stepped by `engine` from now on.
    pub fn new(sac: Sac, engine: Engine) -> Result<Self> {
        let fused = match engine {
            Engine::Burn => None,
            Engine::Fused => Some(FusedSac::from_sac(&sac, Kernel::Gemm).map_err(Error::OptimiserState)?),
            Engine::Portable => Some(FusedSac::from_sac(&sac, Kernel::Portable).map_err(Error::OptimiserState)?),
        };
        Ok(Agent { sac, fused })
    }

    /// Samples an exploration action in `[-1, 1]` for one observation, with noise `eps ~ N(0, 1)`.
    pub fn act(&mut self, obs: [f32; 3], eps: f32) -> f32 {
        match &mut self.fused {
            Some(f) => f.act(obs, eps),
            None => self.sac.act(obs, eps),
        }
    }

    /// One gradient step on `batch`.
    pub fn update(&mut self, batch: &Batch, rng: &mut Gaussian<ChaCha8Rng>) -> UpdateStats {
        match &mut self.fused {
            Some(f) => f.update(batch, rng),
            None => self.sac.update(batch, rng),
        }
    }

    /// The burn agent holding the current state (for checkpoints and export).
    pub fn sac(&mut self) -> Result<&Sac> {
        if let Some(f) = &self.fused {
            f.write_into(&mut self.sac).map_err(Error::OptimiserState)?;
        }
        Ok(&self.sac)
    }
}
