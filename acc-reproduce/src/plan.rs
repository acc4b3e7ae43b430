//! The training part of the protocol: which (schedule, seed) runs a call makes, and running them.
//!
//! Training runs are separate processes (this binary re-executed in its `train` mode, which is
//! `acc-train train`), as many at once as `--jobs` (default: the cores), each single-threaded. A run whose `policy.accp` exists is kept; one
//! with checkpoints is resumed. `--shard I/N` takes the jobs whose index is `I` modulo `N`, so a
//! job array can spread a sweep; a later unsharded call (or `acc-eval compare`) gathers them.

use std::{
    path::PathBuf,
    process::{Child, Command, Stdio},
    time::{Duration, Instant},
};

use std::io::IsTerminal;

use acc_host::{files, run_dir::RunDir};
use acc_train::progress::last_progress;
use indicatif::{ProgressBar, ProgressStyle};

use crate::{Error, Result};

/// The first argument that makes this binary a training child (`acc-train train` with the
/// arguments after it).
pub const TRAIN_CHILD: &str = "--train-child";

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
    /// The profile seed the runs train on.
    pub profile_seed: ProfileSeed,
    /// Extra `acc-train train` arguments (e.g. smaller networks for a smoke test).
    pub train_args: Vec<String>,
    /// The executable to spawn for each run (this binary, in its [`TRAIN_CHILD`] mode).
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

/// The profile seed the runs of a plan train on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProfileSeed {
    /// Every run on this one.
    Shared(u64),
    /// Each run on the profile seed equal to its own seed.
    PerRun,
}

impl ProfileSeed {
    /// The profile seed of the run of seed `seed`.
    pub fn of(self, seed: u64) -> u64 {
        match self {
            ProfileSeed::Shared(p) => p,
            ProfileSeed::PerRun => seed,
        }
    }

    /// The profile seed of the test sequence: the shared one, or 0.
    pub fn test(self) -> u64 {
        match self {
            ProfileSeed::Shared(p) => p,
            ProfileSeed::PerRun => 0,
        }
    }
}

/// Parses a `--profile-seed`: a seed, or `run`.
pub fn parse_profile_seed(s: &str) -> std::result::Result<ProfileSeed, String> {
    if s == "run" {
        return Ok(ProfileSeed::PerRun);
    }
    s.parse().map(ProfileSeed::Shared).map_err(|_| format!("profile seed `{s}`: expected a number or `run`"))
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

impl Job {
    /// The training process's stderr log (beside the run directory, so that a new run's
    /// directory starts empty).
    pub fn log(&self, plan: &Plan) -> PathBuf {
        plan.out.join(format!("{}-s{}.log", dir_name(&self.schedule), self.seed))
    }
}

/// How often a training process reports its step (`acc-train train --progress-lines`).
const PROGRESS_EVERY: u64 = 500;

fn spawn(plan: &Plan, job: &Job) -> Result<Child> {
    let log = std::fs::File::create(job.log(plan)).map_err(files::io_err(&plan.out))?;
    let mut cmd = Command::new(&plan.exe);
    cmd.args([TRAIN_CHILD, "train", "-q", "--progress-lines", &PROGRESS_EVERY.to_string()]);
    if RunDir::new(&job.dir).config().exists() {
        cmd.arg("--resume").arg(&job.dir);
    } else {
        cmd.args(["--schedule", &job.schedule, "--seed", &job.seed.to_string(), "--steps", &plan.steps.to_string()]);
        let profile_seed = plan.profile_seed.of(job.seed);
        cmd.args(["--profile-seed", &profile_seed.to_string(), "--out"]).arg(&job.dir).args(&plan.train_args);
    }
    cmd.stdout(Stdio::null()).stderr(log);
    cmd.spawn().map_err(|error| Error::Spawn { exe: plan.exe.clone(), error })
}

/// The step a running job has reported (0 before its first report).
fn reported_step(plan: &Plan, job: &Job) -> u64 {
    std::fs::read_to_string(job.log(plan)).ok().and_then(|t| last_progress(&t)).map_or(0, |(step, _)| step)
}

/// One line for all the jobs of this call: steps done of the total, steps/s, ETA. A live bar on
/// a terminal; otherwise a plain line a minute.
struct Overall {
    bar: ProgressBar,
    total: u64,
    plain: bool,
    last: (Instant, u64),
}

impl Overall {
    fn new(total: u64) -> Self {
        let plain = !std::io::stderr().is_terminal();
        let bar = if plain { ProgressBar::hidden() } else { ProgressBar::new(total) };
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} steps, all runs  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        Overall { bar, total, plain, last: (Instant::now(), 0) }
    }

    fn update(&mut self, done: u64, running: &str, say: &mut dyn FnMut(&str)) {
        self.bar.set_position(done);
        self.bar.set_message(running.to_string());
        let (t, d) = self.last;
        if self.plain && t.elapsed() >= Duration::from_secs(60) {
            let rate = done.saturating_sub(d) as f64 / t.elapsed().as_secs_f64();
            let eta = if rate > 0.0 {
                format!("{:.0} min", self.total.saturating_sub(done) as f64 / rate / 60.0)
            } else {
                "?".into()
            };
            say(&format!("{done}/{} steps, all runs ({rate:.0} steps/s, ETA {eta}); running: {running}", self.total));
            self.last = (Instant::now(), done);
        }
    }
}

