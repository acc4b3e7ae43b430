//! Comparison across runs and seeds: the paper's Tables I–IV with one column per schedule.
//!
//! With several seeds of a schedule, a cell reads `mean [lo, hi] · IQM x (n)`: the mean, its 95%
//! percentile-bootstrap confidence interval (10,000 resamples, a fixed generator so the report is
//! reproducible) and the interquartile mean (rliable's IQM: the mean of the middle 50% of runs).

use std::{collections::BTreeMap, fmt::Write as _, path::Path};

use acc_core::metrics::Segment;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

use crate::{
    Error, Result,
    report::{self, ROWS, SegmentMetrics},
};

/// One evaluated run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The run directory.
    pub dir: String,
    /// The schedule (column) it belongs to.
    pub schedule: String,
    /// The training seed.
    pub seed: u64,
    /// Its metrics.
    pub metrics: SegmentMetrics,
}

/// Reads a run directory: `eval/metrics.json` (or `metrics.json`) and the schedule and seed
/// from `policy.accp` (or the directory name when there is no model, e.g. a controller).
pub fn read_run(dir: &Path) -> Result<RunResult> {
    let metrics_path = [dir.join("eval/metrics.json"), dir.join("metrics.json")]
        .into_iter()
        .find(|p| p.exists())
        .ok_or_else(|| Error::Io {
            path: dir.join("eval/metrics.json"),
            error: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no metrics.json: run `acc-eval run` on this run first",
            ),
        })?;
    let metrics = SegmentMetrics::read(&metrics_path)?;
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let (schedule, seed) = match std::fs::read(dir.join("policy.accp")) {
        Ok(bytes) => {
            let h = acc_core::model::read_header(&bytes)
                .map_err(|error| Error::Model { path: dir.join("policy.accp"), error })?;
            (h.metadata.schedule.to_string(), h.metadata.seed)
        }
        Err(_) => (name.clone(), 0),
    };
    Ok(RunResult { dir: dir.display().to_string(), schedule, seed, metrics })
}

/// The interquartile mean: the mean of the values between the 25th and 75th percentiles, with
/// fractional weights at the edges (rliable's definition, scipy's `trim_mean(x, 0.25)`).
pub fn iqm(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let (lo, hi) = (0.25 * n, 0.75 * n);
    let mut sum = 0.0;
    for (i, x) in v.iter().enumerate() {
        let (a, b) = (i as f64, i as f64 + 1.0);
        let w = (b.min(hi) - a.max(lo)).max(0.0);
        sum += w * x;
    }
    sum / (hi - lo)
}

/// The 95% percentile-bootstrap confidence interval of the mean.
pub fn bootstrap_ci(values: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = values.len();
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| values[((rng.next_u64() as u128 * n as u128) >> 64) as usize]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let q = |p: f64| means[((p * (resamples - 1) as f64).round() as usize).min(resamples - 1)];
    (q(0.025), q(0.975))
}

/// Groups runs by schedule, in the paper's column order first.
pub fn group(runs: &[RunResult]) -> Vec<(String, Vec<&RunResult>)> {
    let mut by: BTreeMap<String, Vec<&RunResult>> = BTreeMap::new();
    for r in runs {
        by.entry(r.schedule.clone()).or_default().push(r);
    }
    let order = ["curriculum", "anti", "baseline", "mixed"];
    let mut out: Vec<_> = by.into_iter().collect();
    out.sort_by_key(|(s, _)| (order.iter().position(|o| o == s).unwrap_or(order.len()), s.clone()));
    out
}

/// The comparison tables as Markdown; the best value of each row in **bold**.
pub fn tables_md(runs: &[RunResult]) -> String {
    let groups = group(runs);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Columns: {}.\n",
        groups
            .iter()
            .map(|(k, v)| format!("`{k}` ({} seed{})", v.len(), if v.len() == 1 { "" } else { "s" }))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if groups.iter().any(|(_, v)| v.len() > 1) {
        s.push_str("Cells with several seeds: mean [95% bootstrap CI] · IQM.\n\n");
    }
    for seg in Segment::ALL {
        let _ = writeln!(s, "### {}\n", report::table_title(seg));
        let _ = writeln!(s, "| metric | {} |", groups.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(groups.len()));
        for row in ROWS {
            let per: Vec<Vec<f64>> = groups
                .iter()
                .map(|(_, rs)| rs.iter().filter_map(|r| (row.get)(r.metrics.get(seg))).collect())
                .collect();
            let means: Vec<Option<f64>> =
                per.iter().map(|v| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)).collect();
            let best = report::best_indices(row, &means);
            let cells: Vec<String> = per
                .iter()
                .zip(&means)
                .enumerate()
                .map(|(i, (v, m))| {
                    let mut cell = report::format_value(row, *m);
                    if v.len() > 1 {
                        let (lo, hi) = bootstrap_ci(v, 10_000, 0);
                        cell = format!(
                            "{cell} [{}, {}] · IQM {}",
                            report::format_value(row, Some(lo)),
                            report::format_value(row, Some(hi)),
                            report::format_value(row, Some(iqm(v)))
                        );
                    }
                    if best.contains(&i) { format!("**{cell}**") } else { cell }
                })
                .collect();
            let _ = writeln!(s, "| {} | {} |", row.label, cells.join(" | "));
        }
        s.push('\n');
    }
    s
}

/// Combined figures, one panel per schedule (its first seed), as the paper's combined plots:
/// `combined_distance`, `combined_speed`, `combined_speed_difference`, `combined_jerk`.
pub fn write_combined_figures(out: &Path, runs: &[RunResult]) -> Result<()> {
    let mut panels: Vec<[(&'static str, crate::figures::Chart); 4]> = Vec::new();
    for (schedule, rs) in group(runs) {
        let Some(first) = rs.iter().min_by_key(|r| r.seed) else { continue };
        let dir = Path::new(&first.dir);
        let Some(traj) = [dir.join("eval/trajectory.csv"), dir.join("trajectory.csv")].into_iter().find(|p| p.exists())
        else {
            continue;
        };
        let rollout = report::read_trajectory(&traj)?;
        panels.push(crate::figures::rollout_charts(&format!("{schedule} (seed {})", first.seed), &rollout));
    }
    if panels.is_empty() {
        return Ok(());
    }
    for k in 0..4 {
        let stem = panels[0][k].0;
        let charts: Vec<_> = panels.iter().map(|p| p[k].1.clone()).collect();
        crate::figures::write_panels(&out.join(format!("combined_{stem}")), &charts)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_matches_trimmed_mean() {
        // scipy.stats.trim_mean([1..8], 0.25) = mean(3, 4, 5, 6) = 4.5
        assert_eq!(iqm(&[8.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]), 4.5);
        // n = 5: weights 0.75·x2 + x3 + 0.75·x4 over 2.5 → with 1..5: (1.5 + 3 + 3) / 2.5 = 3
        assert!((iqm(&[1.0, 2.0, 3.0, 4.0, 5.0]) - 3.0).abs() < 1e-12);
        assert_eq!(iqm(&[7.0]), 7.0);
    }

    #[test]
    fn bootstrap_brackets_the_mean() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        let (lo, hi) = bootstrap_ci(&v, 2000, 0);
        assert!(lo < 4.0 && 4.0 < hi && lo >= 1.0 && hi <= 10.0);
        assert_eq!(bootstrap_ci(&[5.0, 5.0], 100, 1), (5.0, 5.0));
    }
}
