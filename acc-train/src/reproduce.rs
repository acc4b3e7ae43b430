//! The whole protocol: profiles, every (schedule, seed) training run, evaluation, the classical
//! controllers, quantisation and the firmware check, and `REPORT.md`.
//!
//! Training runs are separate processes (`acc-train train`), as many at once as `--jobs`
//! (default: the cores), each single-threaded. A run whose `policy.accp` exists is kept; one
//! with checkpoints is resumed. `--shard I/N` takes the jobs whose index is `I` modulo `N`, so a
//! job array can spread a sweep; a later unsharded call (or `acc-eval compare`) gathers them.

use std::{
    fmt::Write as _,
    path::{Path, PathBuf},
    process::{Child, Command, Stdio},
    time::{Duration, Instant},
};

use acc_core::{
    controller::{Cth, Idm},
    metrics::Segment,
};
use acc_eval::{
    compare::{self, RunResult},
    figures, files, paper,
    policy::HostPolicy,
    profiles::LevelProfiles,
    report::{self, ROWS, SegmentMetrics},
    rollout,
};

use crate::{Error, Result};

/// What to reproduce.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Output directory.
    pub out: PathBuf,
    /// Schedules (columns).
    pub schedules: Vec<String>,
    /// Training seeds.
    pub seeds: Vec<u64>,
    /// `(I, N)`: this call runs jobs with index `≡ I (mod N)`.
    pub shard: (usize, usize),
    /// Steps per run.
    pub steps: u64,
    /// Parallel training processes.
    pub jobs: usize,
    /// The profile seed shared by every run.
    pub profile_seed: u64,
    /// Extra `acc-train train` arguments (e.g. smaller networks for a smoke test).
    pub train_args: Vec<String>,
    /// The `acc-train` executable to spawn.
    pub exe: PathBuf,
}

/// One training job.
#[derive(Debug, Clone)]
pub struct Job {
    /// Schedule.
    pub schedule: String,
    /// Seed.
    pub seed: u64,
    /// Run directory.
    pub dir: PathBuf,
}

impl Plan {
    /// All jobs, in (schedule, seed) order.
    pub fn all_jobs(&self) -> Vec<Job> {
        self.schedules
            .iter()
            .flat_map(|s| self.seeds.iter().map(move |&seed| (s.clone(), seed)))
            .map(|(schedule, seed)| Job {
                dir: self.out.join(format!("{}-s{seed}", dir_name(&schedule))),
                schedule,
                seed,
            })
            .collect()
    }

    /// The jobs of this shard.
    pub fn my_jobs(&self) -> Vec<Job> {
        let (i, n) = self.shard;
        self.all_jobs().into_iter().enumerate().filter(|(k, _)| k % n == i).map(|(_, j)| j).collect()
    }
}

fn dir_name(schedule: &str) -> String {
    schedule.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect()
}

/// Parses `A..B` (exclusive end, like Rust ranges) or a single seed.
pub fn parse_seeds(s: &str) -> std::result::Result<Vec<u64>, String> {
    match s.split_once("..") {
        Some((a, b)) => {
            let (a, b): (u64, u64) = (
                a.trim().parse().map_err(|_| format!("bad seed range `{s}`"))?,
                b.trim().parse().map_err(|_| format!("bad seed range `{s}`"))?,
            );
            if a >= b {
                return Err(format!("empty seed range `{s}` (A..B runs A to B-1)"));
            }
            Ok((a..b).collect())
        }
        None => Ok(vec![s.trim().parse().map_err(|_| format!("bad seed `{s}`"))?]),
    }
}

/// Parses `I/N` with `0 ≤ I < N`.
pub fn parse_shard(s: &str) -> std::result::Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("shard `{s}` is not I/N"))?;
    let (i, n): (usize, usize) =
        (i.parse().map_err(|_| format!("bad shard `{s}`"))?, n.parse().map_err(|_| format!("bad shard `{s}`"))?);
    if n == 0 || i >= n {
        return Err(format!("shard `{s}`: need 0 <= I < N"));
    }
    Ok((i, n))
}

