//! `acc-train`: train SAC policies for adaptive cruise control, export and import weights,
//! measure training speed, and run the whole paper protocol.

use std::{io::IsTerminal, path::PathBuf, process::ExitCode, time::Instant};

use acc_train::{
    config::TrainConfig,
    reproduce,
    sac::{Gemm, SacConfig},
    train::{self, Mode, Progress},
};
use anyhow::{Context, Result, bail};
use burn::tensor::{Device, Tensor, TensorData};
use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "acc-train",
    version,
    about = "Train Soft Actor-Critic ACC policies under curriculum, anti-curriculum and baseline schedules"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train one policy into a run directory (policy.accp, config.toml, training_log.csv, checkpoints/).
    Train(Box<TrainArgs>),
    /// Write a run's actor as JSON (`{"layers": [{"weight": [[out][in]], "bias", "activation"}], "action_scale"}`).
    Export {
        /// The run directory (or give --model).
        #[arg(long, required_unless_present = "model")]
        run: Option<PathBuf>,
        /// A model file instead of a run directory.
        #[arg(long, conflicts_with = "run")]
        model: Option<PathBuf>,
        /// Output format (only `json`).
        #[arg(long, default_value = "json", value_parser = ["json"])]
        format: String,
        /// Output file (default: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Turn a weights JSON file (e.g. an actor trained with PyTorch) into a model file.
    Import {
        /// The JSON file.
        #[arg(long)]
        json: PathBuf,
        /// The model file to write.
        #[arg(long)]
        out: PathBuf,
        /// Schedule recorded in the model's metadata.
        #[arg(long, default_value = "imported")]
        schedule: String,
    },
    /// The whole protocol: profiles, every (schedule, seed) run in parallel, evaluation, classical
    /// controllers, quantisation, the firmware check, and DIR/REPORT.md.
    Reproduce {
        /// Output directory.
        #[arg(long, default_value = "runs/paper")]
        out: PathBuf,
        /// Training seeds: `N` or `A..B` (B exclusive).
        #[arg(long, default_value = "0")]
        seeds: String,
        /// Run only the jobs whose index is I modulo N (0 <= I < N), for job arrays.
        #[arg(long, default_value = "0/1", value_parser = acc_train::reproduce::parse_shard)]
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
        /// The profile seed of every run and of the test.
        #[arg(long, default_value_t = 0)]
        profile_seed: u64,
        /// Extra arguments for every `acc-train train` (after `--`), e.g. `-- --actor-hidden 64,64`;
        /// checked before anything trains (the actor must be a shape evaluation can load).
        #[arg(last = true)]
        train_args: Vec<String>,
    },
    /// Measure training throughput (environment step + one SAC update) at several network sizes.
    Bench {
        /// Timed steps per size (after a warm-up of the same length).
        #[arg(long, default_value_t = 300)]
        steps: u64,
        /// Hidden widths to measure (actor and critics alike).
        #[arg(long, value_delimiter = ',', default_value = "256,64")]
        sizes: Vec<usize>,
    },
}

