//! Comparison across runs and seeds: the paper's Tables I–IV with one column per schedule.
//!
//! With several seeds of a schedule, a cell reads `mean [lo, hi] · IQM x`: the mean, its 95 %
//! BCa bootstrap interval ([`RESAMPLES`] resamples, a fixed generator so the report is reproducible)
//! and the interquartile mean (rliable's IQM, `trim_mean(x, 0.25)`: ⌊n/4⌋ runs dropped at each
//! end).

use std::{collections::BTreeMap, fmt::Write as _, path::Path};

use acc_core::metrics::Segment;
use acc_host::{
    eval_files::{self, EvalMetrics},
    rows::{self, ROWS, Row},
    run_dir::{self, RunDir},
};

use crate::{
    Result,
    figures::{self, Chart},
    stats::{RESAMPLES, bca_ci, iqm, mean},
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
    /// Its metrics on the test sequence of its training profiles.
    pub metrics: EvalMetrics,
    /// Its metrics on each held-out profile seed's test sequence
    /// ([`acc_host::profiles::HELD_OUT_SEEDS`], in order), when all were evaluated; else empty.
    pub held_out: Vec<EvalMetrics>,
    /// The profile seed it trained on (0 for a controller).
    pub profile_seed: u64,
}

impl RunResult {
    /// The held-out score of `row` on `seg`: its mean over the held-out seeds.
    pub fn held_out_score(&self, row: &rows::Row, seg: Segment) -> Option<f64> {
        let v: Option<Vec<f64>> = self.held_out.iter().map(|m| (row.get)(m.get(seg))).collect();
        v.filter(|v| !v.is_empty()).map(|v| mean(&v))
    }
}

/// The held-out evaluations of a run directory, when every held-out seed has one.
pub fn read_held_out(dir: &Path) -> Result<Vec<EvalMetrics>> {
    let run = RunDir::new(dir);
    let paths: Vec<_> =
        acc_host::profiles::HELD_OUT_SEEDS.iter().map(|&s| run.held_out(s).join(run_dir::METRICS)).collect();
    if !paths.iter().all(|p| p.exists()) {
        return Ok(Vec::new());
    }
    Ok(paths.iter().map(|p| EvalMetrics::read(p)).collect::<std::result::Result<_, _>>()?)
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
    let (schedule, seed, profile_seed) = match std::fs::read(run.policy()) {
        Ok(bytes) => {
            let h = acc_core::model::read_header(&bytes)
                .map_err(|error| acc_host::Error::Model { path: run.policy(), error })?;
            (h.metadata.schedule.to_string(), h.metadata.seed, h.metadata.profile_seed)
        }
        Err(_) => (run.name(), 0, 0),
    };
    let held_out = read_held_out(dir)?;
    Ok(RunResult { dir: dir.display().to_string(), schedule, seed, metrics, held_out, profile_seed })
}

/// Groups runs by schedule, in the paper's column order first.
pub fn group(runs: &[RunResult]) -> Vec<(String, Vec<&RunResult>)> {
    let mut by: BTreeMap<String, Vec<&RunResult>> = BTreeMap::new();
    for r in runs {
        by.entry(r.schedule.clone()).or_default().push(r);
    }
    use acc_host::schedule_names::{ADAPTIVE, ANTI, BASELINE, CURRICULUM, MIXED};
    let order = [CURRICULUM, ANTI, BASELINE, MIXED, ADAPTIVE];
    let mut out: Vec<_> = by.into_iter().collect();
    out.sort_by_key(|(s, _)| (order.iter().position(|o| o == s).unwrap_or(order.len()), s.clone()));
    out
}

/// The rows of the held-out table: the headline metrics.
const HELD_OUT_ROWS: [&Row; 4] = [&rows::AVG_REWARD, &rows::MAE, &rows::SAFE_ZONE, &rows::COLLISIONS];

