//! The reference controllers every evaluation puts beside the learned policies, named once:
//! the tuned classical laws (IDM, CTH, CTH on a filtered lead speed, CTH on a predicted lead
//! speed) and the oracle that knows the noise-free lead speed (see [`acc_core::classical`]).

use acc_core::{
    classical::{Cth, FilteredCth, Idm, OracleCth, PredictedCth, Predictor},
    envelope::{Envelope, Watch},
};
use acc_host::{
    profiles::LevelProfiles,
    rollout::{self, Rollout},
    scenario_run::{Driver, behind},
};

use crate::{Error, Result};

/// A reference controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// The Intelligent Driver Model, tuned.
    Idm,
    /// The constant-time-headway law, tuned: two gains.
    Cth,
    /// The same law on an exponentially filtered lead speed: a classical controller given a
    /// history of readings.
    FilteredCth,
    /// The same law on a linear prediction of the coming step's lead speed from exponential
    /// filters of the readings: the most a classical controller here makes of their history.
    PredictedCth,
    /// The same law on the noise-free lead speed of the coming step, which no causal controller
    /// knows.
    Oracle,
}

impl Anchor {
    /// Every anchor, in the order reports list them.
    pub const ALL: [Anchor; 5] = [Anchor::Idm, Anchor::Cth, Anchor::FilteredCth, Anchor::PredictedCth, Anchor::Oracle];

    /// The name in run lists, directories and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Anchor::Idm => "idm",
            Anchor::Cth => "cth",
            Anchor::FilteredCth => "cth-filtered",
            Anchor::PredictedCth => "cth-predicted",
            Anchor::Oracle => "oracle",
        }
    }

    /// The anchor of a name.
    pub fn from_name(name: &str) -> Option<Anchor> {
        Anchor::ALL.into_iter().find(|a| a.name() == name)
    }

    /// What it is, for titles.
    pub const fn title(self) -> &'static str {
        match self {
            Anchor::Idm => "IDM (tuned)",
            Anchor::Cth => "CTH (tuned)",
            Anchor::FilteredCth => "CTH on a filtered lead speed (tuned)",
            Anchor::PredictedCth => "CTH on a predicted lead speed (fitted and tuned)",
            Anchor::Oracle => "oracle: CTH on the noise-free lead speed (tuned)",
        }
    }

    /// The anchor in closed loop over the test sequence of `profiles`, behind `envelope` (or
    /// none).
    ///
    /// # Errors
    ///
    /// [`Error::NoNoiseFreeProfile`] for the oracle on profiles read from files; a rollout error.
    pub fn rollout(self, profiles: &LevelProfiles, envelope: Option<Envelope>) -> Result<Rollout> {
        let lead = profiles.test_sequence();
        let lengths = profiles.lengths();
        let mut watch = envelope.map(Watch::new);
        let mut limit = |o, a| watch.as_mut().map_or(a, |e| e.apply_si(a, &o));
        let r = match self {
            Anchor::Idm => rollout::run(&lead, lengths, |o| limit(o, Idm::default().accel(o))),
            Anchor::Cth => rollout::run(&lead, lengths, |o| limit(o, Cth::default().accel(o))),
            Anchor::FilteredCth => {
                let mut c = FilteredCth::default();
                rollout::run(&lead, lengths, |o| limit(o, c.accel(o)))
            }
            Anchor::PredictedCth => {
                let mut c = PredictedCth::default();
                rollout::run(&lead, lengths, |o| limit(o, c.accel(o)))
            }
            Anchor::Oracle => {
                let mean = profiles.noise_free_test_sequence().ok_or(Error::NoNoiseFreeProfile)?;
                let mut drive = Anchor::oracle_driver(OracleCth::default(), envelope, &mean);
                rollout::run_with_previous(&lead, lengths, |o, a_prev| drive(o, a_prev).0)
            }
        };
        Ok(r?)
    }
}

