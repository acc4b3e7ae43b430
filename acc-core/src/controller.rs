//! Classical car-following controllers, the reference a learned policy must beat.
//!
//! Both take the observation `[v, v_lead, d]` and return an acceleration (m/s²) that the plant
//! clamps to `[-2, 2]`. Their parameters are tuned for this task (step 1 s, lead speed around
//! 10 m/s, safe gap 5–30 m, initial gap 17.5 m): the equilibrium gap at 10 m/s is 17.5 m for
//! both, the middle of the safe zone, which is also where every episode starts.

use crate::dynamics::{A_MAX, Observation};

/// The Intelligent Driver Model (Treiber, Hennecke, Helbing 2000).
///
/// `a = a_max [1 - (v/v0)^δ - (s*/d)²]`, `s* = s0 + v T + v Δv / (2 √(a_max b))`, `Δv = v - v_lead`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Idm {
    /// Desired free-road speed `v0` (m/s).
    pub desired_speed: f32,
    /// Desired time headway `T` (s).
    pub time_headway: f32,
    /// Jam distance `s0` (m).
    pub min_gap: f32,
    /// Maximum acceleration `a_max` (m/s²).
    pub max_accel: f32,
    /// Comfortable deceleration `b` (m/s²).
    pub comfort_decel: f32,
    /// Acceleration exponent `δ`.
    pub delta: f32,
}

impl Default for Idm {
    /// `v0 = 30 m/s` (well above the lead, so the interaction term governs), `T = 1.5 s`,
    /// `s0 = 2.5 m` (equilibrium gap ≈ 17.5 m at 10 m/s... plus the free-road term), `a_max = 2`,
    /// `b = 2` (the plant's bound), `δ = 4`.
    fn default() -> Self {
        Idm { desired_speed: 30.0, time_headway: 1.5, min_gap: 2.5, max_accel: A_MAX, comfort_decel: 2.0, delta: 4.0 }
    }
}

impl Idm {
    /// The IDM acceleration. A gap at or below 0.1 m is treated as 0.1 m (full braking).
    pub fn accel(&self, [v, v_lead, d]: Observation) -> f32 {
        let dv = v - v_lead;
        let s_star = self.min_gap
            + libm::fmaxf(
                0.0,
                v * self.time_headway + v * dv / (2.0 * libm::sqrtf(self.max_accel * self.comfort_decel)),
            );
        let free = libm::powf(libm::fmaxf(v, 0.0) / self.desired_speed, self.delta);
        let gap = libm::fmaxf(d, 0.1);
        self.max_accel * (1.0 - free - (s_star / gap) * (s_star / gap))
    }
}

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
    /// `s0 = 2.5 m`, `h = 1.5 s` (gap 17.5 m at 10 m/s), `k1 = 0.1`, `k2 = 0.5`: well damped at
    /// the 1 s step (the discrete closed loop's poles lie inside the unit circle).
    fn default() -> Self {
        Cth { k_gap: 0.1, k_speed: 0.5, standstill_gap: 2.5, time_headway: 1.5 }
    }
}

impl Cth {
    /// The CTH acceleration.
    pub fn accel(&self, [v, v_lead, d]: Observation) -> f32 {
        self.k_gap * (d - self.standstill_gap - self.time_headway * v) + self.k_speed * (v_lead - v)
    }
}
