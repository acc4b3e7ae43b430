//! The firmware loop on the host: the quantised policy in closed loop over the test sequence or
//! through a scene, with every step recorded.

use acc_core::{closed_loop::LoopSummary, envelope::Envelope, scene::Scene};
use acc_host::{profiles::LevelProfiles, rollout::Rollout};

use crate::{QPolicy, Result};

/// A run of the firmware loop with its records.
#[derive(Debug, Clone)]
pub struct FirmwareRun {
    /// The rollout rebuilt from the records.
    pub rollout: Rollout,
    /// The actions (mm/s²).
    pub actions_mm: Vec<i32>,
    /// Hash, faults, metrics.
    pub summary: LoopSummary,
}

/// Runs the quantised policy over the test sequence of `profiles`, with the safety envelope
/// `envelope` (or none).
pub fn run_firmware(q: &QPolicy, profiles: &LevelProfiles, envelope: Option<Envelope>) -> Result<FirmwareRun> {
    run_through(q, Scene::lead(&profiles.test_sequence()), profiles.lengths(), envelope)
}

/// Runs the quantised policy through `scene` (its cuts and reading errors, docs/SEMANTICS.md
/// §13; the metrics of one segment), with the safety envelope `envelope` (or none): what a
/// target's image built from the same scene must hash to.
pub fn run_scene(q: &QPolicy, scene: Scene<'_>, envelope: Option<Envelope>) -> Result<FirmwareRun> {
    run_through(q, scene, [scene.lead.len(), 0, 0], envelope)
}

fn run_through(q: &QPolicy, scene: Scene<'_>, lengths: [usize; 3], envelope: Option<Envelope>) -> Result<FirmwareRun> {
    let n = scene.lead.len();
    let (mut records, mut actions_mm, mut readings) =
        (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    let summary = q.closed_loop(
        envelope,
        scene,
        lengths,
        |_, o| {
            readings.push(o);
            o
        },
        |r, a| {
            records.push(*r);
            actions_mm.push(a);
        },
    )?;
    // What each action was computed from: the reading, a cut's gap and the reading errors in it.
    let rollout = Rollout::from_parts(lengths, records, readings);
    Ok(FirmwareRun { rollout, actions_mm, summary })
}