impl Anchor {
    /// The anchor as a scenario driver behind `envelope` (or none), fresh; `None` for the oracle,
    /// which needs the noise-free lead speed that a scenario does not give.
    pub fn driver(self, envelope: Option<Envelope>) -> Option<Driver<'static>> {
        let mut watch = envelope.map(Watch::new);
        let mut limit = move |o: acc_core::dynamics::Observation, a| behind(watch.as_mut(), a, &o);
        Some(match self {
            Anchor::Idm => Box::new(move |o, _| limit(o, Idm::default().accel(o))),
            Anchor::Cth => Box::new(move |o, _| limit(o, Cth::default().accel(o))),
            Anchor::FilteredCth => {
                let mut c = FilteredCth::default();
                Box::new(move |o, _| limit(o, c.accel(o)))
            }
            Anchor::PredictedCth => {
                let mut c = PredictedCth::default();
                Box::new(move |o, _| limit(o, c.accel(o)))
            }
            Anchor::Oracle => return None,
        })
    }

    /// The oracle's law `c` as a scenario driver behind `envelope` (or none) on an episode whose
    /// noise-free lead speed is `mean`: the `k`-th command is for the step against `mean[k]`
    /// (the last one past the end).
    pub fn oracle_driver(c: OracleCth, envelope: Option<Envelope>, mean: &[f32]) -> Driver<'_> {
        let (mut k, mut watch) = (0, envelope.map(Watch::new));
        Box::new(move |o, _| {
            let m = mean.get(k).or(mean.last()).copied().unwrap_or(o[1]);
            k += 1;
            behind(watch.as_mut(), c.accel(o, m), &o)
        })
    }
}

/// The least-squares [`Predictor`] of the noise-free lead speed of each step of `profiles`' test
/// sequence, from the [`PredictedCth`]'s features of the readings before it (the features a
/// controller has when it chooses that step's command). [`PredictedCth::default`] holds this fit
/// on the tuning seed (`cargo run --release -p acc-eval --example tune_controllers 1`).
///
/// # Errors
///
/// [`Error::NoNoiseFreeProfile`] on profiles read from files; [`Error::PredictorFit`] when the
/// readings do not determine the predictor.
pub fn fit_predictor(profiles: &LevelProfiles) -> Result<Predictor> {
    let mean = profiles.noise_free_test_sequence().ok_or(Error::NoNoiseFreeProfile)?;
    let lead = profiles.test_sequence();
    let mut filters = PredictedCth::default();
    // The command for step `i` is chosen on the reading after step `i − 1` (the reset's for the
    // first), and step `i` moves against lead speed `i` (acc_core::dynamics::Env).
    let samples = mean.iter().enumerate().map(|(i, &m)| (filters.observe(lead[i.saturating_sub(1)]), m));
    Predictor::fit(samples).ok_or(Error::PredictorFit)
}

/// Whether a run list's schedule name is an anchor's, not a learned policy's.
pub fn is_anchor(name: &str) -> bool {
    Anchor::from_name(name).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_the_oracle_sits_above_the_laws() {
        for a in Anchor::ALL {
            assert_eq!(Anchor::from_name(a.name()), Some(a));
        }
        assert!(!is_anchor("curriculum"));
        let p = LevelProfiles::generate(1);
        let score = |a: Anchor| a.rollout(&p, None).unwrap().metrics.overall().finish().avg_reward;
        // The tuning seed's figures of the classical module's docs.
        let [cth, filtered, predicted, oracle] =
            [Anchor::Cth, Anchor::FilteredCth, Anchor::PredictedCth, Anchor::Oracle].map(score);
        assert_eq!(
            [cth, filtered, predicted, oracle].map(|r| format!("{r:.4}")),
            ["-0.5150", "-0.5147", "-0.4930", "-0.4394"]
        );
        assert!(oracle > predicted && predicted > filtered && filtered > cth);
    }

    #[test]
    fn the_predicted_law_beats_the_plain_one_on_every_held_out_seed_with_a_smoother_ride() {
        // What the README and docs/results/deploy say of it, seed by seed.
        for seed in acc_host::profiles::HELD_OUT_SEEDS {
            let p = LevelProfiles::generate(seed);
            let overall = |a: Anchor| a.rollout(&p, None).unwrap().metrics.overall().finish();
            let (cth, predicted) = (overall(Anchor::Cth), overall(Anchor::PredictedCth));
            assert!(predicted.avg_reward > cth.avg_reward + 0.015, "seed {seed}: {predicted:?} against {cth:?}");
            assert!(predicted.jerk_var < cth.jerk_var && predicted.collisions == 0, "seed {seed}");
        }
    }

    #[test]
    fn the_predicted_law_holds_the_fit_on_the_tuning_seed() {
        let fit = fit_predictor(&LevelProfiles::generate(1)).unwrap();
        assert_eq!(fit, PredictedCth::default().predictor);
    }
}
