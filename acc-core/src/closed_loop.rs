//! The firmware controller in closed loop with the f32 plant: what the host, the Cortex-M images
//! and the fault campaign all run.

use crate::{
    Error,
    controller::Controller,
    dynamics::{Env, Observation, StepRecord},
    envelope::Envelope,
    guard::{FaultCounts, frame_of},
    metrics::SegmentedAccumulator,
    quant::{DenseKernel, QActor, Reference, Weight},
    scene::Scene,
    trace::TraceHash,
};

/// What a closed-loop run of the firmware controller produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSummary {
    /// The trace hash over every step.
    pub hash: TraceHash,
    /// Metrics of the four segments.
    pub metrics: SegmentedAccumulator,
    /// Sensor faults the guard handled.
    pub faults: FaultCounts,
    /// Steps run.
    pub steps: usize,
}

/// Runs the firmware controller (with the safety envelope `envelope`, or none) in closed loop
/// with the f32 plant over `lead` (segments of the given lengths). `sensor` may alter each
/// observation before it is converted to a frame (fault injection; the identity for a clean
/// run). `on_step` sees each step's record and action.
///
/// # Errors
///
/// What [`Env::reset`] refuses: an empty lead profile. The steps themselves cannot fail (the
/// command is a finite integer, and the loop ends at the episode's end).
pub fn closed_loop<const H1: usize, const H2: usize, const IN: usize, W1: Weight>(
    policy: &QActor<H1, H2, IN, W1>,
    envelope: Option<Envelope>,
    lead: &[f32],
    lengths: [usize; 3],
    sensor: impl FnMut(usize, Observation) -> Observation,
    on_step: impl FnMut(&StepRecord, i32),
) -> Result<LoopSummary, Error> {
    closed_loop_with(Reference, policy, envelope, Scene::lead(lead), lengths, sensor, on_step)
}

/// [`closed_loop`] through a whole `scene` (its cuts applied to the plant, its reading errors
/// to what the controller reads, before `sensor`), with the layers' products computed by
/// `kernel` (a target's optimised kernel; the trace hash must come out the same).
///
/// # Errors
///
/// As [`closed_loop`].
pub fn closed_loop_with<const H1: usize, const H2: usize, const IN: usize, K: DenseKernel, W1: Weight>(
    kernel: K,
    policy: &QActor<H1, H2, IN, W1>,
    envelope: Option<Envelope>,
    scene: Scene<'_>,
    lengths: [usize; 3],
    mut sensor: impl FnMut(usize, Observation) -> Observation,
    mut on_step: impl FnMut(&StepRecord, i32),
) -> Result<LoopSummary, Error> {
    let (mut env, mut obs) = Env::reset(scene.lead)?;
    let mut ctl = Controller::with_kernel(policy, envelope, kernel);
    let mut metrics = SegmentedAccumulator::with_lengths(lengths);
    let mut hash = TraceHash::default();
    let mut k = 0;
    loop {
        if let Some(cut) = scene.apply_cut(k, &mut env, obs) {
            obs = cut;
        }
        let (a_mm, _) = ctl.step(&frame_of(&sensor(k, scene.reading(k, obs))));
        let step = env.step(a_mm as f32 / 1000.0)?;
        hash.step(a_mm, step.record.v, step.record.d);
        metrics.push(step.record);
        on_step(&step.record, a_mm);
        obs = step.observation;
        k += 1;
        if step.truncated {
            break;
        }
    }
    Ok(LoopSummary { hash, metrics, faults: ctl.guard.faults, steps: k })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        profile::TestSequence,
        quant::tests::{quantized, toy_policy},
    };
    #[test]
    fn closed_loop_is_deterministic() {
        let q = quantized(&toy_policy());
        let t = TestSequence::generate(0);
        let a = closed_loop(&q, None, t.as_slice(), [1200; 3], |_, o| o, |_, _| {}).unwrap();
        let b = closed_loop(&q, None, t.as_slice(), [1200; 3], |_, o| o, |_, _| {}).unwrap();
        assert_eq!(a.hash, b.hash);
        assert_eq!(a.steps, 3600);
    }
}
