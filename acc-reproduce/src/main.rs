//! `acc-reproduce`: the whole protocol on defaults, or any slice of it.

use std::{path::PathBuf, process::ExitCode, time::Instant};

use acc_host::{files, profiles::LevelProfiles};
use acc_reproduce::{
    evaluate, plan,
    plan::{Plan, TRAIN_CHILD},
    report,
};
use anyhow::{Context, Result};
use clap::Parser;

#[derive(Parser)]
#[command(
    name = "acc-reproduce",
    version,
    about = "The whole protocol: profiles, every (schedule, seed) run in parallel, evaluation, classical \
             controllers, quantisation, the firmware check, and DIR/REPORT.md"
)]
struct Cli {
    /// Output directory.
    #[arg(long, default_value = "runs/paper")]
    out: PathBuf,
    /// Training seeds: `N` or `A..B` (B exclusive).
    #[arg(long, default_value = "0")]
    seeds: String,
    /// Run only the jobs whose index is I modulo N (0 <= I < N), for job arrays.
    #[arg(long, default_value = "0/1", value_parser = plan::parse_shard)]
    shard: (usize, usize),
    /// Schedules to train.
    #[arg(long, value_delimiter = ',', default_value = "curriculum,anti,baseline,mixed")]
    schedules: Vec<String>,
    /// Steps per run.
    #[arg(long, default_value_t = 100_000)]
    steps: u64,
    /// Training processes at once [default: the number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// The profile seed every run trains on, or `run`: each run on the profile seed equal to its
    /// own seed. The test sequence is profile seed 0's either way (it is the training profile of
    /// a run that trains on seed 0), or this seed's when one is given.
    #[arg(long, default_value = "0", value_parser = plan::parse_profile_seed)]
    profile_seed: plan::ProfileSeed,
    /// Quantise and check a policy even when its float policy collides on the test or the
    /// validation profiles (by default such a policy is reported and not deployed).
    #[arg(long)]
    deploy_colliding: bool,
    /// Extra arguments for every training run, as `acc-train train` takes them (after `--`), e.g.
    /// `-- --actor-hidden 64,64`; checked before anything trains (the actor must be a shape
    /// evaluation can load).
    #[arg(last = true)]
    train_args: Vec<String>,
}

/// Reads the extra training arguments as a training run will, before anything is trained: a
/// bad flag, a bad value, or an actor that evaluation cannot load (hours of training lost at the
/// first evaluation) is reported now (`acc-train`'s own validation says all three).
fn check_train_args(train_args: &[String]) -> Result<()> {
    acc_train::cli::resolve_train_args(train_args).context("the arguments after --")?;
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    let Cli { out, seeds, shard, schedules, steps, jobs, profile_seed, deploy_colliding, train_args } = cli;
    for s in &schedules {
        s.parse::<acc_train::schedule::Schedule>()?;
    }
    check_train_args(&train_args)?;
    let seeds = plan::parse_seeds(&seeds).map_err(anyhow::Error::msg)?;
    let jobs = jobs.unwrap_or_else(acc_host::parallel::workers);
    let exe = std::env::current_exe().context("locating acc-reproduce")?;
    let plan = Plan { out, schedules, seeds, shard, steps, jobs, profile_seed, train_args, exe };
    let t0 = Instant::now();
    let say = |m: &str| eprintln!("[{:>6.0} s] {m}", t0.elapsed().as_secs_f64());
    files::create_dir(&plan.out)?;
    let profiles = LevelProfiles::generate(profile_seed.test());
    profiles.write_dir(&plan.out.join("profiles"))?;
    say(&format!("{} job(s) in this shard, {} at a time", plan.my_jobs().len(), jobs));
    plan::train_all(&plan, &mut { say })?;
    let mine = if shard.1 > 1 { plan.my_jobs() } else { plan.all_jobs() };
    let dirs: Vec<PathBuf> = mine.iter().map(|j| j.dir.clone()).collect();
    let (runs, fixed) = evaluate::evaluate_runs(&dirs, &profiles, deploy_colliding, jobs, &say)?;
    if shard.1 > 1 {
        say("shard done: run the same command without --shard to gather every run into REPORT.md");
    } else {
        let controllers = evaluate::evaluate_controllers(&plan.out, &profiles)?;
        let report = report::write_report(&plan, &profiles, &runs, &controllers, &fixed)?;
        say(&format!("wrote {}", report.display()));
    }
    Ok(())
}

fn main() -> ExitCode {
    // A training run of the protocol: this binary re-executed as `acc-train train`, so that
    // `cargo run -p acc-reproduce` needs no other binary built.
    let mut args = std::env::args_os();
    if args.nth(1).is_some_and(|a| a == TRAIN_CHILD) {
        return acc_train::cli::main(std::iter::once("acc-train".into()).chain(args));
    }
    acc_host::cli::main(|cli: Cli| run(cli).map(|()| 0))
}

/// burn's CPU backend allocates a fresh buffer for every tensor it makes; mimalloc reuses them
/// (the same allocator as `acc-train`, so a run trains at the same speed either way).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
