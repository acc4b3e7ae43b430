//! Host trainer for the ACC task: three learners (`sac`, the paper's Soft Actor-Critic, on one of
//! three engines: burn's autodiff, the fused update, or the portable one; `dagger`, imitation of
//! an oracle, docs/SEMANTICS.md §7b; and `linear`, the best linear law by search on the reward,
//! the anchor, §7c), the schedules (§6), the typed configuration
//! and its presets, the run's lifecycle with checkpoints and resume, export of the deterministic
//! actor into acc-core's model file, the throughput bench, and the `train` command line.
//!
//! burn types stay inside [`engines::burn`]: the training state is engine-neutral flat vectors
//! ([`state::SacState`]), and [`export::actor_weights`] converts the actor into acc-core's own
//! weight type (transposing burn's `[in, out]` layout to `[out][in]`).
//!
//! Without the default `engine` feature only [`config`], [`preset`], [`schedule`], [`teacher`]
//! and [`replay`] are built, with no burn at all: enough to read, validate and write a run's
//! configuration (the config fuzz target and the tests of the other crates build this way).

pub mod config;
pub mod preset;
pub mod replay;
pub mod schedule;
pub mod teacher;

#[cfg(feature = "engine")]
pub mod adam;
#[cfg(feature = "engine")]
pub mod agent;
#[cfg(feature = "engine")]
pub mod bench;
#[cfg(feature = "engine")]
pub mod checkpoint;
#[cfg(feature = "engine")]
pub mod cli;
#[cfg(feature = "engine")]
pub mod dagger;
#[cfg(feature = "engine")]
pub mod engines;
#[cfg(feature = "engine")]
pub mod episodes;
#[cfg(feature = "engine")]
pub mod export;
#[cfg(feature = "engine")]
pub mod layout;
#[cfg(feature = "engine")]
pub mod linear;
#[cfg(feature = "engine")]
pub mod progress;
#[cfg(feature = "engine")]
pub mod run;
#[cfg(feature = "engine")]
pub mod sac;
#[cfg(feature = "engine")]
pub mod state;
#[cfg(feature = "engine")]
pub mod train;
#[cfg(feature = "engine")]
pub mod validation;

use std::path::PathBuf;

/// Errors of training, export and import.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The schedule text is not a known schedule or a valid phase list: what is wrong with it.
    #[error("bad schedule: {0}")]
    BadSchedule(String),
    /// A setting is out of range: which, and its allowed range.
    #[error("bad configuration: {0}")]
    BadConfig(String),
    /// The configuration file cannot be read or does not parse: the file and what TOML said.
    #[error("{path}: {message}")]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// What the TOML parser said.
        message: String,
    },
    /// The command line is inconsistent (e.g. `--resume` without a directory): what is wrong.
    #[error("{0}")]
    Usage(String),
    /// The run directory exists and neither `--resume` nor `--force` was given.
    #[error("run directory {0} already exists: pass --resume to continue it or --force to start over")]
    RunExists(PathBuf),
    /// `--resume` found no configuration to resume in this directory.
    #[error("no usable checkpoint in {0}")]
    NoCheckpoint(PathBuf),
    /// A checkpoint is damaged or does not belong to the run: the file and what is wrong.
    #[error("checkpoint {path} is damaged: {message}")]
    BadCheckpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A checkpoint of a format version this build does not read (version 1 held burn's
    /// optimiser records): the file and its version.
    #[error(
        "checkpoint {path} has format version {version}; this build reads version {expected} (and 2){}",
        if *version == 1 { " (version 1 held burn's optimiser records): start the run over with --force" } else { "" }
    )]
    CheckpointVersion {
        /// The file.
        path: PathBuf,
        /// Its format version.
        version: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// Weights JSON does not describe a supported actor: the file and what is wrong.
    #[error("{path}: {message}")]
    BadWeights {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A checkpoint could not be encoded: what postcard said.
    #[error("checkpoint encoding: {0}")]
    CheckpointEncoding(String),
    /// A file, profile or model error from the host plumbing.
    #[error(transparent)]
    Host(#[from] acc_host::Error),
    /// A model-format or plant error from acc-core.
    #[error(transparent)]
    Core(#[from] acc_core::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
