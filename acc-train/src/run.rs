//! A training run's lifecycle, for both learners: its directory prepared for the mode (new,
//! forced or resumed), the machine recorded, snapshots validated (the best kept), and at the end
//! the training log and the deployed policy written.

use std::path::{Path, PathBuf};

use acc_core::model::Metadata;
use acc_host::{
    files,
    profiles::LevelProfiles,
    run_dir::RunDir,
    training_log::{self, LogRow},
};

use crate::{
    Error, Result,
    config::{Select, TrainConfig},
    export,
    progress::Observer,
    validation::{Validation, ValidationProfiles},
};

/// How an existing run directory is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The directory must not exist (or be empty).
    New,
    /// Remove the run's files and start over.
    Force,
    /// Continue from the newest usable checkpoint, with the run's own `config.toml`.
    Resume,
}

/// Stream numbers of the run's ChaCha8 generators (all seeded from the run seed).
pub(crate) mod stream {
    pub const INIT: u64 = 0;
    pub const ENV: u64 = 1;
    pub const ACT: u64 = 2;
    pub const UPDATE: u64 = 3;
}

/// What a finished run produced.
#[derive(Debug)]
pub struct Outcome {
    /// The run directory.
    pub dir: PathBuf,
    /// The exported policy's bytes (also in `policy.accp`).
    pub policy: Vec<u8>,
    /// The training log's episodes (a DAgger run's without the fit errors its training_log.csv holds).
    pub log: Vec<LogRow>,
    /// The step this invocation started from (0, or the checkpoint's step on resume).
    pub resumed_from: u64,
}

/// Prepares `dir` for `mode` and returns the configuration to run (on resume: the run's own).
pub fn prepare(dir: &Path, cfg: &TrainConfig, mode: Mode) -> Result<TrainConfig> {
    let run = RunDir::new(dir);
    let config_path = run.config();
    let non_empty = std::fs::read_dir(dir).map(|mut d| d.next().is_some()).unwrap_or(false);
    match mode {
        Mode::Resume => {
            if !config_path.exists() {
                return Err(Error::NoCheckpoint(dir.into()));
            }
            let cfg = TrainConfig::from_run_toml_file(&config_path)?;
            cfg.validate()?;
            Ok(cfg)
        }
        Mode::New | Mode::Force => {
            cfg.validate()?;
            if non_empty {
                if mode == Mode::New {
                    return Err(Error::RunExists(dir.into()));
                }
                let files = [run.policy(), run.config(), run.training_log(), run.machine()];
                let validation = [run.policy_final(), run.policy_best(), run.validation()];
                for f in files.into_iter().chain(validation) {
                    let _ = std::fs::remove_file(f);
                }
                let _ = std::fs::remove_dir_all(run.checkpoints());
            }
            files::create_dir(dir)?;
            files::write_atomic(&config_path, cfg.to_toml().as_bytes())?;
            Ok(cfg.clone())
        }
    }
}

/// The run's profiles: from its profile directory, or generated from its profile seed.
pub fn profiles_for(cfg: &TrainConfig) -> Result<LevelProfiles> {
    Ok(LevelProfiles::from_args(cfg.profiles_dir.as_deref().map(Path::new), cfg.profile_seed)?)
}

/// Appends to `machine.txt` where this part of the run is computed (results depend on the CPU:
/// docs/SEMANTICS.md §7) and with which engine.
pub(crate) fn record_machine(dir: &Path, cfg: &TrainConfig, from_step: u64) -> Result<()> {
    let record = format!(
        "from step {from_step}: {} ({}), engine {}\n",
        acc_host::machine::cpu_model(),
        acc_host::machine::caches(),
        cfg.engine
    );
    let path = RunDir::new(dir).machine();
    let previous = std::fs::read_to_string(&path).unwrap_or_default();
    Ok(files::write_atomic(&path, format!("{previous}{record}").as_bytes())?)
}

/// Validates the snapshot of `actor` at `step`, keeps it when it is the best so far, and writes
/// validation.csv and policy-best.accp (so an interrupted run already has its best snapshot).
pub(crate) fn validate(
    dir: &Path,
    cfg: &TrainConfig,
    (step, actor): (u64, &[f32]),
    validation: &mut Validation,
    profiles: &ValidationProfiles,
    obs: &mut dyn Observer,
) -> Result<()> {
    let snapshot = snapshot(cfg, step, actor)?;
    let row = validation.record(step, &snapshot, profiles)?;
    obs.message(&format!(
        "validation at step {}: reward {:.4} per step (worst seed {:.4}), {} collision(s), safe zone ≥ {:.2} %",
        row.step, row.reward, row.worst_reward, row.collisions, row.min_safe_zone_pct
    ));
    let run = RunDir::new(dir);
    acc_host::validation_log::write(&run.validation(), &validation.rows)?;
    if let Some((_, best)) = &validation.best {
        files::write_atomic(&run.policy_best(), best)?;
    }
    Ok(())
}

/// The deterministic actor `actor` after `step` steps, as a model file with the run's metadata.
fn snapshot(cfg: &TrainConfig, step: u64, actor: &[f32]) -> Result<Vec<u8>> {
    let weights = export::deployed_weights(actor, &cfg.network);
    let config_toml = cfg.to_toml();
    let schedule_name = cfg.schedule.to_string();
    let meta = Metadata {
        schedule: &schedule_name,
        seed: cfg.seed,
        profile_seed: cfg.profile_seed,
        steps: step,
        config: &config_toml,
    };
    Ok(weights.to_model_bytes(&meta)?)
}

/// Writes the training log (the learner's rows: SAC's [`LogRow`]s or DAgger's
/// [`training_log::FitRow`]s) and `policy.accp`: the final snapshot (of `actor` at `step`), or with
/// `select = best` the best validated one (and, when the run validates, policy-final.accp beside
/// it); returns the bytes of policy.accp.
pub(crate) fn write_policy<R: serde::Serialize>(
    dir: &Path,
    cfg: &TrainConfig,
    (step, actor): (u64, &[f32]),
    validation: &Validation,
    log: &[R],
) -> Result<Vec<u8>> {
    let run = RunDir::new(dir);
    let last = snapshot(cfg, step, actor)?;
    if cfg.validate_every > 0 {
        files::write_atomic(&run.policy_final(), &last)?;
    }
    let policy = match (cfg.select, &validation.best) {
        (Select::Best, Some((_, best))) => best.clone(),
        _ => last,
    };
    training_log::write(&run.training_log(), log)?;
    files::write_atomic(&run.policy(), &policy)?;
    Ok(policy)
}
