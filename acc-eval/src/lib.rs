//! Evaluation of ACC policies on the host, beyond the files of one evaluation (which
//! `acc_host::eval_files` writes): figures, comparisons across runs and seeds, the statistics
//! behind them, and the paper's own numbers.
//!
//! * [`anchors`]: the reference controllers (tuned IDM and CTH, CTH on a filtered and on a
//!   predicted lead speed, the noise-free oracle), named once;
//! * [`figures`]: PNG and SVG charts with an embedded font;
//! * [`compare`]: the paper's tables with one column per schedule, across seeds;
//! * [`answer`]: what the runs say about the schedules: the paper's two planned contrasts and
//!   the exploratory pairs (paired by seed, Holm within each family, the advantage with its
//!   interval and the advantage the seeds would detect), aggregates with BCa intervals, and the
//!   probability of improvement of every pair;
//! * [`stats`]: mean, median, rliable's IQM, BCa intervals, the probability of improvement,
//!   rank tests and shifts, the minimum detectable effect, Holm's correction;
//! * [`paired`]: two run families compared seed by seed over the suites of the generated
//!   reports (the lead families, the paper's held-out profiles, the scenarios);
//! * [`paper`]: the paper's Tables I–IV;
//! * [`scenarios`]: every controller through the scenario suite and in platoons, behind the
//!   envelope and without it: the report, its JSON and figures.

pub mod anchors;
pub mod answer;
pub mod compare;
pub mod envelope_cost;
pub mod families;
pub mod figures;
pub mod paired;
pub mod paper;
pub mod scenarios;
pub mod stats;

use std::path::PathBuf;

/// Errors of evaluation.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file, profile, model or rollout error from the host plumbing.
    #[error(transparent)]
    Host(#[from] acc_host::Error),
    /// A figure could not be drawn or encoded: the file and what the plotting library said.
    #[error("{path}: {message}")]
    Figure {
        /// The figure's file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The oracle anchor was asked for on profiles read from files, whose noise-free lead
    /// speeds are unknown.
    #[error("the oracle needs generated profiles (their noise-free lead speeds): profiles read from files have none")]
    NoNoiseFreeProfile,
    /// The readings of the profiles do not determine the lead-speed predictor (constant speeds).
    #[error("the profiles' lead readings do not determine the lead-speed predictor (are they constant?)")]
    PredictorFit,
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
