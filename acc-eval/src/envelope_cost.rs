//! The safety envelope on the paper's lead family (docs/SEMANTICS.md §8): how often that family's
//! lead breaks the envelope's contract, and what the envelope costs the controllers there, on the
//! held-out profile seeds (`acc-eval envelope-cost`, `docs/results/scenarios/ENVELOPE.md`).
//!
//! The paper's lead carries fresh noise every step (σ = 1 m/s on the difficult level), so its
//! speed often falls by more than the contract's 2 m/s² in one step. The contract's allowance
//! `J` ([`Envelope::lead_speed_allowance_mm_s`]) is the slack against it: a lead breaks the
//! contract at a step when, from its reading `y`, some stretch of the next [`HORIZON`] steps covers
//! less than a lead from `y − J` braking at 2 m/s² would (the *distance* contract the envelope's
//! proof needs), or, more strictly, when its next speed is below `y − J − 2` (the *one-step* form).

use std::{fmt::Write as _, path::Path};

use acc_core::{envelope::Envelope, metrics::Metrics, profile::Level};
use acc_host::{
    files, parallel,
    profiles::{HELD_OUT_SEEDS, LevelProfiles},
    rollout,
};

use crate::{
    Error, Result,
    scenarios::{Contender, VersusCth, by_run_family},
};

/// The allowances (mm/s) the contract table reports.
pub const ALLOWANCES_MM_S: [i32; 5] = [0, 500, 1_000, 2_000, 3_000];

/// The longest stretch (steps) over which the distance contract is checked: far past the 18
/// steps in which the contract's lead stops from 36 m/s.
pub const HORIZON: usize = 60;

/// The profile seeds of the contract table: the test sequence's and the held-out ones.
pub const CONTRACT_SEEDS: [u64; 6] = [0, 1001, 1002, 1003, 1004, 1005];

/// How often one level's lead breaks the contract at one allowance.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ContractRow {
    /// The level.
    pub level: Level,
    /// The allowance `J` (m/s).
    pub allowance: f64,
    /// Steps checked (every step with a reading before it, over [`CONTRACT_SEEDS`]).
    pub steps: u64,
    /// Steps whose next lead speed is below `y − J − b_L`.
    pub one_step: u64,
    /// Steps from which some stretch of at most [`HORIZON`] steps covers less than the contract's
    /// lead.
    pub distance: u64,
}

/// The contract table: every level × every allowance of [`ALLOWANCES_MM_S`], over
/// [`CONTRACT_SEEDS`], with the contract's braking of [`Envelope::DEFAULT`].
pub fn contract_rows() -> Vec<ContractRow> {
    let brake = f64::from(Envelope::DEFAULT.lead_brake_mm_s2) / 1000.0;
    let profiles: Vec<LevelProfiles> = CONTRACT_SEEDS.iter().map(|&s| LevelProfiles::generate(s)).collect();
    let mut rows = Vec::new();
    for level in Level::ALL {
        for j in ALLOWANCES_MM_S {
            let allowance = f64::from(j) / 1000.0;
            let mut row = ContractRow { level, allowance, steps: 0, one_step: 0, distance: 0 };
            for p in &profiles {
                let lead: Vec<f64> = p.level(level).iter().map(|&x| f64::from(x)).collect();
                for k in 1..lead.len() {
                    let y = lead[k - 1] - allowance;
                    row.steps += 1;
                    row.one_step += u64::from(lead[k] < y - brake);
                    let (mut covered, mut bound) = (0.0, 0.0);
                    let broken = (1..=HORIZON.min(lead.len() - k)).any(|m| {
                        covered += lead[k + m - 1];
                        bound += (y - m as f64 * brake).max(0.0);
                        covered < bound
                    });
                    row.distance += u64::from(broken);
                }
            }
            rows.push(row);
        }
    }
    rows
}

/// One envelope setting of the cost table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// Its name in the report.
    pub name: &'static str,
    /// The envelope, or none.
    pub envelope: Option<Envelope>,
}

/// The cost table's settings: no envelope, the contract with no allowance, the lead's braking
/// measured never, over two steps, or over one whether or not the readings are jumpy, and the
/// deployed envelope.
pub fn settings() -> [Setting; 6] {
    [
        Setting { name: "off", envelope: None },
        Setting { name: "J = 0", envelope: Some(Envelope { lead_speed_allowance_mm_s: 0, ..Envelope::DEFAULT }) },
        Setting { name: "window 0", envelope: Some(Envelope { lead_brake_window: 0, ..Envelope::DEFAULT }) },
        Setting { name: "window 2", envelope: Some(Envelope { lead_brake_window: 2, ..Envelope::DEFAULT }) },
        Setting { name: "window 1", envelope: Some(Envelope { jumpy_steps: 0, ..Envelope::DEFAULT }) },
        Setting { name: "deployed", envelope: Some(Envelope::DEFAULT) },
    ]
}