/// Trains every job of this shard that has no `policy.accp` yet, `plan.jobs` at a time, with one
/// progress line for all of them.
pub fn train_all(plan: &Plan, say: &mut dyn FnMut(&str)) -> Result<()> {
    let pending: Vec<Job> = plan.my_jobs().into_iter().filter(|j| !RunDir::new(&j.dir).policy().exists()).collect();
    let done = plan.my_jobs().len() - pending.len();
    if done > 0 {
        say(&format!("{done} run(s) already trained, kept"));
    }
    let mut overall = Overall::new(pending.len() as u64 * plan.steps);
    let mut finished_steps = 0;
    let mut queue = pending.into_iter();
    let mut running: Vec<(Job, Child, Instant)> = Vec::new();
    let mut failures = Vec::new();
    loop {
        while running.len() < plan.jobs.max(1) {
            let Some(job) = queue.next() else { break };
            overall.bar.println(format!("training {} seed {} -> {}", job.schedule, job.seed, job.dir.display()));
            if overall.plain {
                say(&format!("training {} seed {} -> {}", job.schedule, job.seed, job.dir.display()));
            }
            let child = spawn(plan, &job)?;
            running.push((job, child, Instant::now()));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(500));
        let mut i = 0;
        while i < running.len() {
            if let Some(status) =
                running[i].1.try_wait().map_err(|error| Error::Spawn { exe: plan.exe.clone(), error })?
            {
                let (job, _, t0) = running.remove(i);
                finished_steps += plan.steps;
                let line = if status.success() {
                    format!("finished {} seed {} in {:.0} s", job.schedule, job.seed, t0.elapsed().as_secs_f64())
                } else {
                    failures.push(job.dir.display().to_string());
                    format!("FAILED {} seed {} ({status}); see {}", job.schedule, job.seed, job.log(plan).display())
                };
                overall.bar.suspend(|| say(&line));
            } else {
                i += 1;
            }
        }
        let steps: Vec<u64> = running.iter().map(|(j, _, _)| reported_step(plan, j).min(plan.steps)).collect();
        let names: Vec<String> =
            running.iter().zip(&steps).map(|((j, _, _), s)| format!("{}-s{} {s}", j.schedule, j.seed)).collect();
        overall.update(finished_steps + steps.iter().sum::<u64>(), &names.join(", "), say);
    }
    overall.bar.finish_and_clear();
    if failures.is_empty() { Ok(()) } else { Err(Error::TrainingFailed(failures)) }
}
