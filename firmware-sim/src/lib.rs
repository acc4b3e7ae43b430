//! Host side of the firmware: post-training quantisation of a float model file, the
//! deterministic integer control loop over the test sequence, the float-vs-fixed check, the
//! sensor-fault campaign and the C header export. The loop itself is acc-core's
//! [`acc_core::closed_loop::closed_loop`], the same code the Cortex-M images run.
//!
//! * [`policy`]: [`quantize_policy`], [`quantise_file`] and [`export_c`] for a [`QPolicy`] of
//!   any supported shape (acc-host's);
//! * [`firmware`]: [`run_firmware`] and [`run_scene`], the loop with its records;
//! * [`check`]: the float-vs-fixed check and its tolerances;
//! * [`faults`]: the seeded fault campaign;
//! * [`c_header`]: the weights as a C header.

pub mod c_header;
pub mod check;
pub mod faults;
pub mod feedback;
pub mod firmware;
pub mod policy;

pub use firmware::{FirmwareRun, run_firmware, run_scene};
pub use policy::{
    FirstLayerWeights, Options, QPolicy, Rounding, calibrate, export_c, quantise_file, quantize_policy,
    quantize_policy_with,
};

/// Errors of the firmware side.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file, profile, model or rollout error from the host plumbing.
    #[error(transparent)]
    Host(#[from] acc_host::Error),
    /// The quantiser refused the float weights (non-finite, or not representable in the integer
    /// format): acc-core's error.
    #[error("quantisation: {0}")]
    Quantise(acc_core::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