/// The section "Held-out profiles", heading included: training-profile vs held-out scores
/// (overall test sequence) per schedule, the mean over seeds of each, and the generalisation gap
/// (training − held-out) with its 95 % BCa bootstrap interval over seeds. Runs without held-out
/// evaluations are left out; `None` when no run has them.
pub fn held_out_md(runs: &[RunResult]) -> Option<String> {
    let with: Vec<RunResult> = runs.iter().filter(|r| !r.held_out.is_empty()).cloned().collect();
    if with.is_empty() {
        return None;
    }
    let groups = group(&with);
    let seeds = acc_host::profiles::HELD_OUT_SEEDS;
    let mut s = format!("## Held-out profiles (profile seeds {}–{})\n\n", seeds[0], seeds[seeds.len() - 1]);
    let _ = writeln!(
        s,
        "Overall test sequence. Each cell: training profiles → held-out profiles (mean over the {} held-out seeds, then over training seeds); gap = training − held-out, mean [95 % BCa bootstrap interval over seeds].\n",
        acc_host::profiles::HELD_OUT_SEEDS.len()
    );
    let _ = writeln!(s, "| metric | {} |", groups.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(groups.len()));
    for row in HELD_OUT_ROWS {
        let cells: Vec<String> = groups
            .iter()
            .map(|(_, rs)| {
                let pairs: Vec<(f64, f64)> = rs
                    .iter()
                    .filter_map(|r| Some(((row.get)(&r.metrics.overall)?, r.held_out_score(row, Segment::Overall)?)))
                    .collect();
                if pairs.is_empty() {
                    return "–".into();
                }
                let train = mean(&pairs.iter().map(|p| p.0).collect::<Vec<_>>());
                let held = mean(&pairs.iter().map(|p| p.1).collect::<Vec<_>>());
                let gaps: Vec<f64> = pairs.iter().map(|p| p.0 - p.1).collect();
                let gap = mean(&gaps);
                let mut cell = format!(
                    "{} → {}; gap {}",
                    rows::format_value(row, Some(train)),
                    rows::format_value(row, Some(held)),
                    rows::format_value(row, Some(gap))
                );
                if gaps.len() > 1 {
                    let (lo, hi) = bca_ci(&gaps, RESAMPLES, 0);
                    cell = format!(
                        "{cell} [{}, {}]",
                        rows::format_value(row, Some(lo)),
                        rows::format_value(row, Some(hi))
                    );
                }
                cell
            })
            .collect();
        let _ = writeln!(s, "| {} | {} |", row.label, cells.join(" | "));
    }
    let flagged: Vec<&RunResult> =
        with.iter().filter(|r| acc_host::profiles::HELD_OUT_SEEDS.contains(&r.profile_seed)).collect();
    for r in flagged {
        let _ = writeln!(
            s,
            "\n**Note**: `{}` trained on profile seed {}, one of the held-out seeds: its held-out score is not held out.",
            r.dir, r.profile_seed
        );
    }
    Some(s)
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
        s.push_str("Cells with several seeds: mean [95 % BCa bootstrap interval] · IQM.\n\n");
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
                        let (lo, hi) = bca_ci(v, RESAMPLES, 0);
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
    s
}

/// The across-seed figures of the overall average reward: `performance_profile` (fraction of
/// runs above each threshold, per schedule; with a second panel zoomed to the runs above the
/// lower fence when some lie below it) and `seeds_strip` (one dot per run), PNG and SVG.
/// Controllers (runs without a training seed of their own) are left out.
pub fn write_seed_figures(out: &Path, runs: &[RunResult]) -> Result<()> {
    let learned: Vec<RunResult> = runs.iter().filter(|r| !crate::anchors::is_anchor(&r.schedule)).cloned().collect();
    let groups = group(&learned);
    if groups.is_empty() {
        return Ok(());
    }
    let scores: Vec<(String, Vec<f64>)> =
        groups.iter().map(|(k, rs)| (k.clone(), rs.iter().map(|r| r.metrics.overall.avg_reward).collect())).collect();
    let metric = figures::Metric::OverallAvgReward;
    let profiles: Vec<Chart> = std::iter::once(figures::performance_profile_chart(metric, &scores))
        .chain(figures::performance_profile_bulk_chart(metric, &scores))
        .collect();
    figures::write_panels(&out.join(figures::Figure::PerformanceProfile.stem()), &profiles)?;
    let mut seeds: Vec<(String, Vec<(u64, f64)>)> = groups
        .iter()
        .map(|(k, rs)| (k.clone(), rs.iter().map(|r| (r.seed, r.metrics.overall.avg_reward)).collect()))
        .collect();
    seeds.iter_mut().for_each(|(_, v)| v.sort_by_key(|p| p.0));
    figures::write_chart(&out.join(figures::Figure::SeedsStrip.stem()), &figures::strip_chart(metric, &seeds))?;
    Ok(())
}

/// Combined figures, one panel per schedule (its first seed), as the paper's combined plots:
/// [`figures::Figure::Combined`].
pub fn write_combined_figures(out: &Path, runs: &[RunResult]) -> Result<()> {
    let mut panels: Vec<[(figures::Figure, Chart); 4]> = Vec::new();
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
    for (k, panel) in figures::Panel::ALL.into_iter().enumerate() {
        let charts: Vec<_> = panels.iter().map(|p| p[k].1.clone()).collect();
        figures::write_panels(&out.join(figures::Figure::Combined(panel).stem()), &charts)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use acc_core::metrics::Metrics;

    fn metrics(avg_reward: f64) -> EvalMetrics {
        let m = Metrics { avg_reward, ..Metrics::default() };
        EvalMetrics { easy: m, medium: m, difficult: m, overall: m }
    }

    fn run(seed: u64, train: f64, held: f64, profile_seed: u64) -> RunResult {
        RunResult {
            dir: format!("x-s{seed}"),
            schedule: "x".into(),
            seed,
            metrics: metrics(train),
            held_out: vec![metrics(held); 5],
            profile_seed,
        }
    }

    #[test]
    fn held_out_table_by_hand() {
        assert_eq!(held_out_md(&[RunResult { held_out: Vec::new(), ..run(0, -1.0, -1.0, 0) }]), None);
        // Training -1 and -2, held-out -1.5 and -3: means -1.5 → -2.25, gaps 0.5 and 1 (mean 0.75).
        let md = held_out_md(&[run(0, -1.0, -1.5, 0), run(1, -2.0, -3.0, 1002)]).unwrap();
        assert!(md.starts_with("## Held-out profiles (profile seeds 1001–1005)\n\n"), "{md}");
        let reward = md.lines().find(|l| l.starts_with("| Avg. Reward")).unwrap();
        assert!(reward.contains("-1.500 → -2.250; gap 0.750 ["), "{reward}");
        assert!(md.contains("`x-s1` trained on profile seed 1002"), "{md}");
    }
}
