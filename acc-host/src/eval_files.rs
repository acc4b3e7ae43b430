//! The files of an evaluation: `trajectory.csv`, `metrics.json`, `metrics.md`.
//!
//! `trajectory.csv` holds the rollout exactly (each float as the shortest text that parses back
//! to the same `f32`); `metrics.json` the metrics of the four segments ([`EvalMetrics`]).

use std::{fmt::Write as _, path::Path};

use acc_core::metrics::{Metrics, Segment};
use serde::{Deserialize, Serialize};

use crate::{Error, Result, files, rollout::Rollout, rows::metrics_md, run_dir};

/// The header of `trajectory.csv`.
pub const TRAJECTORY_HEADER: &str = "step,segment,v_lead,v_ego,distance,accel,jerk,reward";

/// `trajectory.csv`: one row per step. Floats are written as the shortest text that parses back
/// to the same `f32`, so the file holds the rollout exactly.
pub fn trajectory_csv(r: &Rollout) -> String {
    let mut s = String::with_capacity(64 * r.records.len());
    s.push_str(TRAJECTORY_HEADER);
    s.push('\n');
    for (k, (rec, seg)) in r.records.iter().zip(&r.segments).enumerate() {
        let _ = writeln!(s, "{k},{seg},{},{},{},{},{},{}", rec.v_lead, rec.v, rec.d, rec.a, rec.jerk, rec.reward);
    }
    s
}

/// The finished metrics of the four segments of an evaluation, as `metrics.json` holds them
/// (acc-core's [`acc_core::metrics::SegmentedAccumulator`] is what accumulates them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EvalMetrics {
    /// Steps of the easy profile.
    pub easy: Metrics,
    /// Steps of the medium profile.
    pub medium: Metrics,
    /// Steps of the difficult profile.
    pub difficult: Metrics,
    /// All steps.
    pub overall: Metrics,
}

impl EvalMetrics {
    /// From the four segments of a rollout.
    pub fn from_rollout(r: &Rollout) -> Self {
        let [(_, easy), (_, medium), (_, difficult), (_, overall)] = r.finish();
        EvalMetrics { easy, medium, difficult, overall }
    }

    /// One segment.
    pub fn get(&self, s: Segment) -> &Metrics {
        match s {
            Segment::Easy => &self.easy,
            Segment::Medium => &self.medium,
            Segment::Difficult => &self.difficult,
            Segment::Overall => &self.overall,
        }
    }

    /// Reads `metrics.json`.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = files::read(path)?;
        serde_json::from_slice(&bytes).map_err(|e| Error::Json { path: path.into(), message: e.to_string() })
    }

    /// The pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("metrics always serialise")
    }
}

/// Writes `trajectory.csv`, `metrics.json` and `metrics.md` into `dir`.
pub fn write_eval(dir: &Path, title: &str, r: &Rollout) -> Result<EvalMetrics> {
    files::create_dir(dir)?;
    let m = EvalMetrics::from_rollout(r);
    files::write_atomic(&dir.join(run_dir::TRAJECTORY), trajectory_csv(r).as_bytes())?;
    files::write_atomic(&dir.join(run_dir::METRICS), m.to_json().as_bytes())?;
    files::write_atomic(&dir.join(run_dir::METRICS_MD), metrics_md(title, &m).as_bytes())?;
    Ok(m)
}

/// Reads a `trajectory.csv` back into a rollout (records and segments; observations rebuilt).
pub fn read_trajectory(path: &Path) -> Result<Rollout> {
    let bad = |m: String| Error::Csv { path: path.into(), message: m };
    let text = files::read_text(path)?;
    let mut lines = text.lines();
    if lines.next() != Some(TRAJECTORY_HEADER) {
        return Err(bad(format!("line 1: expected the header `{TRAJECTORY_HEADER}`")));
    }
    let mut records = Vec::new();
    let mut lengths = [0usize; 3];
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |j: usize| {
            f.get(j)
                .and_then(|v| v.parse::<f32>().ok())
                .ok_or_else(|| bad(format!("line {}: field {} is not a number", i + 2, j + 1)))
        };
        // The segment column holds the names `trajectory_csv` writes: easy, medium, difficult.
        let seg = Segment::ALL[..3]
            .iter()
            .position(|s| f.get(1) == Some(&s.name()))
            .ok_or_else(|| bad(format!("line {}: unknown segment", i + 2)))?;
        lengths[seg] += 1;
        records.push(acc_core::dynamics::StepRecord {
            v_lead: num(2)?,
            v: num(3)?,
            d: num(4)?,
            a: num(5)?,
            jerk: num(6)?,
            reward: num(7)?,
        });
    }
    let first = records.first().map_or(0.0, |r| r.v_lead);
    Ok(Rollout::from_records(&[first], lengths, records))
}
