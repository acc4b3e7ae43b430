//! The deploy ablations (docs/results/deploy): each ablation's runs against its configuration's
//! runs of the same seeds, paired by seed, on the held-out reward and jerk variance (means over
//! profile seeds 1001–1005, overall segment), from the committed `eval-heldout/*/metrics.json`.
//! Writes docs/results/deploy/ABLATIONS.md:
//! `cargo run --release -p acc-reproduce --example ablations`.

use std::{fmt::Write as _, path::Path};

use acc_eval::stats::{self, rank};
use acc_host::{eval_files::EvalMetrics, files, profiles::HELD_OUT_SEEDS, run_dir::RunDir};

const ROOT: &str = "docs/results/deploy";
const SEEDS: std::ops::Range<u64> = 0..5;

/// A configuration's runs: their directory and their schedule (`mixed` names `mixed-s0`, …).
type Runs = (&'static str, &'static str);

/// A configuration and its one-change ablations.
struct Study {
    /// The table's heading.
    title: &'static str,
    /// The configuration's directory and its runs' schedule.
    chosen: Runs,
    /// `(directory, its runs' schedule, the one change it makes)`.
    ablations: &'static [(&'static str, &'static str, &'static str)],
}

const STUDIES: [Study; 2] = [
    Study {
        title: "The deployed configuration: DAgger over `filters+prev` (`dagger-64x64/`)",
        chosen: ("dagger-64x64", "mixed"),
        ablations: &[
            ("dagger-ablation-no-jerk-weight", "mixed", "no weight on the change of command (μ = 0) instead of μ = 1"),
            ("dagger-ablation-half-jerk-weight", "mixed", "μ = 0.5 instead of 1"),
            (
                "dagger-ablation-no-gap-spread",
                "mixed",
                "every collection episode started at 17.5 m instead of 17.5 ± 15 m",
            ),
            (
                "dagger-ablation-no-barrier",
                "mixed",
                "no safe-zone barrier in the targets instead of 0.5 m/s² per m within 8 m of the edges",
            ),
            ("dagger-margin-5-64x64", "mixed", "the barrier within 5 m of the edges instead of 8 m"),
            ("dagger-ablation-lead4-prev", "mixed", "the last four lead speeds (`lead4+prev`) instead of the filters"),
            (
                "dagger-ablation-paper-observation",
                "mixed",
                "the paper's observation `[v, v_lead, d]` instead of `filters+prev`",
            ),
            ("dagger-ablation-no-normalisation", "mixed", "raw inputs instead of scaled ones"),
            (
                "dagger-ablation-difficult-only",
                "baseline",
                "the difficult level only instead of all three drawn uniformly",
            ),
            (
                "dagger-ablation-one-round",
                "mixed",
                "one round (behaviour cloning on the oracle's own states) instead of ten DAgger rounds",
            ),
        ],
    },
    Study {
        title: "SAC over `lead4+prev`, the configuration before DAgger (`64x64/`)",
        chosen: ("64x64", "baseline"),
        ablations: &[
            (
                "ablation-paper-observation",
                "baseline",
                "the paper's observation `[v, v_lead, d]` instead of `lead4+prev`",
            ),
            ("ablation-curriculum", "curriculum", "the curriculum schedule instead of the difficult level only"),
            ("ablation-100k", "baseline", "100,000 training steps instead of 300,000"),
        ],
    },
];

/// A run on the held-out profiles (overall segment).
struct HeldOut {
    /// The mean reward per step over the held-out seeds.
    reward: f64,
    /// The mean jerk variance over them, m²/s⁶.
    jerk_var: f64,
    /// The lowest safe zone % of them.
    safe_zone: f64,
    /// The steps outside the safe zone, summed over them.
    outside: u64,
}

/// A run's held-out means and its lowest safe zone.
fn held_out(dir: &Path) -> anyhow::Result<HeldOut> {
    let run = RunDir::new(dir);
    let m: Vec<EvalMetrics> = HELD_OUT_SEEDS
        .iter()
        .map(|&s| EvalMetrics::read(&run.held_out(s).join("metrics.json")))
        .collect::<Result<_, _>>()?;
    let mean = |f: fn(&EvalMetrics) -> f64| stats::mean(&m.iter().map(f).collect::<Vec<_>>());
    Ok(HeldOut {
        reward: mean(|m| m.overall.avg_reward),
        jerk_var: mean(|m| m.overall.jerk_var),
        safe_zone: m.iter().map(|m| m.overall.safe_zone_pct).fold(f64::INFINITY, f64::min),
        outside: m.iter().map(|m| m.overall.steps_outside_safe_zone()).sum(),
    })
}

/// The ten-seed configurations compared pairwise, seed by seed: `(a, b, what)`, each as
/// `(directory, its runs' schedule)`.
const PAIRS: [(Runs, Runs, &str); 4] = [
    (
        ("dagger-64x64", "mixed"),
        ("64x64", "baseline"),
        "DAgger over `filters+prev` against SAC over `lead4+prev`, 64×64",
    ),
    (("dagger-256x256", "mixed"), ("dagger-64x64", "mixed"), "DAgger at 256×256 against DAgger at 64×64"),
    (
        ("dagger-64x64", "mixed"),
        ("dagger-margin-5-64x64", "mixed"),
        "the barrier within 8 m of the edges against 5 m, 64×64",
    ),
    (
        ("dagger-256x256", "mixed"),
        ("dagger-margin-5-256x256", "mixed"),
        "the barrier within 8 m of the edges against 5 m, 256×256",
    ),
];

