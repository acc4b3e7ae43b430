//! Compares configurations on the development profile seeds
//! ([`acc_host::profiles::DEVELOPMENT_SEEDS`], 3001–3050), where a configuration's settings are
//! chosen before its answer is measured on the held-out seeds (docs/results/deploy/README.md):
//!
//! `cargo run --release -p acc-reproduce --example development -- [--envelope] DIR...`
//!
//! Each `DIR` is a configuration: a directory of run directories (each holding `policy.accp`, as
//! `acc-train train --out` or `acc-reproduce --out` leave them), or one run directory. Every
//! run's float policy (no envelope, as the held-out evaluation runs it; with `--envelope`, behind
//! the deployed one, as the deploy and family reports judge a controller) drives the test sequence
//! of every development seed; one Markdown row per configuration goes to stdout: the mean reward
//! per step (overall, over runs and seeds), the lowest run's mean, the runs that keep ≥ 99.9 % of
//! steps in the safe zone on every development sequence, the steps outside it and the colliding
//! steps over all of them, the smallest and the largest gap, and the mean jerk variance; and,
//! against tuned CTH under the same setting on the same seeds (its own row first), how many runs
//! beat it (by their mean), the mean and the smallest margin. Nothing is written.

use std::path::{Path, PathBuf};

use acc_core::{envelope::Envelope, metrics::Metrics};
use acc_eval::{anchors::Anchor, stats};
use acc_host::{
    files,
    policy::HostPolicy,
    profiles::{DEVELOPMENT_SEEDS, LevelProfiles},
    rollout::Rollout,
    run_dir::RunDir,
};
use anyhow::{Context, bail};

/// One run over the development seeds (overall segment).
struct Development {
    /// The mean reward per step over the seeds.
    reward: f64,
    /// The lowest safe zone % of them.
    safe_zone: f64,
    /// The steps outside the safe zone, summed over them.
    outside: u64,
    /// The colliding steps, summed over them.
    collisions: u64,
    /// The mean jerk variance over them, m²/s⁶.
    jerk_var: f64,
    /// The smallest and the largest gap over them, m.
    gaps: (f64, f64),
}

/// The run directories of a configuration: `dir` itself when it holds a policy, else its
/// subdirectories that do, in name order.
fn runs_of(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    if RunDir::new(dir).policy().is_file() {
        return Ok(vec![dir.to_path_buf()]);
    }
    let mut runs: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .map(|e| Ok(e?.path()))
        .collect::<std::io::Result<Vec<_>>>()?
        .into_iter()
        .filter(|p| RunDir::new(p).policy().is_file())
        .collect();
    runs.sort();
    if runs.is_empty() {
        bail!("{}: neither a run directory (policy.accp) nor a directory of them", dir.display());
    }
    Ok(runs)
}

/// One run's policy on every development seed's test sequence, behind `envelope` (or none).
fn develop(run: &Path, profiles: &[LevelProfiles], envelope: Option<Envelope>) -> anyhow::Result<Development> {
    let path = RunDir::new(run).policy();
    let policy = HostPolicy::decode(&path, &files::read(&path)?)?;
    over(profiles, |p| Ok(policy.rollout(&p.test_sequence(), p.lengths(), envelope)?))
}

/// Tuned CTH on every development seed's test sequence, behind `envelope` (or none).
fn cth(profiles: &[LevelProfiles], envelope: Option<Envelope>) -> anyhow::Result<Development> {
    over(profiles, |p| Ok(Anchor::Cth.rollout(p, envelope)?))
}

