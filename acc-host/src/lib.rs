//! Host plumbing that every ACC binary shares, and nothing else: no training framework, no
//! plotting, no firmware.
//!
//! * [`cli`]: the exit-status contract (0 success, 1 a check that failed, 2 bad input);
//! * [`files`]: files written whole or not at all;
//! * [`profiles`]: the three level profiles from a seed or a directory of CSVs;
//! * [`policy`]: float policies of any shape this build supports ([`policy::HostPolicy`]);
//! * [`qpolicy`]: their quantised twins read from files ([`qpolicy::QPolicy`]) and the
//!   firmware controller over them;
//! * [`rollout`]: the closed loop of any controller over a test sequence;
//! * [`scenario`]: lead scenarios beyond the paper's sines (drive cycles, braking, queues,
//!   cut-ins and cut-outs, reading noise) and the suite;
//! * [`scenario_run`]: any controller through a scenario, or a platoon of them, with the
//!   safety metrics and the avoidability of each collision;
//! * [`run_dir`]: the layout of a run directory;
//! * [`training_log`]: `training_log.csv`, its schema, writer and reader;
//! * [`eval_files`]: an evaluation's `trajectory.csv`, `metrics.json` and `metrics.md`;
//! * [`rows`]: the rows of every metrics table;
//! * [`machine`]: the CPU model and caches, beside every timing and in every run directory;
//! * [`parallel`]: independent jobs on a few threads, results in order.

pub mod cli;
pub mod eval_files;
pub mod families;
pub mod files;
pub mod machine;
pub mod parallel;
pub mod policy;
pub mod profiles;
pub mod qpolicy;
pub mod rollout;
pub mod rows;
pub mod run_dir;
pub mod scenario;
pub mod scenario_run;
pub mod schedule_names;
pub mod training_log;
pub mod validation_log;

use std::path::PathBuf;

/// Errors of the host plumbing.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed: the file and what the OS said.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        error: std::io::Error,
    },
    /// A profile or scene CSV is malformed: the file, and acc-core's error with its line.
    #[error("{path}: {error}")]
    Profile {
        /// The file.
        path: PathBuf,
        /// What is wrong, with its line.
        error: acc_core::Error,
    },
    /// A model file is malformed or of the wrong kind: the file and acc-core's decoding error.
    #[error("{path}: {error}")]
    Model {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        error: acc_core::Error,
    },
    /// A model's shapes are not among those this build supports.
    #[error("{path}: model shapes {shape} are not supported by this build (supported: {supported})")]
    UnsupportedShape {
        /// The file.
        path: PathBuf,
        /// Its shapes.
        shape: acc_core::model::Shape,
        /// The shapes compiled in.
        supported: String,
    },
    /// A JSON file does not parse: the file and what the parser said.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A CSV file (trajectory, training log, profile text) is malformed: the file and what is
    /// wrong, with its line.
    #[error("{path}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The plant refused the lead profile (`step: None`, e.g. an empty profile) or a step (a
    /// non-finite action from the controller at that 0-based step).
    #[error("{}: {error}", match step { Some(k) => format!("rollout failed at step {k}"), None => "rollout could not start".into() })]
    Rollout {
        /// The 0-based step, or `None` when the episode could not start.
        step: Option<usize>,
        /// What the plant said.
        error: acc_core::Error,
    },
    /// A scenario name that the suite does not hold.
    #[error("unknown scenario {name:?} (the suite: {})", crate::scenario::suite_names())]
    UnknownScenario {
        /// The name asked for.
        name: String,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
