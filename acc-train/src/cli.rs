//! The `acc-train` command line: `train`, `export`, `import`, `bench`. It lives in the library
//! so that the protocol (`acc-reproduce`) parses and runs `train` exactly as `acc-train` does.
//!
//! Every setting of [`TrainConfig`] is a flag of `train`, derived from the config type (see
//! [`crate::config`]): `--help` lists each with its doc line and default.

use std::{
    ffi::OsString,
    io::IsTerminal,
    path::{Path, PathBuf},
    process::ExitCode,
    time::Instant,
};

use acc_host::{files, run_dir::RunDir};
use clap::{Args, Parser, Subcommand};

use crate::{
    Error, Result, bench,
    config::{Engine, TrainConfig},
    export,
    preset::Preset,
    progress::Progress,
    run::Mode,
    train,
};

/// `acc-train`.
#[derive(Debug, Parser)]
#[command(
    name = "acc-train",
    version,
    about = "Train ACC policies by Soft Actor-Critic (on the burn, fused or portable engine), DAgger imitation or a search for the best linear law, under curriculum, anti-curriculum, baseline and other schedules"
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Train one policy into a run directory (policy.accp, config.toml, training_log.csv, checkpoints/).
    #[command(allow_negative_numbers = true)]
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
    /// Measure training throughput (environment step + one SAC update) over a run at several
    /// network sizes, in windows, beside the update's matrix products timed alone.
    Bench {
        /// Environment steps of each run (one run per size, from a fresh agent).
        #[arg(long, default_value_t = 20_000)]
        steps: u64,
        /// Steps per timing window.
        #[arg(long, default_value_t = 2_000)]
        window: u64,
        /// Hidden widths to measure (actor and critics alike).
        #[arg(long, value_delimiter = ',', default_value = "256,64")]
        sizes: Vec<usize>,
        /// Engines to time, each at every size: `fused`, `burn` or both (`fused,burn`).
        #[arg(long, value_delimiter = ',', default_value = "fused", value_parser = |s: &str| s.parse::<Engine>().map_err(|e| e.to_string()))]
        engine: Vec<Engine>,
    },
}

/// The settings flags of `train`, one per [`TrainConfig`] setting (derived from the type).
#[derive(Debug, Clone, Default)]
pub struct SettingFlags(clap::ArgMatches);

impl clap::FromArgMatches for SettingFlags {
    fn from_arg_matches(m: &clap::ArgMatches) -> std::result::Result<Self, clap::Error> {
        Ok(SettingFlags(m.clone()))
    }

    fn update_from_arg_matches(&mut self, m: &clap::ArgMatches) -> std::result::Result<(), clap::Error> {
        self.0 = m.clone();
        Ok(())
    }
}

impl Args for SettingFlags {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        // A setting given twice takes its last value, so a script can override a list of flags.
        TrainConfig::flags(cmd.next_help_heading("Settings (override --config; the last of a repeated flag wins)"))
            .args_override_self(true)
    }

    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

/// `acc-train train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The run directory.
    #[arg(long, required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Start from a named configuration instead of the defaults: `paper` (the defaults) or
    /// `deploy` (the deployable DAgger controller, 64×64; acc-train/presets/NAME.toml). A
    /// --config file and the settings flags override it.
    #[arg(long, value_name = "NAME", value_parser = |s: &str| s.parse::<Preset>().map_err(|e| e.to_string()))]
    pub preset: Option<Preset>,
    /// A TOML configuration file over the preset (or the defaults); the settings flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue the run in --out (or the directory given here) from its last checkpoint.
    #[arg(long, num_args = 0..=1, value_name = "DIR", conflicts_with = "force")]
    pub resume: Option<Option<PathBuf>>,
    /// Remove an existing run in --out and start over.
    #[arg(long)]
    pub force: bool,
    /// Both actor hidden widths at once, e.g. 256,256 (sets actor_hidden1 and actor_hidden2).
    #[arg(long, value_delimiter = ',')]
    pub actor_hidden: Option<Vec<usize>>,
    /// Both critic hidden widths at once, e.g. 256,256 (sets critic_hidden1 and critic_hidden2).
    #[arg(long, value_delimiter = ',')]
    pub critic_hidden: Option<Vec<usize>>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print a plain `progress STEP/TOTAL` line to stderr every N steps (for a program that
    /// watches the run; `acc-reproduce` does).
    #[arg(long, value_name = "N")]
    pub progress_lines: Option<u64>,
    /// The settings.
    #[command(flatten)]
    pub settings: SettingFlags,
}