fn spawn(plan: &Plan, job: &Job) -> Result<Child> {
    let log = std::fs::File::create(plan.out.join(format!("{}-s{}.log", dir_name(&job.schedule), job.seed)))
        .map_err(acc_eval::files::io_err(&plan.out))?;
    let mut cmd = Command::new(&plan.exe);
    cmd.arg("train").arg("-q");
    if job.dir.join("config.toml").exists() {
        cmd.arg("--resume").arg(&job.dir);
    } else {
        cmd.args(["--schedule", &job.schedule, "--seed", &job.seed.to_string(), "--steps", &plan.steps.to_string()]);
        cmd.args(["--profile-seed", &plan.profile_seed.to_string(), "--out"]).arg(&job.dir).args(&plan.train_args);
    }
    cmd.stdout(Stdio::null()).stderr(log);
    cmd.spawn().map_err(|e| Error::BadConfig(format!("cannot start {}: {e}", plan.exe.display())))
}

fn last_logged_step(dir: &Path) -> u64 {
    std::fs::read_to_string(dir.join("training_log.csv"))
        .ok()
        .and_then(|t| t.lines().last().and_then(|l| l.split(',').next()).and_then(|s| s.parse().ok()))
        .unwrap_or(0)
}

/// Trains every job of this shard that has no `policy.accp` yet, `plan.jobs` at a time.
pub fn train_all(plan: &Plan, say: &mut dyn FnMut(&str)) -> Result<()> {
    let pending: Vec<Job> = plan.my_jobs().into_iter().filter(|j| !j.dir.join("policy.accp").exists()).collect();
    let done = plan.my_jobs().len() - pending.len();
    if done > 0 {
        say(&format!("{done} run(s) already trained, kept"));
    }
    let mut queue = pending.into_iter();
    let mut running: Vec<(Job, Child, Instant)> = Vec::new();
    let mut failures = Vec::new();
    let mut last_report = Instant::now();
    loop {
        while running.len() < plan.jobs.max(1) {
            let Some(job) = queue.next() else { break };
            say(&format!("training {} seed {} -> {}", job.schedule, job.seed, job.dir.display()));
            let child = spawn(plan, &job)?;
            running.push((job, child, Instant::now()));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(500));
        let mut i = 0;
        while i < running.len() {
            if let Some(status) = running[i].1.try_wait().map_err(|e| Error::BadConfig(e.to_string()))? {
                let (job, _, t0) = running.remove(i);
                if status.success() {
                    say(&format!("finished {} seed {} in {:.0} s", job.schedule, job.seed, t0.elapsed().as_secs_f64()));
                } else {
                    say(&format!("FAILED {} seed {} ({status}); see its .log", job.schedule, job.seed));
                    failures.push(job.dir.display().to_string());
                }
            } else {
                i += 1;
            }
        }
        if last_report.elapsed() > Duration::from_secs(60) {
            last_report = Instant::now();
            let status: Vec<String> = running
                .iter()
                .map(|(j, _, _)| format!("{}-s{} at step ≥{}", j.schedule, j.seed, last_logged_step(&j.dir)))
                .collect();
            say(&format!("running: {}", status.join(", ")));
        }
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(Error::BadConfig(format!("training failed for {}", failures.join(", "))))
    }
}

/// Float-vs-fixed result of one run.
#[derive(Debug, Clone)]
pub struct FixedResult {
    /// The run.
    pub dir: String,
    /// Float metrics.
    pub float: SegmentMetrics,
    /// Fixed-point metrics.
    pub fixed: SegmentMetrics,
    /// Largest per-step action difference on the float trajectory (m/s²).
    pub max_action_diff: f64,
    /// Trace hash of the firmware loop.
    pub hash: u64,
}

