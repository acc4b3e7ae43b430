//! `acc-eval`: evaluate a policy or a classical controller on the test sequence, and compare runs.

use std::{fmt::Write as _, path::PathBuf, process::ExitCode};

use acc_core::{envelope::Envelope, scene::Scene};
use acc_eval::{
    anchors::Anchor,
    answer, compare, envelope_cost, families, figures, paired,
    scenarios::{self, Contender},
};
use acc_host::{cli::Switch, eval_files, files, policy::HostPolicy, profiles::LevelProfiles, run_dir, scenario};
use anyhow::{Result, bail};
use clap::{Parser, Subcommand, ValueEnum};

#[derive(Parser)]
#[command(
    name = "acc-eval",
    version,
    about = "Evaluate ACC policies on the easy‖medium‖difficult test sequence and compare runs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Controller {
    /// Intelligent Driver Model (tuned).
    Idm,
    /// Constant-time-headway linear controller (tuned).
    Cth,
    /// The CTH law on an exponentially filtered lead speed (tuned).
    CthFiltered,
    /// The CTH law on a linear prediction of the lead speed from filters of its readings
    /// (fitted and tuned).
    CthPredicted,
    /// The CTH law on the noise-free lead speed: an oracle no causal controller matches.
    Oracle,
}

impl From<Controller> for Anchor {
    fn from(c: Controller) -> Anchor {
        match c {
            Controller::Idm => Anchor::Idm,
            Controller::Cth => Anchor::Cth,
            Controller::CthFiltered => Anchor::FilteredCth,
            Controller::CthPredicted => Anchor::PredictedCth,
            Controller::Oracle => Anchor::Oracle,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run one policy (or a classical controller) on the test sequence: trajectory.csv, metrics.json,
    /// metrics.md and figures (PNG and SVG; with the reward during training when the model sits in a run directory).
    Run {
        /// An f32 model file (policy.accp).
        #[arg(long, required_unless_present = "controller", conflicts_with = "controller")]
        model: Option<PathBuf>,
        /// Evaluate a classical controller instead of a model.
        #[arg(long, value_enum)]
        controller: Option<Controller>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Directory of profile_easy.csv, profile_medium.csv, profile_difficult.csv for the test.
        #[arg(long)]
        profiles: Option<PathBuf>,
        /// Seed of generated test profiles (held-out evaluation: use another seed than training).
        #[arg(long, default_value_t = 0)]
        profile_seed: u64,
        /// The safety envelope after the policy (docs/SEMANTICS.md §8): off evaluates the policy
        /// alone, on as the firmware deploys it (what `firmware-sim check` compares with).
        #[arg(long, value_enum, default_value = "off")]
        envelope: Switch,
    },
    /// Tables across run directories (each holding eval/metrics.json), one column per schedule, with
    /// BCa bootstrap intervals and IQM across seeds, and the contrasts between schedules:
    /// comparison.md and combined figures.
    Compare {
        /// Run directories.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Output directory (comparison.md).
        #[arg(long)]
        out: PathBuf,
    },
    /// Every controller (IDM, CTH, CTH on a predicted lead speed, and each model given), envelope
    /// off and on, through the scenario suite (drive cycles, stop-and-go, braking to a standstill,
    /// cut-ins and cut-outs, each with and without radar noise) and in platoons: REPORT.md,
    /// scenarios.json, a figure per scenario and overview.png (docs/SEMANTICS.md §13).
    Scenarios {
        /// Model files to run beside the anchors, f32 or quantised (read from the header);
        /// repeat the flag.
        #[arg(long = "model")]
        models: Vec<PathBuf>,
        /// Only these scenarios (repeat the flag; default: the whole suite).
        #[arg(long = "scenario")]
        only: Vec<String>,
        /// Followers of each platoon behind paper-seed-0, udds and hwfet (0: no platoons).
        #[arg(long, default_value_t = 8)]
        platoon: usize,
        /// Whether to draw the figures (off: the report and its JSON only, without links to
        /// figures; for a list of controllers too long to plot on one chart).
        #[arg(long, value_enum, default_value_t = Switch::On)]
        figures: Switch,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// The safety envelope on the paper's lead family: how often its lead breaks the envelope's
    /// contract, per level and allowance, and what the envelope costs IDM, CTH, CTH on a predicted
    /// lead speed and each model given on the held-out profile seeds: ENVELOPE.md, envelope.json
    /// (docs/SEMANTICS.md §8).
    EnvelopeCost {
        /// Model files to run beside the anchors, f32 or quantised; repeat the flag.
        #[arg(long = "model")]
        models: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Every controller (the anchors and the model files given) on episodes of the lead
    /// families beyond the paper's profiles (docs/SEMANTICS.md §14): the held-out families, then
    /// the broad training families at held-out seeds (FAMILIES.md, families.json).
    Families {
        /// Model files to run beside the anchors, f32 or quantised; repeat the flag.
        #[arg(long = "model")]
        models: Vec<PathBuf>,
        /// Whether every controller runs behind the safety envelope.
        #[arg(long, value_enum, default_value_t = Switch::On)]
        envelope: Switch,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Two run families compared seed by seed (the runs with the same seed, the run directory's
    /// `-sN`: `mixed-s3` with `curriculum-s3`) on every suite of the reports given: each family of
    /// a families.json, the paper's held-out profiles behind the deployed envelope of an
    /// envelope.json, each scenario behind the envelope of a scenarios.json (PAIRED.md,
    /// paired.json).
    Paired {
        /// A report's JSON (families.json, envelope.json, scenarios.json); repeat the flag.
        #[arg(long = "report", required = true)]
        reports: Vec<PathBuf>,
        /// `BASELINE=VARIANT`: two run families (the directory above the run directories, such
        /// as `dagger-broad-64x64`); repeat the flag.
        #[arg(long = "pair", required = true, value_parser = parse_pair)]
        pairs: Vec<(String, String)>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Writes one scenario as a scene CSV: per step the lead's speed (m/s), the cut before the
    /// step's command and the reading's errors (docs/SEMANTICS.md §13); a scenario without cuts or
    /// reading noise as a profile CSV (the header `speed`, one speed per line). What the Cortex-M
    /// harness image (firmware-sim/cortex-m/run-qemu.sh), the C library's test program
    /// (firmware-sim/c-lib/run-c.sh) and `firmware-sim run --scene` run with `ACC_LEAD=FILE`.
    ScenarioLead {
        /// The scenario (a suite name: udds, hwfet, stop-and-go, brake-20-at-2, ...).
        #[arg(long, required_unless_present = "list")]
        scenario: Option<String>,
        /// The file to write.
        #[arg(long, required_unless_present = "list")]
        out: Option<PathBuf>,
        /// Prints the suite's scenario names, one per line, and writes nothing.
        #[arg(long, conflicts_with_all = ["scenario", "out"])]
        list: bool,
    },
    /// Writes one lead-family episode's lead speeds (m/s, the profile CSV format) as `families`
    /// runs it: for `firmware-sim check --profiles` on a family, or the Cortex-M harness image's
    /// `ACC_LEAD=FILE`.
    FamilyLead {
        /// The family (fast-sines, highway, long-stops, sines, drive, stop-and-go).
        #[arg(long)]
        family: String,
        /// The profile seed of the episode (the report runs 1001 to 1005).
        #[arg(long, default_value_t = 1001)]
        seed: u64,
        /// Its length in steps (the report runs 1,200; 3,600 cut in three is a test sequence
        /// for `--profiles` without the jumps of speed between segments of unrelated episodes).
        #[arg(long, default_value_t = families::EPISODE)]
        steps: usize,
        /// The file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// A platoon: FOLLOWERS copies of one controller, follower 1 behind a scenario's lead and
    /// follower i behind follower i − 1: per follower the closest gap, collisions and the
    /// amplification of speed deviations (platoon.md, platoon.png).
    Platoon {
        /// Followers.
        #[arg(long, default_value_t = 8)]
        followers: usize,
        /// The head's scenario (a suite name: paper-seed-0, udds, hwfet, brake-20-at-2, ...).
        #[arg(long, default_value = "paper-seed-0")]
        head: String,
        /// A model file (f32 or quantised) every follower runs.
        #[arg(long, required_unless_present = "controller", conflicts_with = "controller")]
        model: Option<PathBuf>,
        /// A classical controller every follower runs instead.
        #[arg(long, value_enum)]
        controller: Option<Controller>,
        /// The safety envelope behind each follower's controller.
        #[arg(long, value_enum, default_value = "on")]
        envelope: Switch,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Writes a scene CSV (a lead alone as a profile CSV: a header, one speed per line), atomically.
fn write_scene(out: &std::path::Path, scene: &Scene<'_>) -> Result<()> {
    let mut text = String::new();
    acc_core::scene::write_csv(&mut text, scene).expect("writing to a String cannot fail");
    Ok(files::write_atomic(out, text.as_bytes())?)
}

/// `BASELINE=VARIANT` of `--pair`.
fn parse_pair(text: &str) -> std::result::Result<(String, String), String> {
    match text.split_once('=') {
        Some((b, v)) if !b.is_empty() && !v.is_empty() => Ok((b.to_string(), v.to_string())),
        _ => Err(format!("`{text}`: expected BASELINE=VARIANT, two run families such as dagger-broad-64x64")),
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run { model, controller, out, profiles, profile_seed, envelope } => {
            let envelope = envelope.then(Envelope::DEFAULT);
            let profiles = LevelProfiles::from_args(profiles.as_deref(), profile_seed)?;
            let lead = profiles.test_sequence();
            let training_log = model.as_ref().and_then(|m| m.parent()).map(|d| d.join(run_dir::TRAINING_LOG));
            let (title, rollout) = match (model, controller) {
                (Some(path), _) => {
                    let policy = HostPolicy::load(&path)?;
                    (
                        format!("{} ({})", path.display(), policy.shape()),
                        policy.rollout(&lead, profiles.lengths(), envelope)?,
                    )
                }
                (None, Some(c)) => {
                    let a = Anchor::from(c);
                    (a.title().to_string(), a.rollout(&profiles, envelope)?)
                }
                (None, None) => bail!("give --model or --controller"),
            };
            let m = eval_files::write_eval(&out, &format!("{title} on profiles {}", profiles.source), &rollout)?;
            figures::write_eval_figures(&out, &title, &rollout, training_log.as_deref())?;
            figures::write_chart(&out.join(figures::Figure::Profiles.stem()), &figures::profiles_chart(&profiles))?;
            let o = &m.overall;
            println!(
                "overall: safe zone {:.2}%  collisions {}  MAE {:.3} m/s  avg reward {:.3}  -> {}",
                o.safe_zone_pct,
                o.collisions,
                o.mae,
                o.avg_reward,
                out.display()
            );
        }
        Command::Compare { runs, out } => {
            let results = runs.iter().map(|d| compare::read_run(d)).collect::<Result<Vec<_>, _>>()?;
            files::create_dir(&out)?;
            let mut md = format!("# Comparison of {} runs\n\n{}", results.len(), answer::section_md(&results));
            md.push_str(&compare::tables_md(&results));
            if let Some(t) = compare::held_out_md(&results) {
                md.push('\n');
                md.push_str(&t);
            }
            files::write_atomic(&out.join("comparison.md"), md.as_bytes())?;
            compare::write_combined_figures(&out, &results)?;
            compare::write_seed_figures(&out, &results)?;
            println!("{}", out.join("comparison.md").display());
        }
        Command::Scenarios { models, only, platoon, figures, out } => {
            let mut contenders: Vec<Contender> = scenarios::ANCHORS.into_iter().map(Contender::Anchor).collect();
            for m in &models {
                contenders.push(Contender::load(m)?);
            }
            let suite = if only.is_empty() {
                scenario::suite()
            } else {
                only.iter().map(|n| scenario::Scenario::from_name(n)).collect::<Result<_, _>>()?
            };
            let mut command = String::from("acc-eval scenarios");
            for m in &models {
                command.push_str(&format!(" --model {}", m.display()));
            }
            for n in &only {
                command.push_str(&format!(" --scenario {n}"));
            }
            if platoon != 8 {
                command.push_str(&format!(" --platoon {platoon}"));
            }
            let figures = figures == Switch::On;
            if !figures {
                command.push_str(" --figures off");
            }
            command.push_str(&format!(" --out {}", out.display()));
            let result = scenarios::evaluate(suite, &contenders, platoon)?;
            files::create_dir(&out)?;
            result.write(&out, &command, figures)?;
            let avoidable: u64 = result.rows.iter().filter(|r| r.envelope).map(|r| r.avoidable).sum();
            println!(
                "{} scenarios x {} controllers: {avoidable} avoidable collision events behind the envelope -> {}",
                result.scenarios.len(),
                result.controllers.len(),
                out.join("REPORT.md").display()
            );
        }
        Command::EnvelopeCost { models, out } => {
            // The held-out profiles are generated, their noise-free lead speed known: the oracle
            // runs beside the anchors.
            let anchors = scenarios::ANCHORS.into_iter().chain([Anchor::Oracle]);
            let mut contenders: Vec<Contender> = anchors.map(Contender::Anchor).collect();
            for m in &models {
                contenders.push(Contender::load(m)?);
            }
            // The model list is long (docs/results/scenarios/run.sh gives forty): the report names
            // the files' count, run.sh the files.
            let command =
                format!("acc-eval envelope-cost --model … ({} model files) --out {}", models.len(), out.display());
            let contract = envelope_cost::contract_rows();
            let cost = envelope_cost::cost_rows(&contenders)?;
            files::create_dir(&out)?;
            envelope_cost::write(&out, &contract, &cost, &command)?;
            println!(
                "{} controllers x {} settings -> {}",
                contenders.len(),
                envelope_cost::settings().len(),
                out.join("ENVELOPE.md").display()
            );
        }
        Command::Families { models, envelope, out } => {
            // The families know their noise-free lead speed: the oracle runs beside the anchors.
            let anchors = scenarios::ANCHORS.into_iter().chain([Anchor::Oracle]);
            let mut contenders: Vec<Contender> = anchors.map(Contender::Anchor).collect();
            for m in &models {
                contenders.push(Contender::load(m)?);
            }
            let on = envelope == Switch::On;
            let command = format!(
                "acc-eval families --model … ({} model files) --envelope {} --out {}",
                models.len(),
                if on { "on" } else { "off" },
                out.display()
            );
            let rows = families::rows(&contenders, on.then_some(Envelope::DEFAULT))?;
            files::create_dir(&out)?;
            families::write(&out, &rows, on, &command)?;
            println!(
                "{} controllers x {} families -> {}",
                contenders.len(),
                families::all().len(),
                out.join("FAMILIES.md").display()
            );
        }
        Command::Paired { reports, pairs, out } => {
            let mut scores = Vec::new();
            for r in &reports {
                scores.extend(paired::scores(r)?);
            }
            let mut comparisons = Vec::new();
            for (baseline, variant) in &pairs {
                let c = paired::compare(&scores, baseline, variant);
                if c.is_empty() {
                    bail!("--pair {baseline}={variant}: no run of the two families shares a seed in the reports given");
                }
                comparisons.extend(c);
            }
            let mut command = String::from("acc-eval paired");
            for r in &reports {
                let _ = write!(command, " --report {}", r.display());
            }
            for (b, v) in &pairs {
                let _ = write!(command, " --pair {b}={v}");
            }
            let _ = write!(command, " --out {}", out.display());
            files::create_dir(&out)?;
            paired::write(&out, &comparisons, &command)?;
            println!("{} comparisons -> {}", comparisons.len(), out.join("PAIRED.md").display());
        }
        Command::ScenarioLead { list: true, .. } => {
            scenario::suite().iter().for_each(|s| println!("{}", s.name));
        }
        Command::ScenarioLead { scenario, out, .. } => {
            let (Some(scenario), Some(out)) = (scenario, out) else {
                bail!("--scenario and --out are required (or --list)");
            };
            let s = scenario::Scenario::from_name(&scenario)?;
            let errors = s.reading_errors();
            write_scene(&out, &s.scene(&errors))?;
            println!(
                "{}: {} lead speeds, {} cut(s), {} -> {}",
                s.name,
                s.lead.len(),
                s.cuts.len(),
                if errors.is_empty() { "exact readings" } else { "reading errors on every step" },
                out.display()
            );
        }
        Command::FamilyLead { family, seed, steps, out } => {
            if steps == 0 {
                bail!("--steps must be at least 1");
            }
            let Some(lead) = families::lead(&family, seed, steps) else {
                bail!("unknown family {family:?}; the families are {}", families::names().join(", "));
            };
            write_scene(&out, &Scene::lead(&lead))?;
            println!("{family} at profile seed {seed}: {} lead speeds -> {}", lead.len(), out.display());
        }
        Command::Platoon { followers, head, model, controller, envelope, out } => {
            if followers == 0 {
                bail!("--followers must be at least 1");
            }
            let head = scenario::Scenario::from_name(&head)?;
            let contender = match (model, controller) {
                (Some(m), _) => Contender::load(&m)?,
                (None, Some(c)) if Anchor::from(c) == Anchor::Oracle => {
                    bail!(
                        "--controller oracle needs the noise-free lead speed, which a platoon's followers do not have"
                    )
                }
                (None, Some(c)) => Contender::Anchor(Anchor::from(c)),
                (None, None) => bail!("give --model or --controller"),
            };
            let p = scenarios::platoon(&head, followers, &contender, envelope.then(Envelope::DEFAULT))?;
            files::create_dir(&out)?;
            let label = contender.label();
            let table = scenarios::platoon_table(&p);
            let md = format!(
                "# Platoon of {followers} × {label} behind {} (envelope {})\n\n{}\n\n{table}",
                head.name,
                if envelope == Switch::On { "on" } else { "off" },
                head.description
            );
            files::write_atomic(&out.join("platoon.md"), md.as_bytes())?;
            figures::write_png(&out.join("platoon"), &scenarios::platoon_charts(&head, &label, &p), (1200, 380))?;
            print!("{table}");
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    acc_host::cli::main(|cli: Cli| run(cli).map(|()| 0))
}
