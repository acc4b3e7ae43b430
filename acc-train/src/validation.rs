//! Validation during training (docs/SEMANTICS.md §7a): every `validate_every` steps (at the next
//! episode boundary) and at the end, the deterministic policy, exported exactly as `policy.accp`
//! would be, drives the test sequence of each validation profile seed
//! ([`acc_host::profiles::VALIDATION_SEEDS`]: 2001–2003, disjoint from every
//! training profile seed a run is given by the protocols, the test seed 0 and the held-out seeds
//! 1001–1005); a run on the broad lead families (`leads = broad`) drives a 1,200-step episode of
//! each of those families per validation seed instead. The best snapshot is kept beside the final
//! one.
//!
//! With `validate_envelope` the snapshot drives behind the deployed envelope (docs/SEMANTICS.md
//! §8), as the deployed controller runs, but for how it measures the lead's braking, which is the
//! run's `validate_lead_brake_window` (0 unless set: the certificate alone); without it, bare.
//!
//! "Best" ranks a snapshot that never collides above one that does, then by the mean overall
//! reward per step over the validation seeds. So a run whose last updates collapsed it still has
//! the snapshot from before the collapse, and `--select best` deploys that one.

use std::path::Path;

use acc_core::envelope::Envelope;
pub use acc_host::validation_log::ValidationRow;
use acc_host::{
    eval_files::EvalMetrics,
    families,
    policy::HostPolicy,
    profiles::{LevelProfiles, VALIDATION_SEEDS},
};
use serde::{Deserialize, Serialize};

use crate::{
    Result,
    config::{Leads, TrainConfig},
};

/// The validation history of a run and its best snapshot, as a checkpoint stores them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// Every validation so far, in step order.
    pub rows: Vec<ValidationRow>,
    /// The best snapshot's row and its model file's bytes.
    pub best: Option<(ValidationRow, Vec<u8>)>,
}

impl Validation {
    /// Records the validation of the snapshot `policy` (a model file's bytes) taken at `step`;
    /// keeps it as the best when it [beats](ValidationRow::beats) the best so far.
    pub fn record(&mut self, step: u64, policy: &[u8], profiles: &ValidationProfiles) -> Result<&ValidationRow> {
        let row = profiles.validate(step, policy)?;
        self.keep(row, policy);
        Ok(self.rows.last().expect("just kept"))
    }

    /// Appends `row` (of the snapshot `policy`), the best when it beats the best so far (so the
    /// best is [`acc_host::validation_log::best`] of the rows).
    pub fn keep(&mut self, row: ValidationRow, policy: &[u8]) {
        if self.best.as_ref().is_none_or(|(b, _)| row.beats(b)) {
            self.best = Some((row.clone(), policy.to_vec()));
        }
        self.rows.push(row);
    }
}

/// The validation profiles' test sequences, generated once per run.
#[derive(Debug, Clone)]
pub struct ValidationProfiles {
    sequences: Vec<(Vec<f32>, [usize; 3])>,
    envelope: Option<Envelope>,
}

impl Default for ValidationProfiles {
    /// The paper's: the test sequence of each validation seed.
    fn default() -> Self {
        Self::of(Leads::Paper)
    }
}

/// The steps of a broad run's validation episode of one family (its three thirds the report's
/// segments).
pub const FAMILY_EPISODE: usize = 1_200;

impl ValidationProfiles {
    /// A [`FAMILY_EPISODE`]-step episode of each broad family per validation seed.
    fn families() -> Vec<(Vec<f32>, [usize; 3])> {
        VALIDATION_SEEDS
            .iter()
            .flat_map(|&seed| {
                families::BROAD.iter().enumerate().map(move |(i, f)| {
                    let (_, noisy) = families::episode(&f.family, seed, i as u64, FAMILY_EPISODE);
                    (noisy, [FAMILY_EPISODE / 3; 3])
                })
            })
            .collect()
    }

    /// The validation leads of a run trained on `leads` (both sets for `paper+broad`): the paper's test sequence of each
    /// validation seed, or (broad leads) a [`FAMILY_EPISODE`]-step episode of each broad family
    /// per validation seed, each driven from a fresh reset.
    pub fn of(leads: Leads) -> Self {
        let sequences = match leads {
            Leads::Paper => VALIDATION_SEEDS
                .iter()
                .map(|&seed| {
                    let p = LevelProfiles::generate(seed);
                    (p.test_sequence(), p.lengths())
                })
                .collect(),
            Leads::Broad => Self::families(),
            Leads::PaperAndBroad => [Self::of(Leads::Paper).sequences, Self::families()].concat(),
        };
        ValidationProfiles { sequences, envelope: None }
    }

