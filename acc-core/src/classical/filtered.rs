//! The constant-time-headway law on an exponentially filtered lead speed.

use super::Cth;
use crate::dynamics::Observation;

/// [`Cth`] on `f ← f + β (v_lead − f)`, the lead speed filtered over the readings so far (the
/// first reading starts the filter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilteredCth {
    /// The law.
    pub cth: Cth,
    /// The filter's smoothing `β` in (0, 1] (1: no filtering, the plain [`Cth`]).
    pub smoothing: f32,
    filtered: Option<f32>,
}

impl Default for FilteredCth {
    /// Tuned (see the [module docs](super)): `β = 0.5`, `k1 = 0.1 1/s²`, `k2 = 0.2 1/s`,
    /// `h = 1.5 s`, `s0 = 2.5 m`. On the tuning seed it scores −0.5147 against the plain law's
    /// −0.5150: filtering the lead speed barely helps a law whose gains already filter it.
    fn default() -> Self {
        FilteredCth::new(Cth { k_gap: 0.1, k_speed: 0.2, ..Cth::default() }, 0.5)
    }
}

impl FilteredCth {
    /// The law `cth` on a filter of smoothing `smoothing`, before any reading.
    pub fn new(cth: Cth, smoothing: f32) -> Self {
        FilteredCth { cth, smoothing, filtered: None }
    }

    /// Updates the filter with the reading and returns the acceleration.
    pub fn accel(&mut self, [v, v_lead, d]: Observation) -> f32 {
        let f = match self.filtered {
            None => v_lead,
            Some(f) => f + self.smoothing * (v_lead - f),
        };
        self.filtered = Some(f);
        self.cth.law(v, f, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_starts_at_the_first_reading_and_smooths_after() {
        let cth = Cth { k_gap: 0.0, k_speed: 1.0, ..Cth::default() };
        let mut c = FilteredCth::new(cth, 0.25);
        assert_eq!(c.accel([0.0, 8.0, 17.5]), 8.0);
        assert_eq!(c.accel([0.0, 12.0, 17.5]), 9.0);
        let mut plain = FilteredCth::new(cth, 1.0);
        plain.accel([0.0, 8.0, 17.5]);
        assert_eq!(plain.accel([1.0, 12.0, 17.5]), cth.accel([1.0, 12.0, 17.5]));
    }
}
