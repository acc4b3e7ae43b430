//! The files of an evaluation: `trajectory.csv`, `metrics.json`, `metrics.md`.

use std::{fmt::Write as _, path::Path};

use acc_core::metrics::{Metrics, Segment};
use serde::{Deserialize, Serialize};

use crate::{Error, Result, files, rollout::Rollout};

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

/// The metrics of the four segments, as `metrics.json` holds them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentMetrics {
    /// Steps of the easy profile.
    pub easy: Metrics,
    /// Steps of the medium profile.
    pub medium: Metrics,
    /// Steps of the difficult profile.
    pub difficult: Metrics,
    /// All steps.
    pub overall: Metrics,
}

impl SegmentMetrics {
    /// From the four segments of a rollout.
    pub fn from_rollout(r: &Rollout) -> Self {
        let [(_, easy), (_, medium), (_, difficult), (_, overall)] = r.finish();
        SegmentMetrics { easy, medium, difficult, overall }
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

/// A row of the paper's tables: label, unit, how to read it from [`Metrics`], and whether
/// larger is better (`Some(true)`), smaller is better (`Some(false)`), or closest to a target.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    /// Row label as in the paper.
    pub label: &'static str,
    /// Unit suffix.
    pub unit: &'static str,
    /// The value.
    pub get: fn(&Metrics) -> Option<f64>,
    /// How the best value of a row is chosen.
    pub best: Best,
}

/// How the best value of a row is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Best {
    /// The largest.
    Max,
    /// The smallest.
    Min,
    /// The smallest absolute value.
    MinAbs,
    /// No best (descriptive rows such as mean distance).
    None,
}

/// The rows of the paper's Tables I–IV, then this project's extra rows.
pub const ROWS: &[Row] = &[
    Row { label: "Avg. Reward", unit: "", get: |m| Some(m.avg_reward), best: Best::Max },
    Row { label: "MAE", unit: " m/s", get: |m| Some(m.mae), best: Best::Min },
    Row { label: "RMSE", unit: " m/s", get: |m| Some(m.rmse), best: Best::Min },
    Row { label: "R2 Score", unit: "", get: |m| m.r2, best: Best::Max },
    Row { label: "Mean Distance", unit: " m", get: |m| Some(m.mean_distance), best: Best::None },
    Row { label: "Safe Zone %", unit: "%", get: |m| Some(m.safe_zone_pct), best: Best::Max },
    Row { label: "Min Distance", unit: " m", get: |m| Some(m.min_distance), best: Best::None },
    Row { label: "Max Distance", unit: " m", get: |m| Some(m.max_distance), best: Best::None },
    Row { label: "Mean Jerk", unit: " m/s³", get: |m| Some(m.mean_jerk), best: Best::MinAbs },
    Row { label: "Max Jerk", unit: " m/s³", get: |m| Some(m.max_abs_jerk), best: Best::Min },
    Row { label: "Jerk Variance", unit: " m²/s⁶", get: |m| Some(m.jerk_var), best: Best::Min },
    Row { label: "Mean Abs. Jerk", unit: " m/s³", get: |m| Some(m.mean_abs_jerk), best: Best::Min },
    Row { label: "Collisions", unit: "", get: |m| Some(m.collisions as f64), best: Best::Min },
    Row { label: "Min Time Gap", unit: " s", get: |m| m.min_time_gap, best: Best::Max },
];

/// The paper's table title of a segment.
pub fn table_title(s: Segment) -> &'static str {
    match s {
        Segment::Easy => "Table I: easy profile (steps 0–1199)",
        Segment::Medium => "Table II: medium profile (steps 1200–2399)",
        Segment::Difficult => "Table III: difficult profile (steps 2400–3599)",
        Segment::Overall => "Table IV: overall (all steps)",
    }
}

/// Formats a value of a row with its unit (3 decimals; 2 for percentages; integers as such).
pub fn format_value(row: &Row, v: Option<f64>) -> String {
    match v {
        None => "n/a".into(),
        Some(v) if row.label == "Collisions" => format!("{v:.0}"),
        Some(v) if row.unit == "%" => format!("{v:.2}%"),
        Some(v) => format!("{v:.3}{}", row.unit),
    }
}

/// The indices of the best values of a row: the best and every value that ties with it at the
/// precision the tables print (so equal-looking cells are marked alike). Empty when the row has
/// no best or no value.
pub fn best_indices(row: &Row, values: &[Option<f64>]) -> Vec<usize> {
    let key = |v: f64| match row.best {
        Best::Max => -v,
        Best::Min => v,
        Best::MinAbs => v.abs(),
        Best::None => 0.0,
    };
    if row.best == Best::None {
        return Vec::new();
    }
    let keys: Vec<(usize, f64)> = values.iter().enumerate().filter_map(|(i, v)| v.map(|v| (i, key(v)))).collect();
    let Some(best) = keys.iter().map(|k| k.1).min_by(f64::total_cmp) else { return Vec::new() };
    let precision = if row.unit == "%" { 0.005 } else { 0.0005 };
    keys.into_iter().filter(|(_, k)| (k - best).abs() < precision).map(|(i, _)| i).collect()
}

/// `metrics.md` of one policy: the four tables with one value column.
pub fn metrics_md(title: &str, m: &SegmentMetrics) -> String {
    let mut s = format!("# {title}\n");
    for seg in Segment::ALL {
        let _ = writeln!(s, "\n## {}\n\n| metric | value |\n|---|---|", table_title(seg));
        for row in ROWS {
            let _ = writeln!(s, "| {} | {} |", row.label, format_value(row, (row.get)(m.get(seg))));
        }
    }
    s
}

/// Writes `trajectory.csv`, `metrics.json` and `metrics.md` into `dir`.
pub fn write_eval(dir: &Path, title: &str, r: &Rollout) -> Result<SegmentMetrics> {
    files::create_dir(dir)?;
    let m = SegmentMetrics::from_rollout(r);
    files::write_atomic(&dir.join("trajectory.csv"), trajectory_csv(r).as_bytes())?;
    files::write_atomic(&dir.join("metrics.json"), m.to_json().as_bytes())?;
    files::write_atomic(&dir.join("metrics.md"), metrics_md(title, &m).as_bytes())?;
    Ok(m)
}

/// Reads a `trajectory.csv` back into a rollout (records and segments; observations rebuilt).
pub fn read_trajectory(path: &Path) -> Result<Rollout> {
    let bad = |m: String| Error::Csv { path: path.into(), message: m };
    let text = String::from_utf8(files::read(path)?).map_err(|_| bad("not UTF-8".into()))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_marks_every_tie_at_printed_precision() {
        let safe = ROWS.iter().find(|r| r.label == "Safe Zone %").unwrap();
        assert_eq!(best_indices(safe, &[Some(99.19), Some(100.0), Some(100.0), None]), vec![1, 2]);
        let jerk = ROWS.iter().find(|r| r.label == "Mean Jerk").unwrap();
        assert_eq!(best_indices(jerk, &[Some(0.0001), Some(-0.0002), Some(0.01)]), vec![0, 1]);
        let mae = ROWS.iter().find(|r| r.label == "MAE").unwrap();
        assert_eq!(best_indices(mae, &[Some(0.534), Some(0.518)]), vec![1]);
        let dist = ROWS.iter().find(|r| r.label == "Mean Distance").unwrap();
        assert!(best_indices(dist, &[Some(1.0)]).is_empty());
    }
}
