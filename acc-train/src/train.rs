//! Training a run: its directory prepared ([`run::prepare`]), then the learner its configuration
//! names trains it ([`crate::sac`], [`crate::dagger`] or [`crate::linear`]).

use std::path::Path;

use crate::{
    Result,
    config::{Learner, TrainConfig},
    dagger, linear,
    progress::Observer,
    run::{self, Mode, Outcome},
    sac,
};

/// Trains `cfg` into `dir`. With [`Mode::Resume`], `cfg` is replaced by the run's own, and its
/// learner trains it.
pub fn train(dir: &Path, cfg: &TrainConfig, mode: Mode, obs: &mut dyn Observer) -> Result<Outcome> {
    let cfg = run::prepare(dir, cfg, mode)?;
    match cfg.learner {
        Learner::Sac => sac::train(dir, &cfg, mode, obs),
        Learner::Dagger => dagger::train(dir, &cfg, mode, obs),
        Learner::Linear => linear::train(dir, &cfg, mode, obs),
    }
}