impl TrainArgs {
    /// The configuration these arguments give: the preset's (or the defaults), the `--config`
    /// file over it, the settings flags over both; validated.
    pub fn resolve(&self) -> Result<TrainConfig> {
        let base = self.preset.map_or_else(TrainConfig::default, Preset::config);
        let mut c = match &self.config {
            Some(p) => TrainConfig::from_toml_file_over(p, &base)?,
            None => base,
        };
        c.apply_flags(&self.settings.0);
        let pair = |flag: &str, h: &[usize]| match h {
            [a, b] => Ok((*a, *b)),
            _ => Err(Error::Usage(format!("{flag} takes two widths, e.g. 256,256"))),
        };
        if let Some(h) = &self.actor_hidden {
            (c.network.actor_hidden1, c.network.actor_hidden2) = pair("--actor-hidden", h)?;
        }
        if let Some(h) = &self.critic_hidden {
            (c.network.critic_hidden1, c.network.critic_hidden2) = pair("--critic-hidden", h)?;
        }
        if let Some(p) = &c.profiles_dir
            && !Path::new(p).is_dir()
        {
            return Err(Error::Usage(format!("profile directory {p} does not exist")));
        }
        c.validate()?;
        Ok(c)
    }
}

/// The configuration that `acc-train train ARGS` would run, for a caller that passes `ARGS` on
/// (the protocol checks its extra training arguments with it before anything trains).
pub fn resolve_train_args(args: &[String]) -> Result<TrainConfig> {
    let argv = ["acc-train", "train", "--out", "unused"].into_iter().map(String::from).chain(args.iter().cloned());
    let cli = Cli::try_parse_from(argv).map_err(|e| Error::Usage(e.to_string()))?;
    let Command::Train(args) = cli.command else { unreachable!("parsed as the train subcommand") };
    args.resolve()
}

/// The `acc-train` program on the command line `args` (its first item the program name): parses
/// it, runs it, and maps the outcome to the exit status of every binary
/// here ([`acc_host::cli::main`]: 0 done, 2 bad input or a failed run). Both programs that train
/// call it, `acc-train` and the protocol's training children, so they train the same way.
pub fn main<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    acc_host::cli::main_from(args, |cli: Cli| run(cli).map(|()| 0))
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Train(args) => {
            let (dir, mode) = match (&args.resume, &args.out) {
                (Some(Some(d)), _) | (Some(None), Some(d)) => (d.clone(), Mode::Resume),
                (Some(None), None) => {
                    return Err(Error::Usage("--resume needs a run directory (--resume DIR or --out DIR)".into()));
                }
                (None, Some(d)) => (d.clone(), if args.force { Mode::Force } else { Mode::New }),
                (None, None) => return Err(Error::Usage("--out is required".into())),
            };
            // On resume the run's own config.toml rules (train reads it); the bar needs its steps.
            let cfg = if mode == Mode::Resume {
                TrainConfig::from_run_toml_file(&RunDir::new(&dir).config()).unwrap_or_default()
            } else {
                args.resolve()?
            };
            let quiet = args.quiet || !std::io::stderr().is_terminal();
            let mut progress = Progress::new(cfg.steps, quiet);
            if let Some(n) = args.progress_lines {
                progress = progress.with_lines(n);
            }
            let start = Instant::now();
            let out = train::train(&dir, &cfg, mode, &mut progress)?;
            progress.bar.finish_and_clear();
            let steps = out.log.last().map_or(0, |r| r.step) - out.resumed_from;
            eprintln!(
                "trained {steps} steps in {:.1} s ({:.0} steps/s); wrote {}",
                start.elapsed().as_secs_f64(),
                steps as f64 / start.elapsed().as_secs_f64(),
                RunDir::new(&dir).policy().display()
            );
        }
        Command::Export { run, model, format: _, out } => {
            let path = model.unwrap_or_else(|| RunDir::new(run.expect("clap requires --run or --model")).policy());
            let bytes = files::read(&path)?;
            let (weights, _) = acc_core::policy::Weights::from_model_bytes(&bytes)
                .map_err(|error| acc_host::Error::Model { path: path.clone(), error })?;
            let json = serde_json::to_string_pretty(&weights).expect("weights always serialise");
            match out {
                Some(o) => files::write_atomic(&o, json.as_bytes())?,
                None => println!("{json}"),
            }
        }
        Command::Import { json, out, schedule } => {
            let meta = acc_core::model::Metadata { schedule: &schedule, ..Default::default() };
            let bytes = export::import_json(&json, &meta)?;
            files::write_atomic(&out, &bytes)?;
            eprintln!("wrote {}", out.display());
        }
        Command::Bench { steps, window, sizes, engine } => {
            bench::run(&bench::BenchConfig { steps, window, sizes, engines: engine })?
        }
    }
    Ok(())
}
