//! The `no_std` heart of the ACC curriculum-RL project.
//!
//! Everything that must give the same bits on a workstation and on a Cortex-M lives here:
//!
//! * [`dynamics`]: the fixed-step car-following plant, an environment over a borrowed
//!   lead-speed profile;
//! * [`reward`]: the reward and its distance-error term;
//! * [`profile`]: the three lead-speed levels from a seed, chunking, the test sequence and the
//!   profile CSV format;
//! * [`random`]: every random draw, from named ChaCha8 streams;
//! * [`metrics`]: streaming accumulators for every metric of the evaluation;
//! * [`safety`]: collision events, time gap and time to collision, for lead behaviour at any speed;
//! * [`lead_filters`]: the bank of exponential filters of the lead-speed readings;
//! * [`observation`]: what the policy sees (the paper's `[v, v_lead, d]` or a richer layout) and
//!   the fixed-size window of past readings it needs;
//! * [`policy`]: a fixed-size f32 MLP, the deterministic actor;
//! * [`quant`]: its integer-only twin (int16 first-layer and int8 weights, int32 accumulators,
//!   integer tanh), the calibration and quantiser that make it, and its file codec;
//! * [`guard`]: the sensor guard, which validates and rebuilds the readings;
//! * [`controller`]: the deployed control step (guard → quantised policy → saturation →
//!   [`envelope`], the safety envelope that bounds the command from the gap and the speeds);
//! * [`scene`]: what a closed-loop run meets besides its controller: the lead, the [`cut`]s that
//!   change the vehicle ahead, the errors of each reading ([`reading_noise`]), and the scene CSV;
//! * [`closed_loop`] and [`trace`]: that step in closed loop with the plant through a scene, and
//!   the trace hash that host and target must agree on;
//! * [`classical`]: the IDM and constant-time-headway baselines;
//! * [`model`]: the versioned, CRC-checked, postcard-encoded model file;
//! * [`shapes`]: the actor shapes the project builds, listed once.
//!
//! Section names in the docs ("Dynamics", "Reward", ...) are those of docs/SEMANTICS.md.
//!
//! Nothing here allocates on the control path, does IO or depends on a training framework.
//! Transcendental functions come from [`libm`], never from `std`.
//!
//! # Example
//!
//! Roll a toy proportional controller over the test sequence and read the safe-zone share:
//!
//! ```
//! use acc_core::{dynamics::Env, metrics::SegmentedAccumulator, profile::{self, TestSequence}};
//!
//! let test = TestSequence::generate(0);
//! let (mut env, mut obs) = Env::reset(test.as_slice()).unwrap();
//! let mut metrics = SegmentedAccumulator::new();
//! loop {
//!     let [v, v_lead, d] = obs;
//!     let u = 0.5 * (v_lead - v) + 0.1 * (d - 17.5);
//!     let step = env.step(u).unwrap();
//!     metrics.push(step.record);
//!     obs = step.observation;
//!     if step.truncated {
//!         break;
//!     }
//! }
//! let overall = metrics.overall().finish();
//! assert_eq!(overall.steps, 3 * profile::PROFILE_LEN as u64);
//! assert!(overall.safe_zone_pct > 90.0);
//! ```
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod classical;
pub mod closed_loop;
pub mod controller;
pub mod cut;
pub mod dynamics;
pub mod envelope;
mod error;
pub mod guard;
pub mod lead_family;
pub mod lead_filters;
pub mod metrics;
pub mod model;
pub mod observation;
pub mod policy;
pub mod profile;
pub mod quant;
pub mod random;
pub mod reading_noise;
pub mod reward;
pub mod safety;
pub mod scene;
pub mod shapes;
pub mod trace;

pub use error::{CsvErrorKind, Error};

/// The actor's observation width: `[v, v_lead, d]`.
pub const OBS_DIM: usize = 3;
/// The actor's output width: one acceleration.
pub const ACT_DIM: usize = 1;
