//! Safety metrics for lead behaviour at any speed 0–36 m/s (docs/SEMANTICS.md §13), beside the
//! paper's metrics of [`crate::metrics`], which they leave unchanged.
//!
//! | key | definition |
//! |---|---|
//! | `collision_events` | steps whose gap is `≤ 0` when the step before had a gap `> 0` (the reset's gap counts as the step before the first) |
//! | `contact_steps` | steps with `d ≤ 0` (the paper's `collisions`) |
//! | `max_impact_speed` | the largest closing speed `v − v_lead` at a collision event (m/s); 0 without one |
//! | `closest_gap` | the smallest gap (m) |
//! | `min_time_gap` | the smallest `d / v` over steps with `v > 0.5 m/s` (s); `None` without such a step |
//! | `min_ttc` | the smallest time to collision `d / (v − v_lead)` over steps that close (`v > v_lead`) with `d > 0` (s); `None` without one |
//! | `moving_steps` | steps with `v > 0.5 m/s`, where a time gap is defined |
//! | `below_iso_time_gap` | moving steps with a time gap below 0.8 s (ISO 15622's smallest selectable steady-state time gap) |
//! | `fast_steps` | steps with `v > 5 m/s` |
//! | `trailing_steps` | fast steps with a time gap of 3 s or more: trailing far behind, which no safety rule asks for |
//!
//! After contact the plant goes on integrating (the gap may go negative; docs/SEMANTICS.md §13),
//! and a later event needs the gap to reopen first.

use crate::dynamics::StepRecord;

/// Speeds at or below this (m/s) have no time gap (SPEC §13).
pub const TIME_GAP_MIN_SPEED: f64 = 0.5;
/// ISO 15622's smallest selectable steady-state time gap of an ACC (s).
pub const ISO_MIN_TIME_GAP: f64 = 0.8;
/// Speeds above this (m/s) count towards the trailing share.
pub const TRAILING_MIN_SPEED: f64 = 5.0;
/// A time gap (s) at or above which a fast step counts as trailing far behind.
pub const TRAILING_TIME_GAP: f64 = 3.0;

/// The safety metrics of one run (see the module's table).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SafetyMetrics {
    /// Steps.
    pub steps: u64,
    /// Collision events: steps where the gap closes to `≤ 0` from `> 0`.
    pub collision_events: u64,
    /// Steps with `d ≤ 0`.
    pub contact_steps: u64,
    /// The largest closing speed at a collision event (m/s); 0 without one.
    pub max_impact_speed: f64,
    /// The smallest gap (m).
    pub closest_gap: f64,
    /// The smallest time gap `d / v` over steps with `v > 0.5 m/s` (s).
    pub min_time_gap: Option<f64>,
    /// The smallest time to collision `d / (v − v_lead)` over closing steps with `d > 0` (s).
    pub min_ttc: Option<f64>,
    /// Steps with `v > 0.5 m/s`.
    pub moving_steps: u64,
    /// Moving steps with a time gap below [`ISO_MIN_TIME_GAP`].
    pub below_iso_time_gap: u64,
    /// Steps with `v >` [`TRAILING_MIN_SPEED`] (0 when read from a report written before it).
    #[serde(default)]
    pub fast_steps: u64,
    /// Fast steps with a time gap of [`TRAILING_TIME_GAP`] or more.
    #[serde(default)]
    pub trailing_steps: u64,
}

impl SafetyMetrics {
    /// The share of moving steps below the ISO time gap (%); 0 without a moving step.
    pub fn below_iso_pct(&self) -> f64 {
        if self.moving_steps == 0 { 0.0 } else { 100.0 * self.below_iso_time_gap as f64 / self.moving_steps as f64 }
    }

    /// The share of fast steps trailing far behind (%); 0 without a fast step.
    pub fn trailing_pct(&self) -> f64 {
        if self.fast_steps == 0 { 0.0 } else { 100.0 * self.trailing_steps as f64 / self.fast_steps as f64 }
    }
}

/// A streaming accumulator of [`SafetyMetrics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyAccumulator {
    m: SafetyMetrics,
    last_gap: f64,
}

impl SafetyAccumulator {
    /// An accumulator for a run that starts at the gap `initial_gap` (m).
    pub const fn new(initial_gap: f32) -> Self {
        SafetyAccumulator {
            m: SafetyMetrics {
                steps: 0,
                collision_events: 0,
                contact_steps: 0,
                max_impact_speed: 0.0,
                closest_gap: f64::INFINITY,
                min_time_gap: None,
                min_ttc: None,
                moving_steps: 0,
                below_iso_time_gap: 0,
                fast_steps: 0,
                trailing_steps: 0,
            },
            last_gap: initial_gap as f64,
        }
    }