/// One contender under one setting over the held-out seeds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CostRow {
    /// The contender's label.
    pub controller: String,
    /// `classical`, `float` or `int8`.
    pub kind: &'static str,
    /// The setting's name.
    pub setting: &'static str,
    /// Mean over the held-out seeds of the average reward per step of the whole test sequence.
    pub avg_reward: f64,
    /// The lowest safe-zone share (%) of any held-out sequence.
    pub min_safe_zone_pct: f64,
    /// Mean over the held-out seeds of the jerk variance (m²/s⁶).
    pub jerk_var: f64,
    /// Steps with the gap at or below 0, over all held-out sequences.
    pub collisions: u64,
    /// The closest gap (m) of any held-out sequence.
    pub min_distance: f64,
    /// Steps whose command the envelope lowered, over all held-out sequences.
    pub interventions: u64,
}

/// Every contender under every setting of [`settings`] on the test sequence of every held-out
/// seed.
///
/// # Errors
///
/// A rollout that fails (a non-finite command).
pub fn cost_rows(contenders: &[Contender]) -> Result<Vec<CostRow>> {
    // Each held-out seed's profiles and the noise-free lead speed of their test sequence (the
    // oracle's).
    let profiles: Vec<(LevelProfiles, Vec<f32>)> = HELD_OUT_SEEDS
        .iter()
        .map(|&s| {
            let p = LevelProfiles::generate(s);
            let clean = p.noise_free_test_sequence().ok_or(Error::NoNoiseFreeProfile)?;
            Ok((p, clean))
        })
        .collect::<Result<_>>()?;
    let jobs: Vec<(usize, Setting)> = (0..contenders.len()).flat_map(|c| settings().map(|s| (c, s))).collect();
    parallel::map(&jobs, parallel::workers(), |&(c, setting)| -> Result<CostRow> {
        let contender = &contenders[c];
        let mut overall: Vec<Metrics> = Vec::new();
        let mut interventions = 0;
        for (p, clean) in &profiles {
            let mut driver = contender.driver_knowing(setting.envelope, clean);
            let run = rollout::run_with_previous(&p.test_sequence(), p.lengths(), |o, a_prev| {
                let (a, lowered) = driver(o, a_prev);
                interventions += u64::from(lowered);
                a
            })?;
            overall.push(run.metrics.overall().finish());
        }
        let n = overall.len() as f64;
        Ok(CostRow {
            controller: contender.label(),
            kind: contender.kind(),
            setting: setting.name,
            avg_reward: overall.iter().map(|m| m.avg_reward).sum::<f64>() / n,
            min_safe_zone_pct: overall.iter().map(|m| m.safe_zone_pct).fold(f64::INFINITY, f64::min),
            jerk_var: overall.iter().map(|m| m.jerk_var).sum::<f64>() / n,
            collisions: overall.iter().map(|m| m.collisions).sum(),
            min_distance: overall.iter().map(|m| m.min_distance).fold(f64::INFINITY, f64::min),
            interventions,
        })
    })
    .into_iter()
    .collect()
}