#[derive(Args)]
struct TrainArgs {
    /// curriculum | anti | baseline | mixed | a phase list such as easy:0.2,medium:0.3,difficult:0.5
    #[arg(long)]
    schedule: Option<String>,
    /// Seed of the run (weights, exploration, minibatches, chunk draws).
    #[arg(long)]
    seed: Option<u64>,
    /// Environment steps [default: 100000].
    #[arg(long)]
    steps: Option<u64>,
    /// The run directory.
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// A TOML configuration file; command-line options override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// A directory of profile_easy.csv, profile_medium.csv, profile_difficult.csv.
    #[arg(long)]
    profiles: Option<PathBuf>,
    /// Seed of the generated profiles [default: 0].
    #[arg(long)]
    profile_seed: Option<u64>,
    /// Steps between checkpoints [default: 10000].
    #[arg(long)]
    checkpoint_every: Option<u64>,
    /// Continue the run in --out (or the directory given here) from its last checkpoint.
    #[arg(long, num_args = 0..=1, value_name = "DIR", conflicts_with = "force")]
    resume: Option<Option<PathBuf>>,
    /// Remove an existing run in --out and start over.
    #[arg(long)]
    force: bool,
    /// Actor hidden widths, e.g. 256,256.
    #[arg(long, value_delimiter = ',')]
    actor_hidden: Option<Vec<usize>>,
    /// Critic hidden widths, e.g. 256,256.
    #[arg(long, value_delimiter = ',')]
    critic_hidden: Option<Vec<usize>>,
    /// Adam learning rate [default: 3e-4].
    #[arg(long)]
    learning_rate: Option<f64>,
    /// Minibatch size [default: 256].
    #[arg(long)]
    batch_size: Option<usize>,
    /// Replay capacity [default: 200000].
    #[arg(long)]
    buffer_size: Option<usize>,
    /// Polyak coefficient [default: 0.005].
    #[arg(long)]
    tau: Option<f32>,
    /// Discount [default: 0.99].
    #[arg(long)]
    gamma: Option<f32>,
    /// Random steps before learning [default: 100].
    #[arg(long)]
    learning_starts: Option<u64>,
    /// Gradient steps per environment step [default: 1].
    #[arg(long)]
    gradient_steps: Option<usize>,
    /// Entropy target [default: -1].
    #[arg(long, allow_hyphen_values = true)]
    target_entropy: Option<f32>,
    /// Initial log of the entropy coefficient [default: 0].
    #[arg(long, allow_hyphen_values = true)]
    init_log_ent_coef: Option<f32>,
    /// Lower clamp of the actor's log-std [default: -20].
    #[arg(long, allow_hyphen_values = true)]
    log_std_min: Option<f32>,
    /// Upper clamp of the actor's log-std [default: 2].
    #[arg(long, allow_hyphen_values = true)]
    log_std_max: Option<f32>,
    /// Output scale of the action, m/s² [default: 2].
    #[arg(long)]
    action_scale: Option<f32>,
    /// Adam epsilon [default: 1e-8].
    #[arg(long)]
    adam_epsilon: Option<f32>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

impl TrainArgs {
    fn resolve(&self) -> Result<TrainConfig> {
        let mut c = match &self.config {
            Some(p) => TrainConfig::from_toml_file(p)?,
            None => TrainConfig::default(),
        };
        macro_rules! set {
            ($($field:ident).+ = $v:expr) => { if let Some(v) = $v { c.$($field).+ = v; } };
        }
        set!(schedule = self.schedule.clone());
        set!(seed = self.seed);
        set!(steps = self.steps);
        set!(profile_seed = self.profile_seed);
        set!(checkpoint_every = self.checkpoint_every);
        set!(sac.learning_rate = self.learning_rate);
        set!(sac.batch_size = self.batch_size);
        set!(sac.buffer_size = self.buffer_size);
        set!(sac.tau = self.tau);
        set!(sac.gamma = self.gamma);
        set!(sac.learning_starts = self.learning_starts);
        set!(sac.gradient_steps = self.gradient_steps);
        set!(sac.target_entropy = self.target_entropy);
        set!(sac.init_log_ent_coef = self.init_log_ent_coef);
        set!(sac.log_std_min = self.log_std_min);
        set!(sac.log_std_max = self.log_std_max);
        set!(sac.action_scale = self.action_scale);
        set!(sac.adam_epsilon = self.adam_epsilon);
        let pair = |flag: &str, h: &[usize]| match h {
            [a, b] => Ok((*a, *b)),
            _ => Err(anyhow::anyhow!("{flag} takes two widths, e.g. 256,256")),
        };
        if let Some(h) = &self.actor_hidden {
            (c.sac.actor_hidden1, c.sac.actor_hidden2) = pair("--actor-hidden", h)?;
        }
        if let Some(h) = &self.critic_hidden {
            (c.sac.critic_hidden1, c.sac.critic_hidden2) = pair("--critic-hidden", h)?;
        }
        if let Some(p) = &self.profiles {
            if !p.is_dir() {
                bail!("profile directory {} does not exist", p.display());
            }
            c.profiles_dir = Some(p.display().to_string());
        }
        c.validate()?;
        Ok(c)
    }
}

/// The training device, chosen once: burn's pure-Rust CPU backend with autodiff.
fn device() -> Device {
    Device::flex().autodiff()
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Train(args) => {
            let (dir, mode) = match (&args.resume, &args.out) {
                (Some(Some(d)), _) => (d.clone(), Mode::Resume),
                (Some(None), Some(d)) => (d.clone(), Mode::Resume),
                (Some(None), None) => {
                    bail!("--resume needs a run directory (--resume DIR or --out DIR)")
                }
                (None, Some(d)) => (d.clone(), if args.force { Mode::Force } else { Mode::New }),
                (None, None) => bail!("--out is required"),
            };
            let cfg = if mode == Mode::Resume { TrainConfig::default() } else { args.resolve()? };
            let quiet = args.quiet || !std::io::stderr().is_terminal();
            let mut progress = Progress::new(cfg.steps, quiet);
            let start = Instant::now();
            let out = train::train(&dir, &cfg, mode, &device(), &mut progress)?;
            progress.bar.finish_and_clear();
            let steps = out.log.last().map_or(0, |r| r.step) - out.resumed_from;
            eprintln!(
                "trained {steps} steps in {:.1} s ({:.0} steps/s); wrote {}",
                start.elapsed().as_secs_f64(),
                steps as f64 / start.elapsed().as_secs_f64(),
                dir.join(train::files_of::POLICY).display()
            );
        }
        Command::Export { run, model, format: _, out } => {
            let path =
                model.unwrap_or_else(|| run.expect("clap requires --run or --model").join(train::files_of::POLICY));
            let bytes = acc_eval::files::read(&path)?;
            let (weights, _) =
                acc_core::policy::Weights::from_model_bytes(&bytes).with_context(|| format!("{}", path.display()))?;
            let json = serde_json::to_string_pretty(&weights)?;
            match out {
                Some(o) => acc_eval::files::write_atomic(&o, json.as_bytes())?,
                None => println!("{json}"),
            }
        }
        Command::Import { json, out, schedule } => {
            let meta = acc_core::model::Metadata { schedule: &schedule, ..Default::default() };
            let bytes = acc_train::export::import_json(&json, &meta)?;
            acc_eval::files::write_atomic(&out, &bytes)?;
            eprintln!("wrote {}", out.display());
        }
        Command::Bench { steps, sizes } => bench(steps, &sizes)?,
        Command::Reproduce { out, seeds, shard, schedules, steps, jobs, profile_seed, train_args } => {
            for s in &schedules {
                s.parse::<acc_train::schedule::Schedule>()?;
            }
            check_reproducible(&train_args)?;
            let seeds = reproduce::parse_seeds(&seeds).map_err(anyhow::Error::msg)?;
            let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let exe = std::env::current_exe().context("locating acc-train")?;
            let plan = reproduce::Plan { out, schedules, seeds, shard, steps, jobs, profile_seed, train_args, exe };
            let t0 = Instant::now();
            let mut say = |m: &str| eprintln!("[{:>6.0} s] {m}", t0.elapsed().as_secs_f64());
            acc_eval::files::create_dir(&plan.out)?;
            let profiles = acc_eval::profiles::LevelProfiles::generate(profile_seed);
            profiles.write_dir(&plan.out.join("profiles"))?;
            say(&format!("{} job(s) in this shard, {} at a time", plan.my_jobs().len(), jobs));
            reproduce::train_all(&plan, &mut say)?;
            let mine = if shard.1 > 1 { plan.my_jobs() } else { plan.all_jobs() };
            let (mut runs, mut fixed) = (Vec::new(), Vec::new());
            for job in &mine {
                say(&format!("evaluating {}", job.dir.display()));
                let (r, f) = reproduce::evaluate_run(&job.dir, &profiles)?;
                runs.push(r);
                fixed.push(f);
            }
            if shard.1 > 1 {
                say("shard done: run the same command without --shard to gather every run into REPORT.md");
            } else {
                let controllers = reproduce::evaluate_controllers(&plan.out, &profiles)?;
                let report = reproduce::write_report(&plan, &profiles, &runs, &controllers, &fixed)?;
                say(&format!("wrote {}", report.display()));
            }
        }
    }
    Ok(())
}

