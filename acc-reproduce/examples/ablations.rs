//! The deploy ablations (docs/results/deploy): each ablation's runs against the chosen
//! configuration's runs of the same seeds, paired by seed, on the held-out reward and jerk
//! variance (means over profile seeds 1001–1005, overall segment), from the committed
//! `eval-heldout/*/metrics.json`. Writes docs/results/deploy/ABLATIONS.md:
//! `cargo run --release -p acc-reproduce --example ablations`.

use std::{fmt::Write as _, path::Path};

use acc_eval::stats::{self, rank};
use acc_host::{eval_files::EvalMetrics, files, profiles::HELD_OUT_SEEDS, run_dir::RunDir};

const ROOT: &str = "docs/results/deploy";
const CHOSEN: &str = "64x64";
/// `(directory, the one change it makes)`.
const ABLATIONS: [(&str, &str); 3] = [
    ("ablation-paper-observation", "the paper's observation `[v, v_lead, d]` instead of `lead4+prev`"),
    ("ablation-curriculum", "the curriculum schedule instead of the difficult level only"),
    ("ablation-100k", "100,000 training steps instead of 300,000"),
];
const SEEDS: std::ops::Range<u64> = 0..5;

/// The held-out means of a run's overall reward and jerk variance.
fn held_out(dir: &Path) -> anyhow::Result<(f64, f64)> {
    let run = RunDir::new(dir);
    let m: Vec<EvalMetrics> = HELD_OUT_SEEDS
        .iter()
        .map(|&s| EvalMetrics::read(&run.held_out(s).join("metrics.json")))
        .collect::<Result<_, _>>()?;
    let mean = |f: fn(&EvalMetrics) -> f64| stats::mean(&m.iter().map(f).collect::<Vec<_>>());
    Ok((mean(|m| m.overall.avg_reward), mean(|m| m.overall.jerk_var)))
}

fn main() -> anyhow::Result<()> {
    let root = Path::new(ROOT);
    let chosen: Vec<(f64, f64)> =
        SEEDS.map(|s| held_out(&root.join(CHOSEN).join(format!("baseline-s{s}")))).collect::<anyhow::Result<_>>()?;
    let mut md = String::from(
        "# Ablations of the deploy configuration\n\nWritten by `cargo run --release -p acc-reproduce --example ablations` from the \
         committed runs. Each ablation makes one change to the configuration of `64x64/` and trains seeds 0–4 (each on its own \
         profile seed, as there); the difference is ablation − chosen, paired by seed, on the held-out means (profile seeds \
         1001–1005, overall). p: the exact Wilcoxon signed-rank test of the five differences (the smallest two-sided p five \
         pairs allow is 0.0625).\n\n\
         | change | held-out reward: chosen → ablation | difference, mean [min, max] | chosen better on | p | jerk variance: chosen → ablation |\n\
         |---|---|---|---|---|---|\n",
    );
    for (dir, what) in ABLATIONS {
        let schedule = if dir == "ablation-curriculum" { "curriculum" } else { "baseline" };
        let runs: Vec<(f64, f64)> =
            SEEDS.map(|s| held_out(&root.join(dir).join(format!("{schedule}-s{s}")))).collect::<anyhow::Result<_>>()?;
        let d: Vec<f64> = runs.iter().zip(&chosen).map(|(a, c)| a.0 - c.0).collect();
        let (lo, hi) = d.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
        let mean = |v: &[(f64, f64)], f: fn(&(f64, f64)) -> f64| stats::mean(&v.iter().map(f).collect::<Vec<_>>());
        let _ = writeln!(
            md,
            "| {what} (`{dir}/`) | {:.4} → {:.4} | {:+.4} [{lo:+.4}, {hi:+.4}] | {} of {} | {:.4} | {:.3} → {:.3} |",
            mean(&chosen, |r| r.0),
            mean(&runs, |r| r.0),
            stats::mean(&d),
            d.iter().filter(|x| **x < 0.0).count(),
            d.len(),
            rank::signed_rank(&d).p_value,
            mean(&chosen, |r| r.1),
            mean(&runs, |r| r.1)
        );
    }
    md.push_str(
        "\nThe selection (best validated snapshot against the final one) is ablated on the same runs: `64x64/REPORT.md`, \
         \"Validation during training\".\n",
    );
    files::write_atomic(&root.join("ABLATIONS.md"), md.as_bytes())?;
    print!("{md}");
    Ok(())
}
