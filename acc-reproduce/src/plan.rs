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

use acc_host::{files, run_dir::RunDir, training_log};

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
    /// The profile seed shared by every run.
    pub profile_seed: u64,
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
        .map_err(files::io_err(&plan.out))?;
    let mut cmd = Command::new(&plan.exe);
    cmd.args([TRAIN_CHILD, "train", "-q"]);
    if RunDir::new(&job.dir).config().exists() {
        cmd.arg("--resume").arg(&job.dir);
    } else {
        cmd.args(["--schedule", &job.schedule, "--seed", &job.seed.to_string(), "--steps", &plan.steps.to_string()]);
        cmd.args(["--profile-seed", &plan.profile_seed.to_string(), "--out"]).arg(&job.dir).args(&plan.train_args);
    }
    cmd.stdout(Stdio::null()).stderr(log);
    cmd.spawn().map_err(|error| Error::Spawn { exe: plan.exe.clone(), error })
}

/// Trains every job of this shard that has no `policy.accp` yet, `plan.jobs` at a time.
pub fn train_all(plan: &Plan, say: &mut dyn FnMut(&str)) -> Result<()> {
    let pending: Vec<Job> = plan.my_jobs().into_iter().filter(|j| !RunDir::new(&j.dir).policy().exists()).collect();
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
            if let Some(status) =
                running[i].1.try_wait().map_err(|error| Error::Spawn { exe: plan.exe.clone(), error })?
            {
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
                .map(|(j, _, _)| {
                    format!(
                        "{}-s{} at step ≥{}",
                        j.schedule,
                        j.seed,
                        training_log::last_step(&RunDir::new(&j.dir).training_log())
                    )
                })
                .collect();
            say(&format!("running: {}", status.join(", ")));
        }
    }
    if failures.is_empty() { Ok(()) } else { Err(Error::TrainingFailed(failures)) }
}