/// Evaluates one trained run: `eval/`, `policy.q8.accp`, `firmware/`.
pub fn evaluate_run(dir: &Path, profiles: &LevelProfiles) -> Result<(RunResult, FixedResult)> {
    let model = dir.join("policy.accp");
    let bytes = files::read(&model)?;
    let policy = HostPolicy::decode(&model, &bytes)?;
    let lead = profiles.test_sequence();
    let fr = rollout::run(&lead, profiles.lengths(), |o| policy.act(o))?;
    let float =
        report::write_eval(&dir.join("eval"), &format!("{} on profiles {}", model.display(), profiles.source), &fr)?;
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    figures::write_eval_figures(&dir.join("eval"), &name, &fr, Some(&dir.join("training_log.csv")))?;
    let meta = acc_core::model::read_header(&bytes)?.metadata;
    let (q8, _) = firmware_sim::quantize_policy(&policy, profiles, &meta)?;
    let qpath = dir.join("policy.q8.accp");
    files::write_atomic(&qpath, &q8)?;
    let q = firmware_sim::QPolicy::decode(&qpath, &q8)?;
    let fw = firmware_sim::run_firmware(&q, profiles)?;
    let fixed = report::write_eval(&dir.join("firmware"), &format!("{} (integer loop)", qpath.display()), &fw.rollout)?;
    let max_action_diff = firmware_sim::max_action_difference(&policy, &q, &fr.observations);
    let run = RunResult {
        dir: dir.display().to_string(),
        schedule: meta.schedule.to_string(),
        seed: meta.seed,
        metrics: float,
    };
    Ok((run, FixedResult { dir: dir.display().to_string(), float, fixed, max_action_diff, hash: fw.summary.hash.0 }))
}

/// Evaluates the classical controllers into `out/controllers/`.
pub fn evaluate_controllers(out: &Path, profiles: &LevelProfiles) -> Result<Vec<RunResult>> {
    let lead = profiles.test_sequence();
    let (idm, cth) = (Idm::default(), Cth::default());
    let mut results = Vec::new();
    for (name, r) in [
        ("idm", rollout::run(&lead, profiles.lengths(), |o| idm.accel(o))?),
        ("cth", rollout::run(&lead, profiles.lengths(), |o| cth.accel(o))?),
    ] {
        let dir = out.join("controllers").join(name);
        let metrics = report::write_eval(&dir.join("eval"), &format!("{name} controller"), &r)?;
        results.push(RunResult { dir: dir.display().to_string(), schedule: name.to_string(), seed: 0, metrics });
    }
    Ok(results)
}

