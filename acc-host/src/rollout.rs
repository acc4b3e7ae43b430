//! Closed-loop rollouts of a controller over a test sequence (docs/SEMANTICS.md §3).

use acc_core::{
    dynamics::{Env, Observation, StepRecord},
    metrics::{Metrics, Segment, SegmentedAccumulator},
};

use crate::{Error, Result};

/// The record of one rollout.
#[derive(Debug, Clone)]
pub struct Rollout {
    /// One record per step.
    pub records: Vec<StepRecord>,
    /// The observation each action was computed from.
    pub observations: Vec<Observation>,
    /// The segment of each step.
    pub segments: Vec<Segment>,
    /// The segmented metrics.
    pub metrics: SegmentedAccumulator,
}

impl Rollout {
    /// Rebuilds a rollout from its step records (e.g. from the firmware loop): the observation
    /// of step `k` is [`Env::reset`]'s for `k = 0` and [`StepRecord::observation`] of step
    /// `k − 1` after.
    pub fn from_records(lead: &[f32], lengths: [usize; 3], records: Vec<StepRecord>) -> Self {
        let first = Env::reset(lead).ok().map(|(_, obs)| obs);
        let observations =
            first.into_iter().chain(records.iter().map(StepRecord::observation)).take(records.len()).collect();
        Rollout::from_parts(lengths, records, observations)
    }

    /// A rollout from its step records and what each step's command was computed from (a
    /// scene's readings, with its cuts and reading errors in them), one observation per record.
    pub fn from_parts(lengths: [usize; 3], records: Vec<StepRecord>, observations: Vec<Observation>) -> Self {
        debug_assert_eq!(records.len(), observations.len(), "one observation per record");
        let mut metrics = SegmentedAccumulator::with_lengths(lengths);
        let segments = records.iter().map(|r| metrics.push(*r)).collect();
        Rollout { records, observations, segments, metrics }
    }

    /// Metrics of the four segments.
    pub fn finish(&self) -> [(Segment, Metrics); 4] {
        self.metrics.finish()
    }
}

/// Runs `controller` (observation → acceleration in m/s²) in closed loop over `lead`, whose
/// segments have the given lengths.
pub fn run(lead: &[f32], lengths: [usize; 3], mut controller: impl FnMut(Observation) -> f32) -> Result<Rollout> {
    run_with_previous(lead, lengths, |o, _| controller(o))
}

/// [`run`] for a controller that also takes the acceleration the plant applied in the step
/// before (m/s², clamped; 0 before the first step), as a policy that sees its previous command
/// does.
pub fn run_with_previous(
    lead: &[f32],
    lengths: [usize; 3],
    mut controller: impl FnMut(Observation, f32) -> f32,
) -> Result<Rollout> {
    let (mut env, mut obs) = Env::reset(lead).map_err(|error| Error::Rollout { step: None, error })?;
    let n = lead.len();
    let mut out = Rollout {
        records: Vec::with_capacity(n),
        observations: Vec::with_capacity(n),
        segments: Vec::with_capacity(n),
        metrics: SegmentedAccumulator::with_lengths(lengths),
    };
    let mut a_prev = 0.0;
    loop {
        let u = controller(obs, a_prev);
        let step = env.step(u).map_err(|error| Error::Rollout { step: Some(out.records.len()), error })?;
        out.observations.push(obs);
        out.segments.push(out.metrics.push(step.record));
        out.records.push(step.record);
        (obs, a_prev) = (step.observation, step.record.a);
        if step.truncated {
            break;
        }
    }
    Ok(out)
}
