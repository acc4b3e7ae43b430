//! The constant-time-headway law on the noise-free lead speed: the oracle reference.

use super::Cth;
use crate::dynamics::Observation;

/// [`Cth`] on the noise-free lead speed of the coming step (the profile's
/// `10 + A sin(ω t)` before its noise: [`crate::profile::noise_free`]), which the caller supplies
/// with each reading. No causal controller knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OracleCth {
    /// The law.
    pub cth: Cth,
}

impl Default for OracleCth {
    /// Tuned (see the [module docs](super)): `k1 = 0.05 1/s²`, `k2 = 1 1/s` (the next speed is
    /// the noise-free lead speed), `h = 1 s`, `s0 = 7.5 m` (17.5 m at 10 m/s, as the others).
    /// On the tuning seed it scores −0.4394 against the plain law's −0.5150.
    fn default() -> Self {
        OracleCth { cth: Cth { k_gap: 0.05, k_speed: 1.0, standstill_gap: 7.5, time_headway: 1.0 } }
    }
}

impl OracleCth {
    /// The acceleration for the reading and the noise-free lead speed `mean_lead` of the step
    /// the command is for.
    pub fn accel(&self, [v, _, d]: Observation, mean_lead: f32) -> f32 {
        self.cth.law(v, mean_lead, d)
    }
}
