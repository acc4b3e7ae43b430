//! Comparison across runs and seeds: the paper's Tables I–IV with one column per schedule.
//!
//! With several seeds of a schedule, a cell reads `mean [lo, hi] · IQM x (n)`: the mean, its 95%
//! percentile-bootstrap confidence interval (10,000 resamples, a fixed generator so the report is
//! reproducible) and the interquartile mean (rliable's IQM: the mean of the middle 50% of runs).

use std::{collections::BTreeMap, fmt::Write as _, path::Path};

use acc_core::metrics::Segment;
use acc_host::{
    eval_files::{self, EvalMetrics},
    rows::{self, ROWS},
    run_dir::{self, RunDir},
};

use crate::{
    Result,
    figures::{self, Chart},
    stats::{bootstrap_ci, iqm, probability_of_improvement, probability_of_improvement_ci},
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
    pub metrics: EvalMetrics,
}

/// Reads a run directory: `eval/metrics.json` (or `metrics.json`) and the schedule and seed
/// from `policy.accp` (or the directory name when there is no model, e.g. a controller).
pub fn read_run(dir: &Path) -> Result<RunResult> {
    let run = RunDir::new(dir);
    let metrics_path = [run.eval().join(run_dir::METRICS), dir.join(run_dir::METRICS)]
        .into_iter()
        .find(|p| p.exists())
        .ok_or_else(|| acc_host::Error::Io {
            path: run.eval().join(run_dir::METRICS),
            error: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no metrics.json: run `acc-eval run` on this run first",
            ),
        })?;
    let metrics = EvalMetrics::read(&metrics_path)?;
    let (schedule, seed) = match std::fs::read(run.policy()) {
        Ok(bytes) => {
            let h = acc_core::model::read_header(&bytes)
                .map_err(|error| acc_host::Error::Model { path: run.policy(), error })?;
            (h.metadata.schedule.to_string(), h.metadata.seed)
        }
        Err(_) => (run.name(), 0),
    };
    Ok(RunResult { dir: dir.display().to_string(), schedule, seed, metrics })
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
        let _ = writeln!(s, "### {}\n", rows::table_title(seg));
        let _ = writeln!(s, "| metric | {} |", groups.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(groups.len()));
        for row in ROWS {
            let per: Vec<Vec<f64>> = groups
                .iter()
                .map(|(_, rs)| rs.iter().filter_map(|r| (row.get)(r.metrics.get(seg))).collect())
                .collect();
            let means: Vec<Option<f64>> =
                per.iter().map(|v| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)).collect();
            let best = rows::best_indices(row, &means);
            let cells: Vec<String> = per
                .iter()
                .zip(&means)
                .enumerate()
                .map(|(i, (v, m))| {
                    let mut cell = rows::format_value(row, *m);
                    if v.len() > 1 {
                        let (lo, hi) = bootstrap_ci(v, 10_000, 0);
                        cell = format!(
                            "{cell} [{}, {}] · IQM {}",
                            rows::format_value(row, Some(lo)),
                            rows::format_value(row, Some(hi)),
                            rows::format_value(row, Some(iqm(v)))
                        );
                    }
                    if best.contains(&i) { format!("**{cell}**") } else { cell }
                })
                .collect();
            let _ = writeln!(s, "| {} | {} |", row.label, cells.join(" | "));
        }
        s.push('\n');
    }
    s.push_str(&improvement_md(&groups));
    s
}

/// `P(row > column)` of the overall average reward for every pair of schedules with at least two
/// seeds each, with its 95 % stratified-bootstrap interval (empty when fewer than two such).
pub fn improvement_md(groups: &[(String, Vec<&RunResult>)]) -> String {
    let reward = |rs: &[&RunResult]| rs.iter().map(|r| r.metrics.overall.avg_reward).collect::<Vec<f64>>();
    let many: Vec<(&String, Vec<f64>)> =
        groups.iter().filter(|(_, rs)| rs.len() > 1).map(|(k, rs)| (k, reward(rs))).collect();
    if many.len() < 2 {
        return String::new();
    }
    let mut s = String::from(
        "### Probability of improvement, overall average reward\n\nCell: P(row > column) that a run of the row's schedule scores a higher reward than one of the column's (ties count half; 0.5 = no difference) [95 % stratified bootstrap].\n\n",
    );
    let _ = writeln!(s, "| | {} |", many.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(many.len()));
    for (a, x) in &many {
        let cells: Vec<String> = many
            .iter()
            .map(|(b, y)| {
                if a == b {
                    "–".into()
                } else {
                    let (lo, hi) = probability_of_improvement_ci(x, y, 10_000, 0);
                    format!("{:.2} [{lo:.2}, {hi:.2}]", probability_of_improvement(x, y))
                }
            })
            .collect();
        let _ = writeln!(s, "| {a} | {} |", cells.join(" | "));
    }
    s.push('\n');
    s
}

/// Combined figures, one panel per schedule (its first seed), as the paper's combined plots:
/// `combined_distance`, `combined_speed`, `combined_speed_difference`, `combined_jerk`.
pub fn write_combined_figures(out: &Path, runs: &[RunResult]) -> Result<()> {
    let mut panels: Vec<[(&'static str, Chart); 4]> = Vec::new();
    for (schedule, rs) in group(runs) {
        let Some(first) = rs.iter().min_by_key(|r| r.seed) else { continue };
        let dir = Path::new(&first.dir);
        let candidates = [RunDir::new(dir).eval().join(run_dir::TRAJECTORY), dir.join(run_dir::TRAJECTORY)];
        let Some(traj) = candidates.into_iter().find(|p| p.exists()) else {
            continue;
        };
        let rollout = eval_files::read_trajectory(&traj)?;
        panels.push(figures::rollout_charts(&format!("{schedule} (seed {})", first.seed), &rollout));
    }
    if panels.is_empty() {
        return Ok(());
    }
    for k in 0..4 {
        let stem = panels[0][k].0;
        let charts: Vec<_> = panels.iter().map(|p| p[k].1.clone()).collect();
        figures::write_panels(&out.join(format!("combined_{stem}")), &charts)?;
    }
    Ok(())
}
