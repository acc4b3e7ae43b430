//! The whole protocol of the project: profiles, every (schedule, seed) training run in
//! parallel, each run's evaluation, quantisation and float-vs-fixed check, the classical
//! controllers, and `REPORT.md`. It sits on top of every other crate; none depends on it.
//!
//! * [`plan`]: the runs of a call (`--seeds`, `--schedules`, `--shard`) and training them;
//! * [`evaluate`]: a trained run's evaluation and check, the classical controllers;
//! * [`report`]: writes `REPORT.md`.

pub mod evaluate;
pub mod plan;
pub mod report;

use std::path::PathBuf;

/// Errors of the protocol.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A training process could not be started or watched: the executable and what the OS said.
    #[error("cannot run {exe}: {error}")]
    Spawn {
        /// The executable.
        exe: PathBuf,
        /// What the OS said.
        error: std::io::Error,
    },
    /// Training runs exited with a failure: their directories (each has its `.log`).
    #[error("training failed for {}", .0.join(", "))]
    TrainingFailed(Vec<String>),
    /// A training configuration error.
    #[error(transparent)]
    Train(#[from] acc_train::Error),
    /// An evaluation error (a figure).
    #[error(transparent)]
    Eval(#[from] acc_eval::Error),
    /// A quantisation or firmware-loop error.
    #[error(transparent)]
    Firmware(#[from] firmware_sim::Error),
    /// A file, profile, model or rollout error.
    #[error(transparent)]
    Host(#[from] acc_host::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