    /// The validation of the run `cfg`: its leads' ([`Self::of`]), behind the deployed envelope
    /// with the run's `validate_lead_brake_window` when `validate_envelope`.
    pub fn of_run(cfg: &TrainConfig) -> Self {
        let window = cfg.validate_lead_brake_window.min(2) as u8;
        let envelope = Envelope { lead_brake_window: window, ..Envelope::DEFAULT };
        ValidationProfiles { envelope: cfg.validate_envelope.then_some(envelope), ..Self::of(cfg.leads) }
    }
}

impl ValidationProfiles {
    /// Validates the model file `policy` (taken at `step`).
    pub fn validate(&self, step: u64, policy: &[u8]) -> Result<ValidationRow> {
        let policy = HostPolicy::decode(Path::new("(snapshot)"), policy)?;
        let mut row =
            ValidationRow { step, reward: 0.0, worst_reward: f64::INFINITY, collisions: 0, min_safe_zone_pct: 100.0 };
        for (lead, lengths) in &self.sequences {
            let m = EvalMetrics::from_rollout(&policy.rollout(lead, *lengths, self.envelope)?).overall;
            row.reward += m.avg_reward / self.sequences.len() as f64;
            row.worst_reward = row.worst_reward.min(m.avg_reward);
            row.collisions += m.collisions;
            row.min_safe_zone_pct = row.min_safe_zone_pct.min(m.safe_zone_pct);
        }
        Ok(row)
    }
}

#[cfg(test)]
mod tests {
    use acc_core::{
        model::Metadata,
        policy::{Activation, LayerWeights, Weights},
    };
    use acc_host::validation_log::ValidationRow;

    use super::ValidationProfiles;
    use crate::config::{Leads, TrainConfig};

    /// A 3 → 16 → 16 → 1 policy that always commands full throttle.
    fn full_throttle() -> Vec<u8> {
        let layer = |d_in: usize, d_out: usize, bias: f32, activation| LayerWeights {
            weight: vec![vec![0.0; d_in]; d_out],
            bias: vec![bias; d_out],
            activation,
        };
        let w = Weights {
            layers: vec![
                layer(3, 16, 0.0, Activation::Relu),
                layer(16, 16, 0.0, Activation::Relu),
                layer(16, 1, 5.0, Activation::Tanh),
            ],
            action_scale: 2.0,
            observation: acc_core::observation::Layout::PAPER,
        };
        let meta = Metadata { schedule: "test", seed: 0, profile_seed: 0, steps: 0, config: "" };
        w.to_model_bytes(&meta).unwrap()
    }

    #[test]
    fn behind_the_envelope_a_reckless_snapshot_stops_colliding() {
        let policy = full_throttle();
        let bare = TrainConfig { leads: Leads::Paper, ..TrainConfig::default() };
        let guarded = TrainConfig { validate_envelope: true, ..bare.clone() };
        let bare = ValidationProfiles::of_run(&bare).validate(1, &policy).unwrap();
        let guarded = ValidationProfiles::of_run(&guarded).validate(1, &policy).unwrap();
        assert!(bare.collisions > 1000, "{bare:?}");
        assert_eq!(guarded.collisions, 0, "{guarded:?}");
        assert!(guarded.reward > bare.reward);
    }

    #[test]
    fn validation_measures_the_lead_s_braking_as_the_run_says_not_as_deployed() {
        use acc_core::envelope::Envelope;
        let on = TrainConfig { validate_envelope: true, ..TrainConfig::default() };
        let window = |c: &TrainConfig| ValidationProfiles::of_run(c).envelope.map(|e| e.lead_brake_window);
        assert_eq!(window(&on), Some(0));
        assert_eq!(window(&TrainConfig { validate_lead_brake_window: 1, ..on.clone() }), Some(1));
        let envelope = ValidationProfiles::of_run(&on).envelope.unwrap();
        assert_eq!(Envelope { lead_brake_window: Envelope::DEFAULT.lead_brake_window, ..envelope }, Envelope::DEFAULT);
        assert_eq!(window(&TrainConfig::default()), None);
    }

    #[test]
    fn the_best_snapshot_is_kept_and_the_rows_in_order() {
        let mut v = super::Validation::default();
        let row = |step, reward, collisions| ValidationRow {
            step,
            reward,
            worst_reward: reward,
            collisions,
            min_safe_zone_pct: 100.0,
        };
        for (r, bytes) in
            [(row(1, -0.7, 0), b"a"), (row(2, -0.5, 3), b"b"), (row(3, -0.6, 0), b"c"), (row(4, -0.6, 0), b"d")]
        {
            v.keep(r, bytes);
        }
        assert_eq!(v.rows.iter().map(|r| r.step).collect::<Vec<_>>(), [1, 2, 3, 4]);
        assert_eq!(v.best, Some((row(3, -0.6, 0), b"c".to_vec())));
        // The report's reading of validation.csv picks the same row.
        assert_eq!(acc_host::validation_log::best(&v.rows), v.best.as_ref().map(|(r, _)| r));
    }
}