/// `ENVELOPE.md`: the contract table, then the cost per family and setting; `command` is what
/// wrote it.
pub fn report_md(contract: &[ContractRow], cost: &[CostRow], command: &str) -> String {
    let mut md = String::from("# The safety envelope on the paper's lead family\n\n");
    let _ = writeln!(
        md,
        "Written by `{command}`; the contract and the proof are in \
         docs/SEMANTICS.md §8. The deployed envelope: standstill gap {:.1} m, the lead's braking {:.1} m/s², \
         the ego's {:.1} m/s², allowance J = {:.1} m/s.\n",
        f64::from(Envelope::DEFAULT.standstill_gap_mm) / 1000.0,
        f64::from(Envelope::DEFAULT.lead_brake_mm_s2) / 1000.0,
        f64::from(Envelope::DEFAULT.max_brake_mm_s2) / 1000.0,
        f64::from(Envelope::DEFAULT.lead_speed_allowance_mm_s) / 1000.0,
    );
    md.push_str("## How often the paper's lead breaks the contract\n\n");
    let _ = writeln!(
        md,
        "Per level, the share of steps (over the test sequences of profile seeds {}) from which the lead \
         breaks the contract at allowance J: **one step**, its next speed below `y − J − 2 m/s`; **distance**, \
         some stretch of at most {HORIZON} steps covering less than a lead from `y − J` braking at 2 m/s² \
         (what the proof needs). The guarantee holds only where the distance contract does.\n",
        CONTRACT_SEEDS.map(|s| s.to_string()).join(", ")
    );
    md.push_str("| level | J (m/s) | steps | one step broken | distance broken |\n|---|---|---|---|---|\n");
    for r in contract {
        let pct = |n: u64| 100.0 * n as f64 / r.steps as f64;
        let _ = writeln!(
            md,
            "| {} | {:.1} | {} | {:.2} % ({}) | {:.2} % ({}) |",
            r.level.name(),
            r.allowance,
            r.steps,
            pct(r.one_step),
            r.one_step,
            pct(r.distance),
            r.distance
        );
    }
    md.push_str("\n## What the envelope costs there\n\n");
    let _ = writeln!(
        md,
        "Every controller on the test sequences of the held-out profile seeds {} (3,600 steps each), with \
         no envelope, behind the contract with no allowance (J = 0), with the lead's braking never measured \
         from its readings (window 0: the contract's braking only), measured as the mean drop over two steps \
         (window 2) or over one step always (window 1: a drop of one reading past the contract's braking is \
         answered at once), and behind the deployed envelope (window 1, but over two steps for {} readings \
         after the lead speed read spiked, moving by more than {} m/s in one step and back in the next; \
         docs/SEMANTICS.md §8). Per \
         family: the mean reward per step of its seeds (each the mean over the five sequences), how many seeds \
         beat tuned CTH under the same setting (by the same mean), the smallest margin over CTH, the lowest \
         safe-zone share of any sequence, the largest jerk variance as a multiple of CTH's, collision steps \
         and the envelope's interventions (steps it lowered the command, all sequences).\n",
        HELD_OUT_SEEDS.map(|s| s.to_string()).join(", "),
        Envelope::DEFAULT.jumpy_steps,
        Envelope::DEFAULT.jumpy_spike_mm_s as f64 / 1000.0,
    );
    md.push_str(
        "| family | setting | seeds | mean reward | beat CTH | smallest margin | min safe zone | jerk var ÷ CTH | collision steps | interventions |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (f, members) in &by_run_family(cost, |r| &r.controller) {
        for s in settings() {
            let rows: Vec<&CostRow> = members.iter().copied().filter(|r| r.setting == s.name).collect();
            let cth = cost.iter().find(|r| r.controller == "cth" && r.setting == s.name);
            if rows.is_empty() {
                continue;
            }
            let scores: Vec<(f64, f64)> = rows.iter().map(|r| (r.avg_reward, r.jerk_var)).collect();
            let VersusCth { mean, beat, margin, jerk } =
                VersusCth::of(f, &scores, cth.map(|c| (c.avg_reward, c.jerk_var)));
            let _ = writeln!(
                md,
                "| {f} | {} | {} | {mean:.4} | {beat} | {margin} | {:.2} % | {jerk} | {} | {} |",
                s.name,
                rows.len(),
                rows.iter().map(|r| r.min_safe_zone_pct).fold(f64::INFINITY, f64::min),
                rows.iter().map(|r| r.collisions).sum::<u64>(),
                rows.iter().map(|r| r.interventions).sum::<u64>(),
            );
        }
    }
    md
}

/// Writes `ENVELOPE.md` and `envelope.json` into `dir`.
///
/// # Errors
///
/// A file that cannot be written.
pub fn write(dir: &Path, contract: &[ContractRow], cost: &[CostRow], command: &str) -> Result<()> {
    #[derive(serde::Serialize)]
    struct File<'a> {
        contract: &'a [ContractRow],
        cost: &'a [CostRow],
    }
    let json = serde_json::to_string_pretty(&File { contract, cost }).expect("plain data serialises") + "\n";
    files::write_atomic(&dir.join("ENVELOPE.md"), report_md(contract, cost, command).as_bytes())?;
    files::write_atomic(&dir.join("envelope.json"), json.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_contract_counts_by_hand() {
        // The difficult level breaks the one-step contract on some steps, the easy level never;
        // a larger allowance never breaks it more often.
        let rows = contract_rows();
        let at = |l: Level, j: f64| rows.iter().find(|r| r.level == l && r.allowance == j).unwrap().clone();
        assert_eq!(at(Level::Easy, 0.0).one_step, 0);
        assert!(at(Level::Difficult, 0.0).one_step > 0);
        for l in Level::ALL {
            for w in ALLOWANCES_MM_S.windows(2) {
                let (a, b) = (at(l, f64::from(w[0]) / 1000.0), at(l, f64::from(w[1]) / 1000.0));
                assert!(b.one_step <= a.one_step && b.distance <= a.distance, "{l:?} {w:?}");
            }
            // The one-step break implies the distance break over its first step.
            assert!(at(l, 0.0).distance >= at(l, 0.0).one_step);
        }
    }
}
