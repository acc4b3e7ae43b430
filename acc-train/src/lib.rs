//! Host SAC trainer for the ACC task on burn: the schedules of SPEC 6, the agent of SPEC 7, the
//! training loop with checkpoints and resume, and export of the deterministic actor into
//! acc-core's model file.
//!
//! burn types stay in this crate: [`export::actor_weights`] converts the actor into acc-core's
//! own weight type (transposing burn's `[in, out]` layout to `[out][in]`).

pub mod checkpoint;
pub mod config;
pub mod export;
pub mod replay;
pub mod reproduce;
pub mod sac;
pub mod schedule;
pub mod train;

use std::path::PathBuf;

/// Errors of training, export and import.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The schedule text is not a known schedule or a valid phase list.
    #[error("bad schedule: {0}")]
    BadSchedule(String),
    /// A setting is out of range.
    #[error("bad configuration: {0}")]
    BadConfig(String),
    /// The configuration file does not parse.
    #[error("{path}: {message}")]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// What the TOML parser said.
        message: String,
    },
    /// The run directory exists and neither `--resume` nor `--force` was given.
    #[error("run directory {0} already exists: pass --resume to continue it or --force to start over")]
    RunExists(PathBuf),
    /// `--resume` found no usable checkpoint.
    #[error("no usable checkpoint in {0}")]
    NoCheckpoint(PathBuf),
    /// A checkpoint is damaged.
    #[error("checkpoint {path} is damaged: {message}")]
    BadCheckpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Weights JSON does not describe a supported actor.
    #[error("{path}: {message}")]
    BadWeights {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// burn could not (de)serialise an optimiser state.
    #[error("optimiser state: {0}")]
    Record(String),
    /// A file or model error from the evaluation side.
    #[error(transparent)]
    Eval(#[from] acc_eval::Error),
    /// A model-format error.
    #[error(transparent)]
    Core(#[from] acc_core::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
