//! The Intelligent Driver Model.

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
