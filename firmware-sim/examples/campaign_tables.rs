//! Writes docs/results/faults/CAMPAIGN.md, every figure of RELIABILITY.md's fault section: the
//! seeded sensor-fault campaign (`firmware_sim::faults::campaign`) with the safety envelope on
//! and off, over policies committed in the repository (the golden 16×16 fixture, the 64×64
//! policy of docs/results/policy-64x64 and the seed-0 policies of the sweep, the trained ones
//! quantised on profile seed 0 as `firmware-sim quantize` would), and the fault matrix of the
//! fixture and the 64×64 policy.
//!
//! `cargo run --release -p firmware-sim --example campaign_tables [-- --episodes N --seed S --out FILE]`
//! (defaults 2,000, 1, docs/results/faults/CAMPAIGN.md; about 10 minutes on 2 cores, most of it
//! the five 256×256 policies). The figures depend on nothing but the files and the arguments.

use std::{fmt::Write as _, path::PathBuf};

use acc_core::envelope::Envelope;
use acc_host::profiles::LevelProfiles;
use anyhow::{Context, Result, bail};
use firmware_sim::{
    QPolicy,
    faults::{self, CampaignReport, FaultKind},
};

/// The policies of the campaign: a name and the model file (quantised, or f32 to quantise).
const POLICIES: [(&str, &str); 7] = [
    ("fixture 16×16", "tests/fixtures/golden-16x16.q8.accp"),
    ("curriculum-s0 64×64", "docs/results/policy-64x64/policy.accp"),
    ("curriculum-s0 256×256", "docs/results/sweep/curriculum-s0/policy.accp"),
    ("anti-s0 256×256", "docs/results/sweep/anti-s0/policy.accp"),
    ("baseline-s0 256×256", "docs/results/sweep/baseline-s0/policy.accp"),
    ("mixed-s0 256×256", "docs/results/sweep/mixed-s0/policy.accp"),
    ("adaptive-s0 256×256", "docs/results/sweep/adaptive-s0/policy.accp"),
];

/// The policies whose fault matrix is written.
const MATRIX: [usize; 2] = [0, 1];

struct Args {
    episodes: usize,
    seed: u64,
    out: PathBuf,
}

fn args() -> Result<Args> {
    let mut a = Args { episodes: 2_000, seed: 1, out: PathBuf::from("docs/results/faults/CAMPAIGN.md") };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().with_context(|| format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--episodes" => a.episodes = value.parse().with_context(|| format!("--episodes {value}"))?,
            "--seed" => a.seed = value.parse().with_context(|| format!("--seed {value}"))?,
            "--out" => a.out = value.into(),
            other => bail!("unknown flag {other} (expected --episodes, --seed, --out)"),
        }
    }
    Ok(a)
}

fn load(path: &str, profiles: &LevelProfiles) -> Result<QPolicy> {
    let p = std::path::Path::new(path);
    let q = if path.ends_with(".q8.accp") { Ok(QPolicy::load(p)?) } else { firmware_sim::quantise_file(p, profiles) };
    q.with_context(|| format!("loading {path}"))
}

fn envelope_name(e: Option<Envelope>) -> &'static str {
    if e.is_some() { "on" } else { "off" }
}

fn main() -> Result<()> {
    let a = args()?;
    let profiles = LevelProfiles::generate(0);
    let policies: Vec<QPolicy> = POLICIES.iter().map(|(_, path)| load(path, &profiles)).collect::<Result<_>>()?;
    let jobs: Vec<(usize, Option<Envelope>)> =
        (0..POLICIES.len()).flat_map(|i| [(i, Some(Envelope::DEFAULT)), (i, None)]).collect();
    // Taken last first, so that the slow 256×256 policies start first.
    let workers = acc_host::parallel::workers();
    let slow_first: Vec<&(usize, Option<Envelope>)> = jobs.iter().rev().collect();
    let mut results: Vec<CampaignReport> = acc_host::parallel::map(&slow_first, workers, |&&(i, envelope)| {
        let r = faults::campaign(&policies[i], &profiles, envelope, a.episodes, a.seed);
        eprintln!("{} (envelope {}) done", POLICIES[i].0, envelope_name(envelope));
        r
    })
    .into_iter()
    .collect::<Result<_, _>>()?;
    results.reverse();

    let mut md = String::new();
    let _ = writeln!(md, "# Sensor-fault campaign\n");
    let _ = writeln!(
        md,
        "Written by `cargo run --release -p firmware-sim --example campaign_tables -- --episodes {} --seed {}` \
         (firmware-sim/examples/campaign_tables.rs); every figure below is its output. Each episode is the whole \
         3,600-step test sequence of profile seed 0 with 1–5 faults (NaN, +inf, −inf, spike, stuck, dropout, sign \
         flip) on random channels at random steps for 1–20 steps (dropouts up to 100), drawn from stream 0 of the \
         seed, through the controller's guard (docs/SEMANTICS.md, \"Sensor guard\") and, when on, the safety \
         envelope. Trained policies are quantised on profile seed 0 as `firmware-sim quantize` does.\n",
        a.episodes, a.seed
    );
    let _ = writeln!(
        md,
        "| policy | envelope | faults | panics | non-finite commands | episodes with a collision | collision steps | \
         mean / worst safe zone % | commands lowered | guard: held / rejected / saturated / fallback steps | clean \
         run: safe zone %, collision steps, reward, commands lowered |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for ((i, envelope), r) in jobs.iter().zip(&results) {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} of {} | {} | {:.2} / {:.2} | {} | {} / {} / {} / {} | {:.2}, {}, {:.4}, {} |",
            POLICIES[*i].0,
            envelope_name(*envelope),
            r.faults,
            r.panics,
            r.non_finite_actions,
            r.episodes_with_collision,
            r.episodes,
            r.collisions,
            r.mean_safe_zone_pct,
            r.min_safe_zone_pct,
            r.envelope_steps,
            r.held,
            r.implausible,
            r.saturated,
            r.safe_actions,
            r.clean.safe_zone_pct,
            r.clean.collisions,
            r.clean.avg_reward,
            r.clean_envelope_steps,
        );
    }
    for i in MATRIX {
        let _ = writeln!(
            md,
            "\n## Fault matrix: {}\n\nEpisodes with a collision, out of {}, with one 15-step fault of the kind on the \
             channel, starting at steps 100, 270, …, 3,330 (`firmware_sim::faults::matrix`); envelope on | off.\n",
            POLICIES[i].0,
            faults::matrix_starts().count()
        );
        let _ = writeln!(md, "| fault | ego speed | lead speed | gap |\n|---|---|---|---|");
        let on = faults::matrix(&policies[i], &profiles, Some(Envelope::DEFAULT))?;
        let off = faults::matrix(&policies[i], &profiles, None)?;
        for (k, kind) in FaultKind::ALL.iter().enumerate() {
            let cells: Vec<String> = (0..3).map(|c| format!("{} \\| {}", on[k][c], off[k][c])).collect();
            let _ = writeln!(md, "| {kind:?} | {} |", cells.join(" | "));
        }
    }
    if let Some(dir) = a.out.parent() {
        acc_host::files::create_dir(dir)?;
    }
    acc_host::files::write_atomic(&a.out, md.as_bytes())?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
