//! The float-vs-fixed check: the float policy and its quantised twin over the same test
//! sequence, segment by segment, against stated tolerances. `firmware-sim check` and the
//! protocol's report both call [`compare`]; nothing else decides whether a quantised policy
//! passes.

use std::fmt::Write as _;

use acc_core::{
    dynamics::Observation,
    envelope::{Envelope, Watch},
    metrics::Segment,
};
use acc_host::{eval_files::EvalMetrics, policy::HostPolicy, profiles::LevelProfiles, rollout::Rollout, rows::ROWS};

use crate::{FirmwareRun, QPolicy, Result, policy::IntegerInputs, run_firmware};

/// How far the fixed-point run may stray from the float run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Largest safe-zone difference in any segment, percentage points.
    pub safe_zone_pct: f64,
    /// Largest MAE difference in any segment, m/s.
    pub mae: f64,
    /// Largest per-step action difference on the float trajectory's observations, m/s².
    pub action: f64,
    /// Whether collisions that the float policy does not have are accepted.
    pub allow_new_collisions: bool,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { safe_zone_pct: 0.5, mae: 0.05, action: 0.1, allow_new_collisions: false }
    }
}

/// What the check found.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    /// Metrics of the float run.
    pub float: EvalMetrics,
    /// Metrics of the fixed-point run.
    pub fixed: EvalMetrics,
    /// Largest per-step action difference on the float trajectory's observations, m/s².
    pub max_action_diff: f64,
    /// The step of the float trajectory where it occurs.
    pub max_action_step: usize,
    /// The observation `[v, v_lead, d]` at that step.
    pub max_action_obs: Observation,
    /// How many steps differ by more than the action tolerance.
    pub steps_over_action_tol: usize,
    /// Trace hash of the fixed-point run.
    pub hash: u64,
    /// The tolerances it was checked against.
    pub tolerances: Tolerances,
    /// Every tolerance exceeded, in words (empty: the check passed).
    pub failures: Vec<String>,
}

impl CheckReport {
    /// Whether every tolerance held.
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }

    /// The per-segment table the command line prints: every metric row, float, fixed, difference.
    pub fn table(&self) -> String {
        let fmt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.4}"));
        let mut s = String::new();
        for seg in Segment::ALL {
            let _ = writeln!(s, "{seg}:\n  {:<16} {:>12} {:>12} {:>10}", "metric", "float", "fixed", "diff");
            for row in ROWS {
                let (a, b) = ((row.get)(self.float.get(seg)), (row.get)(self.fixed.get(seg)));
                let d = match (a, b) {
                    (Some(a), Some(b)) => format!("{:+.4}", b - a),
                    _ => "n/a".into(),
                };
                let _ = writeln!(s, "  {:<16} {:>12} {:>12} {:>10}", row.label, fmt(a), fmt(b), d);
            }
        }
        s
    }
}

/// The per-step action differences (m/s²) between the float policy and its quantised twin on the
/// float trajectory `run` (each step's observation, and the acceleration applied before it for a
/// layout that sees it), in its order, both behind `envelope`.
pub fn action_differences<'a>(
    float: &'a HostPolicy,
    q: &'a QPolicy,
    envelope: Option<Envelope>,
    run: &'a Rollout,
) -> impl Iterator<Item = f64> + 'a {
    let mut fc = float.controller(envelope);
    let mut watch = envelope.map(Watch::new);
    let mut qi = IntegerInputs::new(q.observation());
    let previous = std::iter::once(0.0).chain(run.records.iter().map(|r| r.a));
    run.observations.iter().zip(previous).map(move |(&o, a_prev)| {
        let a_float = fc.act(o, a_prev);
        let [v, v_lead, d] = qi.push(o, a_prev);
        let a = q.act_on(&qi.window.input());
        let a_fixed = watch.as_mut().map_or(a, |e| e.apply(a, v, v_lead, d).0);
        (a_float as f64 - a_fixed as f64 / 1000.0).abs()
    })
}

/// Compares a float run and a fixed-point run of the same policy over the same test sequence,
/// both made behind the envelope `envelope` (or none).
pub fn compare(
    float: &HostPolicy,
    float_run: &Rollout,
    q: &QPolicy,
    fixed_run: &FirmwareRun,
    envelope: Option<Envelope>,
    tol: Tolerances,
) -> CheckReport {
    let (f, x) = (EvalMetrics::from_rollout(float_run), EvalMetrics::from_rollout(&fixed_run.rollout));
    let mut failures = Vec::new();
    for seg in Segment::ALL {
        let (a, b) = (f.get(seg), x.get(seg));
        if (a.safe_zone_pct - b.safe_zone_pct).abs() > tol.safe_zone_pct {
            failures.push(format!(
                "{seg}: safe zone differs by {:.2} points (tolerance {})",
                b.safe_zone_pct - a.safe_zone_pct,
                tol.safe_zone_pct
            ));
        }
        if (a.mae - b.mae).abs() > tol.mae {
            failures.push(format!("{seg}: MAE differs by {:.4} m/s (tolerance {})", b.mae - a.mae, tol.mae));
        }
        if !tol.allow_new_collisions && b.collisions > a.collisions && seg != Segment::Overall {
            failures.push(format!("{seg}: {} collisions in fixed point, {} in float", b.collisions, a.collisions));
        }
    }
    let obs = &float_run.observations;
    let (mut max_action_step, mut max_action_diff, mut steps_over_action_tol) = (0, 0.0, 0);
    for (step, d) in action_differences(float, q, envelope, float_run).enumerate() {
        if d > max_action_diff {
            (max_action_step, max_action_diff) = (step, d);
        }
        steps_over_action_tol += usize::from(d > tol.action);
    }
    if max_action_diff > tol.action {
        failures.push(format!(
            "action difference {max_action_diff:.4} m/s² exceeds {} (at step {max_action_step}; {steps_over_action_tol} step(s) over)",
            tol.action
        ));
    }
    CheckReport {
        float: f,
        fixed: x,
        max_action_diff,
        max_action_step,
        max_action_obs: obs.get(max_action_step).copied().unwrap_or_default(),
        steps_over_action_tol,
        hash: fixed_run.summary.hash.0,
        tolerances: tol,
        failures,
    }
}

/// Runs both policies over the test sequence of `profiles`, both behind the envelope `envelope`
/// (or none), and compares them; also returns the two runs.
pub fn check(
    float: &HostPolicy,
    q: &QPolicy,
    profiles: &LevelProfiles,
    envelope: Option<Envelope>,
    tol: Tolerances,
) -> Result<(CheckReport, Rollout, FirmwareRun)> {
    let lead = profiles.test_sequence();
    let float_run = float.rollout(&lead, profiles.lengths(), envelope)?;
    let fixed_run = run_firmware(q, profiles, envelope)?;
    Ok((compare(float, &float_run, q, &fixed_run, envelope, tol), float_run, fixed_run))
}
