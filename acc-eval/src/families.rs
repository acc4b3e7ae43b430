//! Lead families beyond the paper's profiles (docs/SEMANTICS.md §14): every contender behind the
//! same envelope on episodes of the held-out families, whose parameter ranges no training draws,
//! and of the broad training families at held-out seeds (`acc-eval families`, FAMILIES.md,
//! families.json).
//!
//! Each family gives one [`EPISODE`]-step episode per held-out profile seed
//! ([`HELD_OUT_SEEDS`]), on the stream of its index (the training families) or of its index plus
//! [`HELD_OUT_STREAM`] (the held-out ones); every episode starts from a fresh reset.

use std::{fmt::Write as _, path::Path};

use acc_core::{envelope::Envelope, metrics::Metrics, safety::SafetyAccumulator};
use acc_host::{
    families::{self, BROAD, HELD_OUT, NamedFamily},
    files, parallel,
    profiles::HELD_OUT_SEEDS,
    rollout,
};

use crate::{
    Result,
    scenarios::{Contender, VersusCth, by_run_family},
};

/// The steps of an evaluation episode (three equal segments in the metrics).
pub const EPISODE: usize = 1_200;

/// The first stream of the held-out families' episodes (the training families use 0, 1, 2).
pub const HELD_OUT_STREAM: u64 = 100;

/// Every family the report runs: the held-out ones first, then the training ones, with whether
/// each is held out and its first stream.
pub fn all() -> Vec<(NamedFamily, bool, u64)> {
    let held = HELD_OUT.iter().enumerate().map(|(i, f)| (*f, true, HELD_OUT_STREAM + i as u64));
    held.chain(BROAD.iter().enumerate().map(|(i, f)| (*f, false, i as u64))).collect()
}

/// The lead speeds (m/s, what the plant is given) of an episode of `steps` steps of the family
/// named `name` (any of [`all`]) at profile seed `seed`, on the stream the report uses: with
/// [`EPISODE`] steps and a seed of [`HELD_OUT_SEEDS`], the episode the report runs. `None` for a
/// name that is not a family.
pub fn lead(name: &str, seed: u64, steps: usize) -> Option<Vec<f32>> {
    let (f, _, stream) = all().into_iter().find(|(f, _, _)| f.name == name)?;
    Some(families::episode(&f.family, seed, stream, steps).1)
}

/// The names of [`all`], for messages.
pub fn names() -> Vec<&'static str> {
    all().iter().map(|(f, _, _)| f.name).collect()
}

/// One contender on one family's episodes.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FamilyRow {
    /// The family's name.
    pub family: String,
    /// Whether training never draws from it.
    pub held_out: bool,
    /// The contender's label.
    pub controller: String,
    /// `classical`, `float` or `int8`.
    pub kind: &'static str,
    /// The mean over the episodes of the average reward per step.
    pub avg_reward: f64,
    /// The lowest safe-zone share (%) of any episode.
    pub min_safe_zone_pct: f64,
    /// The mean over the episodes of the jerk variance (m²/s⁶).
    pub jerk_var: f64,
    /// Steps with the gap at or below 0, over all episodes.
    pub collisions: u64,
    /// Episodes with a collision.
    pub colliding_episodes: u64,
    /// The closest gap (m) of any episode.
    pub min_distance: f64,
    /// The largest gap (m) of any episode: a controller that stops following shows here.
    pub max_distance: f64,
    /// Of the steps above 5 m/s, the share (%) with a time gap (gap ÷ speed) of 3 s or more, over
    /// all episodes: how much of the time a controller trails far behind
    /// ([`acc_core::safety::SafetyMetrics::trailing_steps`]).
    pub long_time_gap_pct: f64,
}

/// Every contender behind `envelope` (or none) on every family of [`all`].
///
/// # Errors
///
/// A rollout that fails (a non-finite command).
pub fn rows(contenders: &[Contender], envelope: Option<Envelope>) -> Result<Vec<FamilyRow>> {
    let fams = all();
    // Per family, per seed: the noise-free lead speed (the oracle's) and the lead's.
    let episodes: Vec<Vec<(Vec<f32>, Vec<f32>)>> = fams
        .iter()
        .map(|(f, _, stream)| {
            HELD_OUT_SEEDS.iter().map(|&seed| families::episode(&f.family, seed, *stream, EPISODE)).collect()
        })
        .collect();
    let jobs: Vec<(usize, usize)> = (0..contenders.len()).flat_map(|c| (0..fams.len()).map(move |f| (c, f))).collect();
    parallel::map(&jobs, parallel::workers(), |&(c, f)| -> Result<FamilyRow> {
        let contender = &contenders[c];
        let mut overall: Vec<Metrics> = Vec::new();
        let mut max_distance = 0.0f64;
        let (mut moving, mut long) = (0u64, 0u64);
        for (clean, lead) in &episodes[f] {
            let mut driver = contender.driver_knowing(envelope, clean);
            let run = rollout::run_with_previous(lead, [EPISODE / 3; 3], |o, a_prev| driver(o, a_prev).0)?;
            max_distance = run.records.iter().map(|r| f64::from(r.d)).fold(max_distance, f64::max);
            let mut safety = SafetyAccumulator::new(acc_core::dynamics::INITIAL_GAP);
            for r in &run.records {
                safety.push(r);
            }
            let s = safety.finish();
            (moving, long) = (moving + s.fast_steps, long + s.trailing_steps);
            overall.push(run.metrics.overall().finish());
        }
        let n = overall.len() as f64;
        let (family, held_out, _) = &fams[f];
        Ok(FamilyRow {
            family: family.name.to_string(),
            held_out: *held_out,
            controller: contender.label(),
            kind: contender.kind(),
            avg_reward: overall.iter().map(|m| m.avg_reward).sum::<f64>() / n,
            min_safe_zone_pct: overall.iter().map(|m| m.safe_zone_pct).fold(f64::INFINITY, f64::min),
            jerk_var: overall.iter().map(|m| m.jerk_var).sum::<f64>() / n,
            collisions: overall.iter().map(|m| m.collisions).sum(),
            colliding_episodes: overall.iter().filter(|m| m.collisions > 0).count() as u64,
            min_distance: overall.iter().map(|m| m.min_distance).fold(f64::INFINITY, f64::min),
            max_distance,
            long_time_gap_pct: if moving == 0 { 0.0 } else { 100.0 * long as f64 / moving as f64 },
        })
    })
    .into_iter()
    .collect()
}

