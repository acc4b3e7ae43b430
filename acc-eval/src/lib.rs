//! Evaluation of ACC policies on the host: the test-sequence rollout (SPEC 3), the files an
//! evaluation writes (`trajectory.csv`, `metrics.json`, `metrics.md`), and the host plumbing the
//! other binaries share (profile directories, atomic file writes, policies of any supported shape).

pub mod files;
pub mod policy;
pub mod profiles;

use std::path::PathBuf;

/// Errors of evaluation and of the host plumbing.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        error: std::io::Error,
    },
    /// A profile CSV is malformed.
    #[error("{path}: {error}")]
    Profile {
        /// The file.
        path: PathBuf,
        /// What is wrong, with its line.
        error: acc_core::Error,
    },
    /// A model file is malformed or of the wrong kind.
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
    /// A JSON file does not parse.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A trajectory or log CSV is malformed.
    #[error("{path}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The plant refused a step (a non-finite action).
    #[error("rollout failed at step {step}: {error}")]
    Rollout {
        /// 0-based step.
        step: usize,
        /// Why.
        error: acc_core::Error,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub mod cli;
pub mod compare;
pub mod figures;
pub mod paper;
pub mod report;
pub mod rollout;
