//! `firmware-sim`: quantise a float policy, run it in the deterministic integer loop, check it
//! against the float evaluation, export it as a C header.

use std::{path::PathBuf, process::ExitCode};

use acc_core::{envelope::Envelope, model};
use acc_host::{cli::Switch, eval_files, files, policy::HostPolicy, profiles::LevelProfiles};
use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use firmware_sim::{
    FirstLayerWeights, Options, QPolicy, Rounding,
    check::{self, Tolerances},
    policy, run_firmware, run_scene,
};

#[derive(Parser)]
#[command(
    name = "firmware-sim",
    version,
    about = "Integer-only ACC policy: quantise, run, check against float, export C"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone)]
struct ProfileArgs {
    /// Directory of profile_easy.csv, profile_medium.csv, profile_difficult.csv.
    #[arg(long)]
    profiles: Option<PathBuf>,
    /// Seed of generated profiles [default: the model's training profile seed].
    #[arg(long)]
    profile_seed: Option<u64>,
}

impl ProfileArgs {
    fn load(&self, model_profile_seed: u64) -> Result<LevelProfiles> {
        Ok(LevelProfiles::from_args(self.profiles.as_deref(), self.profile_seed.unwrap_or(model_profile_seed))?)
    }
}

#[derive(Args, Clone)]
struct EnvelopeArgs {
    /// The safety envelope after the policy (docs/SEMANTICS.md §8): on, the deployed default, or
    /// off, the policy alone. The float side of `check` uses the same setting.
    #[arg(long, value_enum, default_value = "on")]
    envelope: Switch,
}

impl EnvelopeArgs {
    fn get(&self) -> Option<Envelope> {
        self.envelope.then(Envelope::DEFAULT)
    }
}

#[derive(Subcommand)]
enum Command {
    /// Post-training quantisation of an f32 model file (calibrated on closed-loop rollouts of the
    /// float policy over the test sequence and every training chunk of the profiles, and, for a
    /// run trained on the broad lead families, over ten episodes of each).
    Quantize {
        /// The f32 model file.
        #[arg(long)]
        model: PathBuf,
        /// The quantised model file to write.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        profiles: ProfileArgs,
        /// The first layer's weights: int16 (the `Q8Wide` format), or int8 (the `Q8` format:
        /// IN·H1 bytes less flash in the images, coarser; check it with `check`).
        #[arg(long, value_enum, default_value = "int16")]
        first_layer: FirstLayerWeights,
        /// How each row's weights are rounded: to the nearest integer each, or one input at a
        /// time with each error carried onto the inputs not yet rounded (error feedback, GPTQ,
        /// on the calibration data's covariance; docs/SEMANTICS.md, "Quantised policy").
        #[arg(long, value_enum, default_value = "nearest")]
        rounding: Rounding,
    },
    /// Run the quantised controller in closed loop on the test sequence or through a scene:
    /// trajectory.csv, metrics.json, metrics.md, trace hash.
    Run {
        /// The quantised model file.
        #[arg(long)]
        model: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        profiles: ProfileArgs,
        /// A scene CSV to run through instead of the test sequence (`acc-eval scenario-lead`: a
        /// scenario's lead, cuts and reading errors; one segment): the trace hash a target image
        /// built with `ACC_LEAD=FILE` must print.
        #[arg(long, conflicts_with_all = ["profiles", "profile_seed"])]
        scene: Option<PathBuf>,
        #[command(flatten)]
        envelope: EnvelopeArgs,
    },
    /// Float vs fixed point, per segment; exit status 1 when a difference exceeds a tolerance.
    Check {
        /// The f32 model file.
        #[arg(long)]
        float: PathBuf,
        /// Its quantised twin.
        #[arg(long)]
        quant: PathBuf,
        #[command(flatten)]
        profiles: ProfileArgs,
        /// Largest allowed safe-zone difference (percentage points), any segment.
        #[arg(long, default_value_t = Tolerances::default().safe_zone_pct)]
        safe_zone_tol: f64,
        /// Largest allowed MAE difference (m/s), any segment.
        #[arg(long, default_value_t = Tolerances::default().mae)]
        mae_tol: f64,
        /// Largest allowed per-step action difference on the float trajectory's observations (m/s²).
        #[arg(long, default_value_t = Tolerances::default().action)]
        action_tol: f64,
        /// Accept collisions that the float policy does not have.
        #[arg(long)]
        allow_new_collisions: bool,
        #[command(flatten)]
        envelope: EnvelopeArgs,
    },
    /// A seeded sensor-fault campaign through the controller's guard: NaN, ±inf, spikes, stuck
    /// values, dropouts, negative readings in random channels, steps and durations.
    Faults {
        /// The quantised model file.
        #[arg(long)]
        model: PathBuf,
        /// Faulted episodes (each the whole test sequence).
        #[arg(long, default_value_t = 1000)]
        episodes: usize,
        /// Seed of the campaign.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[command(flatten)]
        profiles: ProfileArgs,
        #[command(flatten)]
        envelope: EnvelopeArgs,
    },
    /// Print a C header with the quantised weights, scales and shapes.
    ExportC {
        /// The quantised model file.
        #[arg(long)]
        model: PathBuf,
        /// Include guard name.
        #[arg(long, default_value = "ACC_POLICY_H")]
        guard: String,
    },
}

fn read_header_seed(path: &std::path::Path) -> Result<(Vec<u8>, u64)> {
    let bytes = files::read(path)?;
    let seed = model::read_header(&bytes).with_context(|| path.display().to_string())?.metadata.profile_seed;
    Ok((bytes, seed))
}

