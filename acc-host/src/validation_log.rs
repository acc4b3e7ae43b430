//! `validation.csv`: one row per snapshot a training run validated (docs/SEMANTICS.md §7a). The
//! trainer writes it; the protocols' reports read it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{Error, Result, files};

/// One validation: the snapshot's step and what it did on the validation profiles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidationRow {
    /// Environment steps trained when the snapshot was taken.
    pub step: u64,
    /// Mean over the validation seeds of the overall reward per step.
    pub reward: f64,
    /// The lowest of the validation seeds' overall rewards per step.
    pub worst_reward: f64,
    /// Collisions summed over the validation seeds.
    pub collisions: u64,
    /// The lowest of the validation seeds' safe-zone shares, %.
    pub min_safe_zone_pct: f64,
}

impl ValidationRow {
    /// Whether this snapshot ranks above `other`: no collisions before any, then the higher
    /// mean reward (ties keep the earlier snapshot).
    pub fn beats(&self, other: &ValidationRow) -> bool {
        let key = |r: &ValidationRow| (r.collisions == 0, r.reward);
        key(self).partial_cmp(&key(other)) == Some(std::cmp::Ordering::Greater)
    }
}

/// The best of `rows` by [`ValidationRow::beats`]: the earliest that no later row beats (the
/// snapshot `--select best` deploys).
pub fn best(rows: &[ValidationRow]) -> Option<&ValidationRow> {
    rows.iter().fold(None, |best, row| match best {
        Some(b) if !row.beats(b) => Some(b),
        _ => Some(row),
    })
}

/// Writes `validation.csv` (one row per validation) atomically.
pub fn write(path: &Path, rows: &[ValidationRow]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in rows {
        w.serialize(row).expect("a validation row always serialises into memory");
    }
    let bytes = w.into_inner().expect("writing into memory cannot fail");
    files::write_atomic(path, &bytes)
}

/// Reads `validation.csv`.
pub fn read(path: &Path) -> Result<Vec<ValidationRow>> {
    let bytes = files::read(path)?;
    let bad = |e: csv::Error| Error::Csv { path: path.into(), message: e.to_string() };
    csv::Reader::from_reader(bytes.as_slice()).deserialize().map(|row| row.map_err(bad)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(step: u64, reward: f64, collisions: u64) -> ValidationRow {
        ValidationRow { step, reward, worst_reward: reward, collisions, min_safe_zone_pct: 100.0 }
    }

    #[test]
    fn a_snapshot_without_collisions_beats_a_better_rewarded_one_with() {
        assert!(row(1, -0.6, 0).beats(&row(2, -0.5, 1)));
        assert!(!row(1, -0.5, 1).beats(&row(2, -0.6, 0)));
        assert!(row(1, -0.5, 0).beats(&row(2, -0.6, 0)));
        // A tie keeps the earlier snapshot; NaN never wins.
        assert!(!row(2, -0.5, 0).beats(&row(1, -0.5, 0)));
        assert!(!row(2, f64::NAN, 0).beats(&row(1, -0.5, 0)));
    }
}