    /// Adds one step; returns whether it is a collision event.
    pub fn push(&mut self, r: &StepRecord) -> bool {
        let (v, v_lead, d) = (r.v as f64, r.v_lead as f64, r.d as f64);
        let m = &mut self.m;
        m.steps += 1;
        m.closest_gap = libm::fmin(m.closest_gap, d);
        let event = d <= 0.0 && self.last_gap > 0.0;
        self.last_gap = d;
        if event {
            m.collision_events += 1;
            m.max_impact_speed = libm::fmax(m.max_impact_speed, v - v_lead);
        }
        m.contact_steps += u64::from(d <= 0.0);
        if v > TIME_GAP_MIN_SPEED {
            let gap = d / v;
            m.moving_steps += 1;
            m.below_iso_time_gap += u64::from(gap < ISO_MIN_TIME_GAP);
            m.min_time_gap = Some(m.min_time_gap.map_or(gap, |g| libm::fmin(g, gap)));
        }
        if v > TRAILING_MIN_SPEED {
            m.fast_steps += 1;
            m.trailing_steps += u64::from(d >= TRAILING_TIME_GAP * v);
        }
        if v > v_lead && d > 0.0 {
            let ttc = d / (v - v_lead);
            m.min_ttc = Some(m.min_ttc.map_or(ttc, |t| libm::fmin(t, ttc)));
        }
        event
    }

    /// Records that the gap was set to `gap` between two steps (a cut-in or cut-out): the next
    /// step's collision event is judged against it.
    pub fn gap_changed(&mut self, gap: f32) {
        self.last_gap = gap as f64;
    }

    /// The metrics so far (`closest_gap` is the starting gap before any step).
    pub fn finish(&self) -> SafetyMetrics {
        let mut m = self.m;
        if m.steps == 0 {
            m.closest_gap = self.last_gap;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(v: f32, v_lead: f32, d: f32) -> StepRecord {
        StepRecord { v, v_lead, d, ..StepRecord::default() }
    }

    #[test]
    fn every_key_on_a_hand_computed_sequence() {
        let mut acc = SafetyAccumulator::new(10.0);
        // closing at 2 m/s with 8 m: ttc 4 s, time gap 8/10
        assert!(!acc.push(&rec(10.0, 8.0, 8.0)));
        // contact at 3 m/s closing: an event
        assert!(acc.push(&rec(9.0, 6.0, -1.0)));
        // still in contact: no new event
        assert!(!acc.push(&rec(5.0, 6.0, -0.5)));
        // reopened, then a second event
        assert!(!acc.push(&rec(4.0, 6.0, 1.5)));
        assert!(acc.push(&rec(5.0, 4.0, 0.0)));
        // standing: no time gap
        assert!(!acc.push(&rec(0.4, 0.0, 3.0)));
        let m = acc.finish();
        assert_eq!((m.steps, m.collision_events, m.contact_steps), (6, 2, 3));
        assert_eq!(m.max_impact_speed, 3.0);
        assert_eq!(m.closest_gap, -1.0);
        assert_eq!(m.min_time_gap, Some(-1.0 / 9.0));
        // ttc over closing steps with d > 0: 8/2 = 4 and 3/0.4 = 7.5
        assert_eq!(m.min_ttc, Some(4.0));
        // moving steps: all but the last; below 0.8 s: 0.8 is not below, the rest are
        assert_eq!((m.moving_steps, m.below_iso_time_gap), (5, 4));
        assert_eq!(m.below_iso_pct(), 80.0);
        // fast steps (above 5 m/s): the first two; none at a time gap of 3 s or more
        assert_eq!((m.fast_steps, m.trailing_steps, m.trailing_pct()), (2, 0, 0.0));
    }

    #[test]
    fn trailing_counts_fast_steps_three_seconds_or_more_behind() {
        let mut acc = SafetyAccumulator::new(17.5);
        // 3 s exactly at 10 m/s trails; 2.9 s does not; 5 m/s is not fast, whatever the gap.
        for (v, d) in [(10.0, 30.0), (10.0, 29.0), (5.0, 100.0), (20.0, 61.0)] {
            acc.push(&rec(v, v, d));
        }
        let m = acc.finish();
        assert_eq!((m.fast_steps, m.trailing_steps), (3, 2));
        assert!((m.trailing_pct() - 200.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_cut_in_resets_the_gap_the_next_event_is_judged_against() {
        let mut acc = SafetyAccumulator::new(20.0);
        acc.push(&rec(10.0, 10.0, -2.0));
        // A vehicle ahead at 5 m after contact: the next contact is a new event.
        acc.gap_changed(5.0);
        assert!(acc.push(&rec(10.0, 4.0, -1.0)));
        assert_eq!(acc.finish().collision_events, 2);
        // Empty: the starting gap, no event, no time gap.
        let m = SafetyAccumulator::new(17.5).finish();
        assert_eq!((m.closest_gap, m.collision_events, m.min_time_gap, m.below_iso_pct()), (17.5, 0, None, 0.0));
    }
}
