//! Compares configurations on the development profile seeds
//! ([`acc_host::profiles::DEVELOPMENT_SEEDS`], 3001–3050), where a configuration's settings are
//! chosen before its answer is measured on the held-out seeds (docs/results/deploy/README.md):
//!
//! `cargo run --release -p acc-reproduce --example development -- [--envelope] [--families] DIR...`
//!
//! Each `DIR` is a configuration: a directory of run directories (each holding `policy.accp`, as
//! `acc-train train --out` or `acc-reproduce --out` leave them), or one run directory. Every
//! run's float policy (no envelope, as the held-out evaluation runs it; with `--envelope`, behind
//! the deployed one, as the deploy and family reports judge a controller) drives the test sequence
//! of every development seed, or with `--families` one 1,200-step episode per development seed
//! of each broad *training* family (`sines`, `drive`, `stop-and-go`, on the streams the family
//! report draws them from; docs/SEMANTICS.md §14), one table per family: never a held-out
//! family, whose ranges a choice made here must not see. One Markdown row per configuration goes
//! to stdout: the mean reward
//! per step (overall, over runs and seeds), the lowest run's mean, the runs that keep ≥ 99.9 % of
//! steps in the safe zone on every development sequence, the steps outside it and the colliding
//! steps over all of them, the smallest and the largest gap, and the mean jerk variance; and,
//! against tuned CTH under the same setting on the same seeds (its own row first), how many runs
//! beat it (by their mean), the mean and the smallest margin. Nothing is written.

use std::path::{Path, PathBuf};

use acc_core::{envelope::Envelope, metrics::Metrics};
use acc_eval::{anchors::Anchor, families::EPISODE, stats};
use acc_host::{
    families, files,
    policy::HostPolicy,
    profiles::{DEVELOPMENT_SEEDS, LevelProfiles},
    rollout::{self, Rollout},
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

/// A development sequence: the lead speeds the plant is given (m/s) and its three segments.
struct Sequence {
    lead: Vec<f32>,
    lengths: [usize; 3],
}

/// One run's policy on every sequence, behind `envelope` (or none).
fn develop(run: &Path, sequences: &[Sequence], envelope: Option<Envelope>) -> anyhow::Result<Development> {
    let path = RunDir::new(run).policy();
    let policy = HostPolicy::decode(&path, &files::read(&path)?)?;
    over(sequences, |s| Ok(policy.rollout(&s.lead, s.lengths, envelope)?))
}

/// Tuned CTH on every sequence, behind `envelope` (or none).
fn cth(sequences: &[Sequence], envelope: Option<Envelope>) -> anyhow::Result<Development> {
    over(sequences, |s| {
        let mut drive = Anchor::Cth.driver(envelope).context("tuned CTH drives without the noise-free lead")?;
        Ok(rollout::run_with_previous(&s.lead, s.lengths, |o, a_prev| drive(o, a_prev).0)?)
    })
}

/// The overall metrics of `rollout` on each of `sequences`, summarised.
fn over(sequences: &[Sequence], rollout: impl Fn(&Sequence) -> anyhow::Result<Rollout>) -> anyhow::Result<Development> {
    let metrics =
        sequences.iter().map(|s| Ok(rollout(s)?.metrics.overall().finish())).collect::<anyhow::Result<Vec<_>>>()?;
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
    let mut flag = |name: &str| {
        let at = args.iter().position(|a| a.as_os_str() == name);
        at.map(|i| args.remove(i)).is_some()
    };
    let envelope = flag("--envelope").then_some(Envelope::DEFAULT);
    let on_families = flag("--families");
    if args.is_empty() {
        bail!(
            "usage: development [--envelope] [--families] DIR... (each a directory of run directories, or one run directory)"
        );
    }
    let behind = if envelope.is_some() { "behind the deployed envelope" } else { "without the envelope" };
    let (first, last) = (DEVELOPMENT_SEEDS.start(), DEVELOPMENT_SEEDS.end());
    if !on_families {
        let sequences: Vec<Sequence> = DEVELOPMENT_SEEDS
            .map(|seed| {
                let p = LevelProfiles::generate(seed);
                Sequence { lead: p.test_sequence(), lengths: p.lengths() }
            })
            .collect();
        println!("Development seeds {first}–{last}, overall segment, float policy {behind}.\n");
        return table(&sequences, envelope, &args);
    }
    println!(
        "The broad training families, one {EPISODE}-step episode per development seed {first}–{last}, overall, float policy {behind}."
    );
    for (family, held_out, stream) in acc_eval::families::all() {
        if held_out {
            continue;
        }
        let sequences: Vec<Sequence> = DEVELOPMENT_SEEDS
            .map(|seed| Sequence {
                lead: families::episode(&family.family, seed, stream, EPISODE).1,
                lengths: [EPISODE / 3; 3],
            })
            .collect();
        println!("\n## {}\n", family.name);
        table(&sequences, envelope, &args)?;
    }
    Ok(())
}

/// One table: tuned CTH's row, then one row per configuration of `dirs`, on `sequences`.
fn table(sequences: &[Sequence], envelope: Option<Envelope>, dirs: &[PathBuf]) -> anyhow::Result<()> {
    let workers = acc_host::parallel::workers();
    println!(
        "| configuration | runs | mean reward | lowest run | runs ≥ 99.9 % on every seed | steps outside the safe zone | colliding steps | gaps, m | jerk variance | beat CTH | mean margin | smallest margin |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let steps_per_run: u64 = sequences.iter().map(|s| s.lead.len() as u64).sum();
    let anchor = cth(sequences, envelope)?;
    print_row("tuned CTH", std::slice::from_ref(&anchor), steps_per_run, None);
    for dir in dirs {
        let runs = runs_of(dir)?;
        let results = acc_host::parallel::map(&runs, workers, |r| develop(r, sequences, envelope))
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
