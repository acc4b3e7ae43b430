//! The constant-time-headway linear law.

use crate::dynamics::Observation;

/// A constant-time-headway linear controller: `a = k1 (d - s0 - h v) + k2 (v_lead - v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cth {
    /// Gap-error gain `k1` (1/s²).
    pub k_gap: f32,
    /// Speed-error gain `k2` (1/s).
    pub k_speed: f32,
    /// Standstill gap `s0` (m).
    pub standstill_gap: f32,
    /// Time headway `h` (s).
    pub time_headway: f32,
}

impl Default for Cth {
    /// Tuned (see the module docs): `s0 = 2.5 m`, `h = 1.5 s` (gap 17.5 m at 10 m/s, where
    /// episodes start), `k1 = 0.1 1/s²`, `k2 = 0.1 1/s`.
    fn default() -> Self {
        Cth { k_gap: 0.1, k_speed: 0.1, standstill_gap: 2.5, time_headway: 1.5 }
    }
}

impl Cth {
    /// The CTH acceleration on the reading.
    pub fn accel(&self, [v, v_lead, d]: Observation) -> f32 {
        self.law(v, v_lead, d)
    }

    /// The CTH acceleration for speed `v`, gap `d` and the lead speed estimate `v_lead` (the
    /// reading, a filtered reading or the oracle's noise-free speed).
    pub fn law(&self, v: f32, v_lead: f32, d: f32) -> f32 {
        self.k_gap * (d - self.standstill_gap - self.time_headway * v) + self.k_speed * (v_lead - v)
    }
}