/// Reads `reproduce`'s extra training arguments as `acc-train train` will, before anything is
/// trained: a bad flag, a bad value, or an actor that evaluation cannot load (hours of training
/// lost at the first evaluation) is reported now.
fn check_reproducible(train_args: &[String]) -> Result<()> {
    let argv =
        ["acc-train", "train", "--out", "unused"].into_iter().map(String::from).chain(train_args.iter().cloned());
    let Command::Train(args) = Cli::try_parse_from(argv).context("the arguments after --")?.command else {
        unreachable!("parsed as the train subcommand")
    };
    let sac = args.resolve().context("the arguments after --")?.sac;
    let actor = (sac.actor_hidden1, sac.actor_hidden2);
    if !acc_eval::policy::SUPPORTED.contains(&actor) {
        bail!(
            "an actor 3→{}→{}→1 would train but could not be evaluated (supported: {})",
            actor.0,
            actor.1,
            acc_eval::policy::supported_list()
        );
    }
    Ok(())
}

/// Steps/s of the training loop at each hidden width, single thread, in this process, beside its
/// reference measured in the same run: the time of the update's matrix products alone
/// ([`SacConfig::update_gemms`]) on the same backend, which no update on that backend can beat.
fn bench(steps: u64, sizes: &[usize]) -> Result<()> {
    println!("training throughput (env step + one SAC update, batch 256), burn flex CPU, 1 thread");
    println!("reference, timed in this run: the update's matrix products alone on the same backend (ceiling/s)");
    println!(
        "{:>8} {:>7} {:>9} {:>9} {:>10} {:>9} {:>8} {:>10} {:>8}",
        "hidden", "steps", "steps/s", "ms/step", "GEMM MACs", "GEMM ms", "GMAC/s", "ceiling/s", "reached"
    );
    for &h in sizes {
        let dir = tempdir()?;
        let mut cfg = TrainConfig { steps: 2 * steps + 100, checkpoint_every: u64::MAX / 2, ..TrainConfig::default() };
        cfg.sac =
            SacConfig::new().with_actor_hidden1(h).with_actor_hidden2(h).with_critic_hidden1(h).with_critic_hidden2(h);
        struct Timer {
            warm: u64,
            started: Option<Instant>,
        }
        impl train::Observer for Timer {
            fn on_step(&mut self, step: u64) {
                if step == self.warm {
                    self.started = Some(Instant::now());
                }
            }
        }
        let mut t = Timer { warm: steps + 100, started: None };
        train::train(&dir, &cfg, Mode::Force, &device(), &mut t)?;
        let secs = t.started.map(|s| s.elapsed().as_secs_f64()).unwrap_or(f64::NAN);
        let _ = std::fs::remove_dir_all(&dir);
        let gemms = cfg.sac.update_gemms();
        let macs: u64 = gemms.iter().map(Gemm::macs).sum();
        let gemm_secs = time_gemms(&gemms, steps.clamp(1, 200));
        println!(
            "{:>8} {:>7} {:>9.1} {:>9.2} {:>9.1}M {:>9.2} {:>8.1} {:>10.1} {:>7.0}%",
            format!("{h}x{h}"),
            steps,
            steps as f64 / secs,
            1e3 * secs / steps as f64,
            macs as f64 / 1e6,
            1e3 * gemm_secs,
            macs as f64 / gemm_secs / 1e9,
            1.0 / gemm_secs,
            100.0 * gemm_secs / (secs / steps as f64),
        );
    }
    Ok(())
}

