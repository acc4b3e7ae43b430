//! Classical car-following controllers, the references a learned policy must beat, and the
//! oracle it cannot.
//!
//! Each returns an acceleration (m/s²) that the plant clamps to `[-2, 2]`. Their defaults were
//! tuned for this task so that they are fair references: a grid search on profile seed **1**
//! (the test uses seed 0, the held-out evaluation 1001–1005), maximising the overall average
//! reward of the test sequence (`cargo run --release -p acc-eval --example tune_controllers 1`).
//!
//! * [`Idm`]: the Intelligent Driver Model;
//! * [`Cth`]: a constant-time-headway linear law, two gains;
//! * [`FilteredCth`]: the same law on an exponentially filtered lead speed: a classical
//!   controller given a history of readings, as the richer observation layouts give the policy;
//! * [`PredictedCth`]: the same law on a linear prediction of the coming step's lead speed from
//!   a bank of three exponential filters of the readings (memories of 2, 4 and 8 steps), the
//!   predictor fitted by least squares on the tuning seed: the most a classical controller
//!   makes of the readings' history here;
//! * [`OracleCth`]: the same law on the *noise-free* lead speed of the coming step, which no
//!   causal controller knows. It is a reference, not a proven bound: a better controller with the
//!   same knowledge may exist, but no controller that sees only the readings has that knowledge.

mod cth;
mod filtered;
mod idm;
mod oracle;
mod predicted;

pub use cth::Cth;
pub use filtered::FilteredCth;
pub use idm::Idm;
pub use oracle::OracleCth;
pub use predicted::{Features, PredictedCth, Predictor};
