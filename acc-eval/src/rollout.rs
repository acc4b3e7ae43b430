//! Closed-loop rollouts of a controller over a test sequence (SPEC 3).

use acc_core::{
    dynamics::{Env, Observation, StepRecord},
    metrics::{Metrics, Segment, SegmentedMetrics},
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
    pub metrics: SegmentedMetrics,
}

impl Rollout {
    /// Metrics of the four segments.
    pub fn finish(&self) -> [(Segment, Metrics); 4] {
        self.metrics.finish()
    }
}

/// Runs `controller` (observation → acceleration in m/s²) in closed loop over `lead`, whose
/// segments have the given lengths.
pub fn run(lead: &[f32], lengths: [usize; 3], mut controller: impl FnMut(Observation) -> f32) -> Result<Rollout> {
    let (mut env, mut obs) = Env::reset(lead).map_err(|source| Error::Rollout { step: 0, source })?;
    let n = lead.len();
    let mut out = Rollout {
        records: Vec::with_capacity(n),
        observations: Vec::with_capacity(n),
        segments: Vec::with_capacity(n),
        metrics: SegmentedMetrics::with_lengths(lengths),
    };
    loop {
        let u = controller(obs);
        let step = env.step(u).map_err(|source| Error::Rollout { step: out.records.len(), source })?;
        out.observations.push(obs);
        out.segments.push(out.metrics.push(step.record));
        out.records.push(step.record);
        obs = step.observation;
        if step.truncated {
            break;
        }
    }
    Ok(out)
}
