//! The layout of a run directory: every file a training run, its evaluation and its firmware
//! check write, named once.
//!
//! ```text
//! <run>/policy.accp          the exported actor (f32 model file): the selected snapshot
//! <run>/policy-final.accp    with validation: the last snapshot
//! <run>/policy-best.accp     with validation: the best snapshot on the validation profiles
//! <run>/validation.csv       with validation: one row per validated snapshot
//! <run>/config.toml          the resolved training configuration
//! <run>/training_log.csv     one row per episode (see `training_log`)
//! <run>/checkpoints/         crash-safe training state
//! <run>/machine.txt          the CPU each training invocation ran on, one line per start
//! <run>/eval/                the float evaluation (trajectory.csv, metrics.json, metrics.md, figures)
//! <run>/policy.q8.accp       the quantised actor
//! <run>/firmware/            the integer loop's evaluation files
//! <run>/eval-heldout/seed-N/  the float evaluation on held-out profile seed N (1001–1005)
//! ```

use std::path::{Path, PathBuf};

/// File name of the exported actor.
pub const POLICY: &str = "policy.accp";
/// File name of the last snapshot (runs that validate).
pub const POLICY_FINAL: &str = "policy-final.accp";
/// File name of the best validated snapshot.
pub const POLICY_BEST: &str = "policy-best.accp";
/// File name of the validation log.
pub const VALIDATION: &str = "validation.csv";
/// File name of the resolved configuration.
pub const CONFIG: &str = "config.toml";
/// File name of the training log.
pub const TRAINING_LOG: &str = "training_log.csv";
/// File name of the machine record.
pub const MACHINE: &str = "machine.txt";
/// Folder of the checkpoints.
pub const CHECKPOINTS: &str = "checkpoints";
/// Folder of the float evaluation.
pub const EVAL: &str = "eval";
/// File name of the quantised actor.
pub const QUANTISED_POLICY: &str = "policy.q8.accp";
/// Folder of the firmware loop's evaluation.
pub const FIRMWARE: &str = "firmware";
/// Folder of the held-out evaluations (one `seed-N` folder per held-out profile seed).
pub const HELD_OUT: &str = "eval-heldout";
/// An evaluation's metrics file (inside [`EVAL`] or [`FIRMWARE`]).
pub const METRICS: &str = "metrics.json";
/// An evaluation's trajectory file.
pub const TRAJECTORY: &str = "trajectory.csv";
/// An evaluation's tables.
pub const METRICS_MD: &str = "metrics.md";

/// A run directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir(pub PathBuf);

impl RunDir {
    /// The run directory at `path`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        RunDir(path.into())
    }

    /// The directory itself.
    pub fn path(&self) -> &Path {
        &self.0
    }

    /// `policy.accp`.
    pub fn policy(&self) -> PathBuf {
        self.0.join(POLICY)
    }

    /// `policy-final.accp`.
    pub fn policy_final(&self) -> PathBuf {
        self.0.join(POLICY_FINAL)
    }

    /// `policy-best.accp`.
    pub fn policy_best(&self) -> PathBuf {
        self.0.join(POLICY_BEST)
    }

    /// `validation.csv`.
    pub fn validation(&self) -> PathBuf {
        self.0.join(VALIDATION)
    }

    /// `config.toml`.
    pub fn config(&self) -> PathBuf {
        self.0.join(CONFIG)
    }

    /// `training_log.csv`.
    pub fn training_log(&self) -> PathBuf {
        self.0.join(TRAINING_LOG)
    }

    /// `checkpoints/`.
    pub fn checkpoints(&self) -> PathBuf {
        self.0.join(CHECKPOINTS)
    }

    /// `eval/`.
    pub fn eval(&self) -> PathBuf {
        self.0.join(EVAL)
    }

    /// `policy.q8.accp`.
    pub fn quantised_policy(&self) -> PathBuf {
        self.0.join(QUANTISED_POLICY)
    }

    /// `firmware/`.
    pub fn firmware(&self) -> PathBuf {
        self.0.join(FIRMWARE)
    }

    /// `machine.txt`.
    pub fn machine(&self) -> PathBuf {
        self.0.join(MACHINE)
    }

    /// `eval-heldout/seed-<seed>/`: the float evaluation on held-out profile seed `seed`.
    pub fn held_out(&self, seed: u64) -> PathBuf {
        self.0.join(HELD_OUT).join(format!("seed-{seed}"))
    }

    /// The run's name: its directory's last component.
    pub fn name(&self) -> String {
        self.0.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
    }
}