/// The overall metrics of `rollout` on each of `profiles`, summarised.
fn over(
    profiles: &[LevelProfiles],
    rollout: impl Fn(&LevelProfiles) -> anyhow::Result<Rollout>,
) -> anyhow::Result<Development> {
    let metrics =
        profiles.iter().map(|p| Ok(rollout(p)?.metrics.overall().finish())).collect::<anyhow::Result<Vec<_>>>()?;
    let mean = |f: fn(&Metrics) -> f64| stats::mean(&metrics.iter().map(f).collect::<Vec<_>>());
    Ok(Development {
        reward: mean(|m| m.avg_reward),
        safe_zone: metrics.iter().map(|m| m.safe_zone_pct).fold(f64::INFINITY, f64::min),
        outside: metrics.iter().map(Metrics::steps_outside_safe_zone).sum(),
        collisions: metrics.iter().map(|m| m.collisions).sum(),
        jerk_var: mean(|m| m.jerk_var),
        gaps: metrics
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| (lo.min(m.min_distance), hi.max(m.max_distance))),
    })
}

fn main() -> anyhow::Result<()> {
    let mut args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let envelope = if args.first().is_some_and(|a| a.as_os_str() == "--envelope") {
        args.remove(0);
        Some(Envelope::DEFAULT)
    } else {
        None
    };
    if args.is_empty() {
        bail!("usage: development [--envelope] DIR... (each a directory of run directories, or one run directory)");
    }
    let profiles: Vec<LevelProfiles> = DEVELOPMENT_SEEDS.map(LevelProfiles::generate).collect();
    let workers = acc_host::parallel::workers();
    println!(
        "Development seeds {}–{}, overall segment, float policy {}.\n",
        DEVELOPMENT_SEEDS.start(),
        DEVELOPMENT_SEEDS.end(),
        if envelope.is_some() { "behind the deployed envelope" } else { "without the envelope" }
    );
    println!(
        "| configuration | runs | mean reward | lowest run | runs ≥ 99.9 % on every seed | steps outside the safe zone | colliding steps | gaps, m | jerk variance | beat CTH | mean margin | smallest margin |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let steps_per_run: u64 = profiles.iter().map(|p| p.lengths().iter().sum::<usize>() as u64).sum();
    let anchor = cth(&profiles, envelope)?;
    print_row("tuned CTH", std::slice::from_ref(&anchor), steps_per_run, None);
    for dir in &args {
        let runs = runs_of(dir)?;
        let results = acc_host::parallel::map(&runs, workers, |r| develop(r, &profiles, envelope))
            .into_iter()
            .zip(&runs)
            .map(|(r, run)| r.with_context(|| format!("evaluating {}", run.display())))
            .collect::<anyhow::Result<Vec<_>>>()?;
        print_row(&format!("`{}`", dir.display()), &results, steps_per_run, Some(anchor.reward));
    }
    Ok(())
}

/// One configuration's row; its margins over `cth` (CTH's mean reward) where given.
fn print_row(name: &str, results: &[Development], steps_per_run: u64, cth: Option<f64>) {
    let mean = |f: fn(&Development) -> f64| stats::mean(&results.iter().map(f).collect::<Vec<_>>());
    let lowest = results.iter().map(|r| r.reward).fold(f64::INFINITY, f64::min);
    let versus = cth.map_or_else(
        || "– | – | –".to_string(),
        |c| {
            let ahead = results.iter().filter(|r| r.reward > c).count();
            format!("{ahead} of {} | {:+.4} | {:+.4}", results.len(), mean(|r| r.reward) - c, lowest - c)
        },
    );
    println!(
        "| {name} | {} | {:.4} | {lowest:.4} | {} | {} of {} | {} | {:.2}–{:.2} | {:.3} | {versus} |",
        results.len(),
        mean(|r| r.reward),
        results.iter().filter(|r| r.safe_zone >= 99.9).count(),
        results.iter().map(|r| r.outside).sum::<u64>(),
        steps_per_run * results.len() as u64,
        results.iter().map(|r| r.collisions).sum::<u64>(),
        results.iter().map(|r| r.gaps.0).fold(f64::INFINITY, f64::min),
        results.iter().map(|r| r.gaps.1).fold(f64::NEG_INFINITY, f64::max),
        mean(|r| r.jerk_var)
    );
}