/// Writes `REPORT.md`.
pub fn write_report(
    plan: &Plan,
    profiles: &LevelProfiles,
    runs: &[RunResult],
    controllers: &[RunResult],
    fixed: &[FixedResult],
) -> Result<PathBuf> {
    let mut s = String::new();
    let seeds = plan.seeds.len();
    let _ = writeln!(s, "# ACC curriculum-RL: reproduction report\n");
    let _ = writeln!(
        s,
        "Generated by `acc-train reproduce`. Profiles: {} (written to `profiles/`). {} schedule(s) × {seeds} seed(s), {} steps each. \
         Test: easy ‖ medium ‖ difficult, 3600 steps, deterministic policy. Definitions: docs/SEMANTICS.md.\n",
        profiles.source,
        plan.schedules.len(),
        plan.steps
    );
    let _ = writeln!(s, "## Our tables (learned policies and classical controllers)\n");
    let mut all = runs.to_vec();
    all.extend_from_slice(controllers);
    s.push_str(&compare::tables_md(&all));

    compare::write_combined_figures(&plan.out, &all)?;
    figures::write_chart(&plan.out.join("profiles"), &figures::profiles_chart(profiles))?;
    let _ = writeln!(s, "## Figures\n");
    for (f, what) in [
        ("profiles", "the three lead profiles"),
        ("combined_distance", "following distance, one panel per schedule (first seed), safe zone 5–30 m"),
        ("combined_speed", "ego and lead speed"),
        ("combined_speed_difference", "speed difference"),
        ("combined_jerk", "jerk"),
    ] {
        let _ = writeln!(s, "![{what}]({f}.png)\n");
    }
    let _ = writeln!(s, "Each run's own figures (and its reward during training) are in `<run>/eval/`.\n");
    let _ = writeln!(s, "## Beside the paper\n\nEach cell: ours / paper. Ours is the mean over seeds.\n");
    for seg in Segment::ALL {
        let _ = writeln!(
            s,
            "### {}\n\n| metric | curriculum | anti | baseline |\n|---|---|---|---|",
            report::table_title(seg)
        );
        let p = paper::table(seg);
        for (ri, label) in paper::LABELS.iter().enumerate() {
            let row = ROWS.iter().find(|r| r.label == *label).expect("paper rows are ours");
            let cells: Vec<String> = (0..3)
                .map(|col| {
                    let name = ["curriculum", "anti", "baseline"][col];
                    let vals: Vec<f64> = runs
                        .iter()
                        .filter(|r| r.schedule == name)
                        .filter_map(|r| (row.get)(r.metrics.get(seg)))
                        .collect();
                    let ours = (!vals.is_empty()).then(|| vals.iter().sum::<f64>() / vals.len() as f64);
                    format!("{} / {}", report::format_value(row, ours), report::format_value(row, Some(p[ri][col])))
                })
                .collect();
            let _ = writeln!(s, "| {label} | {} |", cells.join(" | "));
        }
        s.push('\n');
    }

    let _ = writeln!(s, "## Float vs fixed point (integer firmware loop)\n");
    let _ = writeln!(
        s,
        "| run | safe zone % float → fixed (overall) | MAE float → fixed | collisions float → fixed | max action diff (m/s²) | trace hash |\n|---|---|---|---|---|---|"
    );
    for f in fixed {
        let (a, b) = (&f.float.overall, &f.fixed.overall);
        let _ = writeln!(
            s,
            "| {} | {:.2} → {:.2} | {:.4} → {:.4} | {} → {} | {:.4} | `{:016x}` |",
            f.dir,
            a.safe_zone_pct,
            b.safe_zone_pct,
            a.mae,
            b.mae,
            a.collisions,
            b.collisions,
            f.max_action_diff,
            f.hash
        );
    }

    let _ = writeln!(s, "\n## Reading\n");
    for line in reading(runs, controllers, fixed, seeds) {
        let _ = writeln!(s, "- {line}");
    }
    let path = plan.out.join("REPORT.md");
    files::write_atomic(&path, s.as_bytes())?;
    Ok(path)
}

/// Plain statements the numbers support, and the caveats they carry.
fn reading(runs: &[RunResult], controllers: &[RunResult], fixed: &[FixedResult], seeds: usize) -> Vec<String> {
    let mut out = Vec::new();
    let ok: Vec<&RunResult> =
        runs.iter().filter(|r| r.metrics.overall.safe_zone_pct >= 90.0 && r.metrics.overall.collisions == 0).collect();
    out.push(format!(
        "{} of {} learned policies kept ≥ 90 % of the test in the safe zone with no collision.",
        ok.len(),
        runs.len()
    ));
    if let Some(best) = runs.iter().max_by(|a, b| a.metrics.overall.avg_reward.total_cmp(&b.metrics.overall.avg_reward))
    {
        out.push(format!(
            "Highest overall average reward: `{}` seed {} ({:.3}).",
            best.schedule, best.seed, best.metrics.overall.avg_reward
        ));
    }
    for c in controllers {
        let beaten = runs.iter().filter(|r| r.metrics.overall.avg_reward > c.metrics.overall.avg_reward).count();
        out.push(format!(
            "The {} controller: overall reward {:.3}, safe zone {:.2} %, MAE {:.3} m/s; {beaten} of {} learned policies score a higher reward.",
            c.schedule.to_uppercase(),
            c.metrics.overall.avg_reward,
            c.metrics.overall.safe_zone_pct,
            c.metrics.overall.mae,
            runs.len()
        ));
    }
    let worst =
        fixed.iter().map(|f| (f.float.overall.safe_zone_pct - f.fixed.overall.safe_zone_pct).abs()).fold(0.0, f64::max);
    out.push(format!(
        "Quantisation moved the overall safe-zone share by at most {worst:.2} points across {} policies.",
        fixed.len()
    ));
    if seeds < 5 {
        out.push(format!(
            "With {seeds} seed(s) per schedule, differences between schedules are anecdotes, not evidence: the paper's ordering cannot be confirmed or refuted here. Run `--seeds 0..10` for intervals."
        ));
    }
    out
}