/// `FAMILIES.md`: per family, per group of contenders (the seeds of a run directory's family
/// together), the mean reward, how many beat tuned CTH, the smallest margin, the safe zone, the
/// jerk against CTH's, collisions and the largest gap; `command` is what wrote it.
pub fn report_md(rows: &[FamilyRow], envelope: bool, command: &str) -> String {
    let mut md = String::from("# Lead families beyond the paper's profiles\n\n");
    let _ = writeln!(
        md,
        "Written by `{command}`. Every controller {} on one {EPISODE}-step episode per held-out profile seed \
         ({}) of each family (docs/SEMANTICS.md §14; `acc_host::families`): first the held-out families, whose \
         parameter ranges no training draws, then the broad training families at seeds no training uses. Per \
         group (the seeds of a run family together): the mean reward per step, how many beat tuned CTH on that \
         family (by their mean over its episodes), the smallest margin, the lowest safe-zone share of any \
         episode, the largest jerk variance as a multiple of CTH's, collision steps (episodes), the largest \
         gap of any episode and the largest share of moving steps (above 5 m/s) at a time gap of 3 s or more \
         (trailing far behind). The `oracle` row is tuned CTH on the episode's noise-free lead speed, which no \
         causal controller has (the DAgger learners' teacher).\n",
        if envelope { "behind the deployed envelope" } else { "without the envelope" },
        HELD_OUT_SEEDS.map(|s| s.to_string()).join(", ")
    );
    let mut names: Vec<(String, bool)> = Vec::new();
    for r in rows {
        if !names.iter().any(|(n, _)| *n == r.family) {
            names.push((r.family.clone(), r.held_out));
        }
    }
    for (name, held_out) in &names {
        let _ = writeln!(md, "## {name} ({})\n", if *held_out { "held out" } else { "a training family" });
        md.push_str(
            "| controllers | runs | mean reward | beat CTH | smallest margin | min safe zone | jerk var ÷ CTH | collisions | largest gap | time gap ≥ 3 s |\n\
             |---|---|---|---|---|---|---|---|---|---|\n",
        );
        let here = || rows.iter().filter(|r| r.family == *name);
        let cth = here().find(|r| r.controller == "cth");
        for (g, rs) in &by_run_family(here(), |r| &r.controller) {
            let scores: Vec<(f64, f64)> = rs.iter().map(|r| (r.avg_reward, r.jerk_var)).collect();
            let VersusCth { mean, beat, margin, jerk } =
                VersusCth::of(g, &scores, cth.map(|c| (c.avg_reward, c.jerk_var)));
            let _ = writeln!(
                md,
                "| {g} | {} | {mean:.4} | {beat} | {margin} | {:.2} % | {jerk} | {} ({}) | {:.1} m | {:.1} % |",
                rs.len(),
                rs.iter().map(|r| r.min_safe_zone_pct).fold(f64::INFINITY, f64::min),
                rs.iter().map(|r| r.collisions).sum::<u64>(),
                rs.iter().map(|r| r.colliding_episodes).sum::<u64>(),
                rs.iter().map(|r| r.max_distance).fold(0.0, f64::max),
                rs.iter().map(|r| r.long_time_gap_pct).fold(0.0, f64::max),
            );
        }
        md.push('\n');
    }
    md
}

/// Writes `FAMILIES.md` and `families.json` into `dir`.
///
/// # Errors
///
/// A file that cannot be written.
pub fn write(dir: &Path, rows: &[FamilyRow], envelope: bool, command: &str) -> Result<()> {
    let json = serde_json::to_string_pretty(rows).expect("plain data serialises") + "\n";
    files::write_atomic(&dir.join("FAMILIES.md"), report_md(rows, envelope, command).as_bytes())?;
    files::write_atomic(&dir.join("families.json"), json.as_bytes())?;
    Ok(())
}