fn run(cli: Cli) -> Result<u8> {
    match cli.command {
        Command::Quantize { model, out, profiles, first_layer, rounding } => {
            let bytes = files::read(&model)?;
            let (float, header) = HostPolicy::decode_with_header(&model, &bytes)?;
            let profiles = profiles.load(header.metadata.profile_seed)?;
            let meta = header.metadata;
            let (q, n) = policy::quantize_policy_with(&float, &profiles, &meta, Options { first_layer, rounding })?;
            files::write_atomic(&out, &q)?;
            let families = if policy::trained_on_families(meta.config) { " and the broad lead families" } else { "" };
            eprintln!(
                "calibrated on {n} observations (profiles {}{families}); wrote {} ({} bytes)",
                profiles.source,
                out.display(),
                q.len()
            );
        }
        Command::Run { model, out, profiles, scene, envelope } => {
            let (bytes, seed) = read_header_seed(&model)?;
            let q = QPolicy::decode(&model, &bytes)?;
            let (fw, source) = match scene {
                Some(path) => {
                    let scene = acc_host::scenario::read_scene(&path)?;
                    (run_scene(&q, scene.scene(), envelope.get())?, format!("the scene {}", path.display()))
                }
                None => {
                    let profiles = profiles.load(seed)?;
                    (run_firmware(&q, &profiles, envelope.get())?, format!("profiles {}", profiles.source))
                }
            };
            eval_files::write_eval(
                &out,
                &format!("{} (integer firmware loop) on {source}", model.display()),
                &fw.rollout,
            )?;
            let o = fw.summary.metrics.overall().finish();
            println!("trace hash (FNV-1a 64): {:016x}", fw.summary.hash.0);
            println!(
                "steps {}  safe zone {:.2}%  collisions {}  avg reward {:.4}  sensor faults: held {} saturated {} safe actions {}  envelope: {}",
                fw.summary.steps,
                o.safe_zone_pct,
                o.collisions,
                o.avg_reward,
                fw.summary.faults.held,
                fw.summary.faults.saturated,
                fw.summary.faults.safe_actions,
                match envelope.get() {
                    Some(_) => format!("on, lowered {} commands", fw.summary.faults.envelope_steps),
                    None => "off".into(),
                }
            );
        }
        Command::Check {
            float,
            quant,
            profiles,
            safe_zone_tol,
            mae_tol,
            action_tol,
            allow_new_collisions,
            envelope,
        } => {
            let (fbytes, seed) = read_header_seed(&float)?;
            let f = HostPolicy::decode(&float, &fbytes)?;
            let q = QPolicy::load(&quant)?;
            let profiles = profiles.load(seed)?;
            let tol =
                Tolerances { safe_zone_pct: safe_zone_tol, mae: mae_tol, action: action_tol, allow_new_collisions };
            let (report, _, _) = check::check(&f, &q, &profiles, envelope.get(), tol)?;
            println!(
                "float {}  vs  fixed {}  (profiles {}, envelope {})",
                float.display(),
                quant.display(),
                profiles.source,
                if envelope.get().is_some() { "on" } else { "off" }
            );
            print!("{}", report.table());
            let [v, v_lead, d] = report.max_action_obs;
            println!(
                "largest per-step action difference on the float trajectory: {:.4} m/s² at step {} \
                 (v {v:.2} m/s, v_lead {v_lead:.2} m/s, d {d:.2} m); {} step(s) over the tolerance {} m/s²",
                report.max_action_diff, report.max_action_step, report.steps_over_action_tol, tol.action
            );
            println!("trace hash of the fixed-point run: {:016x}", report.hash);
            if !report.passed() {
                for f in &report.failures {
                    eprintln!("FAIL: {f}");
                }
                return Ok(1);
            }
            println!("PASS: within tolerances");
        }
        Command::Faults { model, episodes, seed, profiles, envelope } => {
            let (bytes, pseed) = read_header_seed(&model)?;
            let q = QPolicy::decode(&model, &bytes)?;
            let profiles = profiles.load(pseed)?;
            let r = firmware_sim::faults::campaign(&q, &profiles, envelope.get(), episodes, seed)?;
            println!(
                "fault campaign: {} episodes of {} steps, {} faults injected (seed {seed})",
                r.episodes,
                profiles.test_sequence().len(),
                r.faults
            );
            println!("  panics                 {}", r.panics);
            println!("  non-finite actions     {}", r.non_finite_actions);
            println!(
                "  collisions             {} steps in {} episodes (clean run: {})",
                r.collisions, r.episodes_with_collision, r.clean.collisions
            );
            println!(
                "  safe zone %            mean {:.2}, worst {:.2} (clean run: {:.2})",
                r.mean_safe_zone_pct, r.min_safe_zone_pct, r.clean.safe_zone_pct
            );
            println!("  avg reward             mean {:.4} (clean run: {:.4})", r.mean_avg_reward, r.clean.avg_reward);
            match envelope.get() {
                Some(_) => println!(
                    "  envelope               on: lowered {} commands (clean run: {})",
                    r.envelope_steps, r.clean_envelope_steps
                ),
                None => println!("  envelope               off"),
            }
            println!(
                "  guard                  held {} invalid readings, rejected {} implausible, saturated {}, safe action (-1.5 m/s²) on {} steps",
                r.held, r.implausible, r.saturated, r.safe_actions
            );
            if r.panics > 0 || r.non_finite_actions > 0 {
                return Ok(1);
            }
        }
        Command::ExportC { model, guard } => {
            let q = QPolicy::load(&model)?;
            print!("{}", firmware_sim::export_c(&q, &guard));
        }
    }
    Ok(0)
}

fn main() -> ExitCode {
    acc_host::cli::main(run)
}