/// The held-out means of seeds `seeds` of the runs in `dir` of `schedule`.
fn runs_of(root: &Path, (dir, schedule): Runs, seeds: std::ops::Range<u64>) -> anyhow::Result<Vec<HeldOut>> {
    seeds.map(|s| held_out(&root.join(dir).join(format!("{schedule}-s{s}")))).collect()
}

/// The held-out means of seeds 0–4 of the runs in `dir` of `schedule`.
fn runs(root: &Path, run: Runs) -> anyhow::Result<Vec<HeldOut>> {
    runs_of(root, run, SEEDS)
}

/// One table row, paired by seed: `what`; the mean held-out reward of `first` → `second`; the
/// seeds' differences `diff(first, second)` (mean, range); how many of them favour the first
/// (`favours_first`); their signed-rank p; the mean jerk variance of `first` → `second`; how many
/// runs of each keep ≥ 99.9 % in the safe zone on every held-out seed, and their steps outside it.
fn row(
    what: &str,
    first: &[HeldOut],
    second: &[HeldOut],
    diff: fn(f64, f64) -> f64,
    favours_first: fn(f64) -> bool,
) -> String {
    let d: Vec<f64> = first.iter().zip(second).map(|(a, b)| diff(a.reward, b.reward)).collect();
    let (lo, hi) = d.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
    let mean = |v: &[HeldOut], f: fn(&HeldOut) -> f64| stats::mean(&v.iter().map(f).collect::<Vec<_>>());
    let safe = |v: &[HeldOut]| v.iter().filter(|r| r.safe_zone >= 99.9).count();
    let outside = |v: &[HeldOut]| v.iter().map(|r| r.outside).sum::<u64>();
    format!(
        "| {what} | {:.4} → {:.4} | {:+.4} [{lo:+.4}, {hi:+.4}] | {} of {} | {:.4} | {:.3} → {:.3} | {} → {} | {} → {} |\n",
        mean(first, |r| r.reward),
        mean(second, |r| r.reward),
        stats::mean(&d),
        d.iter().filter(|&&x| favours_first(x)).count(),
        d.len(),
        rank::signed_rank(&d).p_value,
        mean(first, |r| r.jerk_var),
        mean(second, |r| r.jerk_var),
        safe(first),
        safe(second),
        outside(first),
        outside(second)
    )
}

fn main() -> anyhow::Result<()> {
    let root = Path::new(ROOT);
    let mut md = String::from(
        "# Ablations of the deploy configurations\n\nWritten by `cargo run --release -p acc-reproduce --example ablations` from \
         the committed runs. Each ablation makes one change to a configuration and trains seeds 0–4 (each on its own profile \
         seed, as there); the difference is ablation − chosen, paired by seed, on the held-out means (profile seeds \
         1001–1005, overall). p: the exact Wilcoxon signed-rank test of the five differences (the smallest two-sided p five \
         pairs allow is 0.0625).\n",
    );
    for study in &STUDIES {
        let chosen = runs(root, study.chosen)?;
        let _ = write!(
            md,
            "\n## {}\n\n\
             | change | held-out reward: chosen → ablation | difference, mean [min, max] | chosen better on | p | jerk variance: chosen → ablation | runs ≥ 99.9 % safe zone on every held-out seed: chosen → ablation | steps outside the safe zone, all runs' held-out sequences: chosen → ablation |\n\
             |---|---|---|---|---|---|---|---|\n",
            study.title
        );
        for &(dir, schedule, what) in study.ablations {
            let ablation = runs(root, (dir, schedule))?;
            // The difference is ablation − chosen, so the chosen one is better where it is negative.
            md.push_str(&row(
                &format!("{what} (`{dir}/`)"),
                &chosen,
                &ablation,
                |chosen, ablation| ablation - chosen,
                |d| d < 0.0,
            ));
        }
    }
    let _ = write!(
        md,
        "\n## The ten-seed configurations, paired by seed\n\n\
         Seeds 0–9 of each (the same seed trains on the same profile seed in both). p: the exact Wilcoxon signed-rank test \
         of the ten differences.\n\n\
         | comparison | held-out reward: first → second | difference first − second, mean [min, max] | first better on | p | jerk variance: first → second | runs ≥ 99.9 % safe zone on every held-out seed: first → second | steps outside the safe zone, all runs' held-out sequences: first → second |\n\
         |---|---|---|---|---|---|---|---|\n"
    );
    for (a, b, what) in PAIRS {
        let (ra, rb) = (runs_of(root, a, 0..10)?, runs_of(root, b, 0..10)?);
        md.push_str(&row(&format!("{what} (`{}/` − `{}/`)", a.0, b.0), &ra, &rb, |x, y| x - y, |d| d > 0.0));
    }
    md.push_str(
        "\nThe selection (the best validated snapshot against the final one) is ablated on the same runs: each \
         configuration's `REPORT.md`, \"Validation during training\".\n",
    );
    files::write_atomic(&root.join("ABLATIONS.md"), md.as_bytes())?;
    print!("{md}");
    Ok(())
}