/// Seconds per pass over `gemms` on burn's flex backend (no autodiff), averaged over `reps` passes
/// after one warm-up pass.
fn time_gemms(gemms: &[Gemm], reps: u64) -> f64 {
    let device = Device::flex();
    let operand = |rows: usize, cols: usize| {
        let values = (0..rows * cols).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5).collect::<Vec<_>>();
        Tensor::<2>::from_data(TensorData::new(values, [rows, cols]), &device)
    };
    let operands: Vec<_> = gemms.iter().map(|g| (operand(g.m, g.k), operand(g.k, g.n))).collect();
    let pass = || {
        for (a, b) in &operands {
            std::hint::black_box(a.clone().matmul(b.clone()));
        }
    };
    pass();
    let start = Instant::now();
    for _ in 0..reps {
        pass();
    }
    start.elapsed().as_secs_f64() / reps as f64
}

fn tempdir() -> Result<PathBuf> {
    let d = std::env::temp_dir().join(format!("acc-train-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    Ok(d)
}

fn main() -> ExitCode {
    acc_eval::cli::main(|cli: Cli| run(cli).map(|()| 0))
}

/// burn's CPU backend allocates a fresh buffer for every tensor it makes; mimalloc reuses them
/// without the page faults of glibc's large-block `mmap`s (≈ 6 % more steps/s at 256×256).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
