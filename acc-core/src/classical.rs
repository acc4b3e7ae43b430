//! Classical car-following controllers, the reference a learned policy must beat.
//!
//! Both take the observation `[v, v_lead, d]` and return an acceleration (m/s²) that the plant
//! clamps to `[-2, 2]`. Their defaults were tuned for this task so that they are a fair
//! reference: a grid search on profile seed **1** (the test uses seed 0), maximising the overall
//! average reward of the test sequence (`cargo run --release -p acc-eval --example
//! tune_controllers 1`). Both then keep 100 % of the tuning sequence in the safe zone.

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
    /// Tuned (see the module docs): `v0 = 20 m/s`, `T = 1.5 s`, `s0 = 5 m`, `a_max = 2 m/s²`
    /// (the plant's bound), `b = 3 m/s²`, `δ = 4`.
    fn default() -> Self {
        Idm { desired_speed: 20.0, time_headway: 1.5, min_gap: 5.0, max_accel: A_MAX, comfort_decel: 3.0, delta: 4.0 }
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
    /// Tuned (see the module docs): `s0 = 2.5 m`, `h = 1.5 s` (gap 17.5 m at 10 m/s, where
    /// episodes start), `k1 = 0.1 1/s²`, `k2 = 0.1 1/s`.
    fn default() -> Self {
        Cth { k_gap: 0.1, k_speed: 0.1, standstill_gap: 2.5, time_headway: 1.5 }
    }
}

impl Cth {
    /// The CTH acceleration.
    pub fn accel(&self, [v, v_lead, d]: Observation) -> f32 {
        self.k_gap * (d - self.standstill_gap - self.time_headway * v) + self.k_speed * (v_lead - v)
    }
}
