//! The firmware loop on the host: the quantised policy in closed loop over the test sequence,
//! with every step recorded.

use acc_core::{closed_loop::LoopSummary, envelope::Envelope};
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
    let lead = profiles.test_sequence();
    let mut records = Vec::with_capacity(lead.len());
    let mut actions_mm = Vec::with_capacity(lead.len());
    let summary = q.closed_loop(
        envelope,
        &lead,
        profiles.lengths(),
        |_, o| o,
        |r, a| {
            records.push(*r);
            actions_mm.push(a);
        },
    )?;
    Ok(FirmwareRun { rollout: Rollout::from_records(&lead, profiles.lengths(), records), actions_mm, summary })
}
