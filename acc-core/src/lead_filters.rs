//! The bank of exponential filters of the lead-speed readings (docs/SEMANTICS.md §4a): three
//! memories of about 2, 4 and 8 steps, `f ← f + 2^-s (v_lead − f)` for `s = 1, 2, 3`.
//!
//! One definition serves the float path and the integer one: the smoothing is a power of two, so
//! on `f32` the scaling is exact and on `i32` (mm/s) it is an arithmetic shift, which gives the
//! same integers on every target (saturating: exact for every reading the sensor guard passes).
//! [`PredictedCth`](crate::classical::PredictedCth) reads the bank, and the observation layouts
//! with filters ([`crate::observation`]) give it to the policy.
//!
//! ```
//! use acc_core::lead_filters::LeadFilters;
//!
//! let mut f = LeadFilters::start(8.0f32);
//! f.update(16.0);
//! assert_eq!(f.values(), [12.0, 10.0, 9.0]);
//! let mut i = LeadFilters::start(8_000i32);
//! i.update(16_000);
//! assert_eq!(i.values(), [12_000, 10_000, 9_000]);
//! ```

/// Filters in the bank.
pub const FILTERS: usize = 3;

/// The shift `s` of each filter: smoothing `2^-s`.
pub const SHIFTS: [u32; FILTERS] = [1, 2, 3];

/// A number a filter runs on: `f32` (SI units) or `i32` (mm/s).
pub trait Smooth: Copy {
    /// `self + 2^-shift (toward − self)`.
    fn smooth(self, toward: Self, shift: u32) -> Self;
}

impl Smooth for f32 {
    fn smooth(self, toward: f32, shift: u32) -> f32 {
        // `f + 2^-s (x − f)`: dividing by a power of two is exact (the same bits as multiplying
        // by `2^-s`), so only the subtraction and the sum round.
        self + (toward - self) / (1u32 << (shift % 32)) as f32
    }
}

impl Smooth for i32 {
    fn smooth(self, toward: i32, shift: u32) -> i32 {
        // Saturating, so that no input panics or wraps; exact whenever the difference fits an
        // i32, which it always does for the guard's readings (speeds of at most 100 m/s). Then the
        // result lies between `self` and `toward` (the shift rounds towards −∞).
        self.saturating_add(toward.saturating_sub(self) >> (shift % 32))
    }
}

/// The three filters' values, started by the first reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LeadFilters<T> {
    values: [T; FILTERS],
}

impl<T: Smooth> LeadFilters<T> {
    /// Every filter at the first reading `v_lead`.
    pub fn start(v_lead: T) -> Self {
        LeadFilters { values: [v_lead; FILTERS] }
    }

    /// Moves each filter towards the reading `v_lead` by its smoothing.
    pub fn update(&mut self, v_lead: T) {
        let ([f1, f2, f3], [s1, s2, s3]) = (&mut self.values, SHIFTS);
        (*f1, *f2, *f3) = (f1.smooth(v_lead, s1), f2.smooth(v_lead, s2), f3.smooth(v_lead, s3));
    }

    /// The filters, shortest memory first.
    pub fn values(&self) -> [T; FILTERS] {
        self.values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_float_filter_is_f_plus_beta_times_the_difference() {
        let (f, x) = (10.3f32, 7.9f32);
        for (s, beta) in SHIFTS.into_iter().zip([0.5f32, 0.25, 0.125]) {
            assert_eq!(f.smooth(x, s).to_bits(), (f + beta * (x - f)).to_bits());
        }
    }

    #[test]
    fn the_integer_filter_shifts_and_never_overflows() {
        assert_eq!(1000.smooth(0, 3), 875);
        assert_eq!(0.smooth(-1, 1), -1); // rounds towards −∞
        // Beyond any reading the guard lets through, the difference saturates: no panic, no wrap.
        assert_eq!(i32::MIN.smooth(i32::MAX, 1), i32::MIN + i32::MAX / 2);
        assert_eq!(i32::MAX.smooth(i32::MIN, 1), i32::MAX + i32::MIN / 2);
        let mut f = LeadFilters::start(0i32);
        for _ in 0..100 {
            f.update(10_000);
        }
        // Each filter stops within 2^s − 1 mm/s below the reading (the shift drops the rest).
        assert_eq!(f.values(), [9_999, 9_997, 9_993]);
    }
}
