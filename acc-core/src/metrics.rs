//! Streaming metrics (docs/SEMANTICS.md §9), accumulated in `f64` without allocation.
//!
//! Over the steps `k` of a segment, with `e_k = v_k - v_lead,k`:
//!
//! | key | definition |
//! |---|---|
//! | `avg_reward` | mean of `r_k` |
//! | `mae` | mean `|e_k|` |
//! | `rmse` | `sqrt(mean e_k²)` |
//! | `r2` | `1 - Σe_k² / Σ(v_lead,k - mean v_lead)²`; `None` when the lead speed is constant |
//! | `mean_distance`, `min_distance`, `max_distance` | of `d_k` |
//! | `safe_zone_pct` | `100 ·` share of steps with `5 ≤ d_k ≤ 30` |
//! | `mean_jerk` | mean of `jerk_k` (signed; what the paper's tables print) |
//! | `mean_abs_jerk` | mean `|jerk_k|` (the paper's written definition) |
//! | `max_abs_jerk` | max `|jerk_k|` |
//! | `jerk_var` | population variance (divide by N) of `jerk_k` |
//! | `collisions` | count of steps with `d_k ≤ 0` |
//! | `min_time_gap` | min `d_k / v_k` over steps with `v_k > 0.1` (s); `None` if there is none |
//!
//! Variances use Welford's update, so long segments lose no precision.

use core::fmt;

use crate::{dynamics::StepRecord, profile::PROFILE_LEN, reward};

/// Speeds at or below this (m/s) are left out of the time gap.
pub const TIME_GAP_MIN_SPEED: f64 = 0.1;

/// The metrics of one segment.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Metrics {
    /// Steps in the segment.
    pub steps: u64,
    /// Mean step reward.
    pub avg_reward: f64,
    /// Mean absolute speed error (m/s).
    pub mae: f64,
    /// Root-mean-square speed error (m/s).
    pub rmse: f64,
    /// Coefficient of determination of ego speed against lead speed.
    pub r2: Option<f64>,
    /// Mean gap (m).
    pub mean_distance: f64,
    /// Smallest gap (m).
    pub min_distance: f64,
    /// Largest gap (m).
    pub max_distance: f64,
    /// Percentage of steps inside the safe zone `[5, 30]` m.
    pub safe_zone_pct: f64,
    /// Mean signed jerk (m/s³).
    pub mean_jerk: f64,
    /// Mean absolute jerk (m/s³).
    pub mean_abs_jerk: f64,
    /// Largest absolute jerk (m/s³).
    pub max_abs_jerk: f64,
    /// Population variance of the jerk ((m/s³)²).
    pub jerk_var: f64,
    /// Steps with `d ≤ 0`.
    pub collisions: u64,
    /// Smallest time gap `d / v` over steps with `v > 0.1` m/s (s).
    pub min_time_gap: Option<f64>,
}

impl Metrics {
    /// Steps outside the safe zone `[5, 30]` m: the count behind `safe_zone_pct` (exact, as
    /// the share was computed from it).
    pub fn steps_outside_safe_zone(&self) -> u64 {
        self.steps - libm::round(self.safe_zone_pct / 100.0 * self.steps as f64) as u64
    }
}

/// A streaming accumulator of [`Metrics`] for one segment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Accumulator {
    n: u64,
    sum_reward: f64,
    sum_abs_e: f64,
    sum_e2: f64,
    lead_mean: f64,
    lead_m2: f64,
    sum_d: f64,
    min_d: f64,
    max_d: f64,
    safe: u64,
    jerk_mean: f64,
    jerk_m2: f64,
    sum_abs_jerk: f64,
    max_abs_jerk: f64,
    collisions: u64,
    min_time_gap: Option<f64>,
}

impl Accumulator {
    /// An empty accumulator.
    pub const fn new() -> Self {
        Accumulator {
            n: 0,
            sum_reward: 0.0,
            sum_abs_e: 0.0,
            sum_e2: 0.0,
            lead_mean: 0.0,
            lead_m2: 0.0,
            sum_d: 0.0,
            min_d: f64::INFINITY,
            max_d: f64::NEG_INFINITY,
            safe: 0,
            jerk_mean: 0.0,
            jerk_m2: 0.0,
            sum_abs_jerk: 0.0,
            max_abs_jerk: 0.0,
            collisions: 0,
            min_time_gap: None,
        }
    }

    /// Adds one step.
    pub fn push(&mut self, r: &StepRecord) {
        let (v, v_lead, d, jerk) = (r.v as f64, r.v_lead as f64, r.d as f64, r.jerk as f64);
        self.n += 1;
        let n = self.n as f64;
        let e = v - v_lead;
        self.sum_reward += r.reward as f64;
        self.sum_abs_e += libm::fabs(e);
        self.sum_e2 += e * e;
        let dl = v_lead - self.lead_mean;
        self.lead_mean += dl / n;
        self.lead_m2 += dl * (v_lead - self.lead_mean);
        self.sum_d += d;
        self.min_d = libm::fmin(self.min_d, d);
        self.max_d = libm::fmax(self.max_d, d);
        self.safe += u64::from(reward::in_safe_zone(r.d));
        let dj = jerk - self.jerk_mean;
        self.jerk_mean += dj / n;
        self.jerk_m2 += dj * (jerk - self.jerk_mean);
        self.sum_abs_jerk += libm::fabs(jerk);
        self.max_abs_jerk = libm::fmax(self.max_abs_jerk, libm::fabs(jerk));
        self.collisions += u64::from(r.d <= 0.0);
        if v > TIME_GAP_MIN_SPEED {
            let gap = d / v;
            self.min_time_gap = Some(self.min_time_gap.map_or(gap, |g| libm::fmin(g, gap)));
        }
    }

    /// Steps pushed so far.
    pub fn steps(&self) -> u64 {
        self.n
    }

    /// The metrics of the steps pushed so far. An empty segment gives zeros and `None`s.
    pub fn finish(&self) -> Metrics {
        if self.n == 0 {
            return Metrics::default();
        }
        let n = self.n as f64;
        Metrics {
            steps: self.n,
            avg_reward: self.sum_reward / n,
            mae: self.sum_abs_e / n,
            rmse: libm::sqrt(self.sum_e2 / n),
            r2: (self.lead_m2 > 0.0).then(|| 1.0 - self.sum_e2 / self.lead_m2),
            mean_distance: self.sum_d / n,
            min_distance: self.min_d,
            max_distance: self.max_d,
            safe_zone_pct: 100.0 * self.safe as f64 / n,
            mean_jerk: self.jerk_mean,
            mean_abs_jerk: self.sum_abs_jerk / n,
            max_abs_jerk: self.max_abs_jerk,
            jerk_var: self.jerk_m2 / n,
            collisions: self.collisions,
            min_time_gap: self.min_time_gap,
        }
    }
}

/// A segment of the test sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Segment {
    /// Steps of the easy profile (0–1199 on the generated sequence).
    Easy,
    /// Steps of the medium profile (1200–2399).
    Medium,
    /// Steps of the difficult profile (2400–3599).
    Difficult,
    /// All steps.
    Overall,
}

impl Segment {
    /// The four segments in report order.
    pub const ALL: [Segment; 4] = [Segment::Easy, Segment::Medium, Segment::Difficult, Segment::Overall];

    /// The key used in `metrics.json` and `trajectory.csv`.
    pub const fn name(self) -> &'static str {
        match self {
            Segment::Easy => "easy",
            Segment::Medium => "medium",
            Segment::Difficult => "difficult",
            Segment::Overall => "overall",
        }
    }
}

impl fmt::Display for Segment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Metrics of the test sequence: one accumulator per level segment and one overall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentedAccumulator {
    ends: [u64; 3],
    k: u64,
    segments: [Accumulator; 4],
}

impl Default for SegmentedAccumulator {
    fn default() -> Self {
        Self::new()
    }
}

impl SegmentedAccumulator {
    /// For the generated test sequence: three segments of 1200 steps.
    pub const fn new() -> Self {
        Self::with_lengths([PROFILE_LEN; 3])
    }

    /// For a test sequence made of level profiles of the given lengths (easy, medium,
    /// difficult). Steps past the last segment count in the last segment and overall.
    pub const fn with_lengths(lengths: [usize; 3]) -> Self {
        let e0 = lengths[0] as u64;
        let e1 = e0 + lengths[1] as u64;
        let e2 = e1 + lengths[2] as u64;
        SegmentedAccumulator { ends: [e0, e1, e2], k: 0, segments: [Accumulator::new(); 4] }
    }

    /// The segment that step `k` (0-based) falls into.
    pub fn segment_of(&self, k: u64) -> Segment {
        if k < self.ends[0] {
            Segment::Easy
        } else if k < self.ends[1] {
            Segment::Medium
        } else {
            Segment::Difficult
        }
    }

    /// Adds the next step; returns the segment it was counted in.
    pub fn push(&mut self, record: StepRecord) -> Segment {
        let seg = self.segment_of(self.k);
        self.k += 1;
        let [easy, medium, difficult, overall] = &mut self.segments;
        match seg {
            Segment::Easy => easy.push(&record),
            Segment::Medium => medium.push(&record),
            _ => difficult.push(&record),
        }
        overall.push(&record);
        seg
    }

    /// The accumulator of one segment.
    pub fn segment(&self, s: Segment) -> &Accumulator {
        let [easy, medium, difficult, overall] = &self.segments;
        match s {
            Segment::Easy => easy,
            Segment::Medium => medium,
            Segment::Difficult => difficult,
            Segment::Overall => overall,
        }
    }

    /// The overall accumulator.
    pub fn overall(&self) -> &Accumulator {
        self.segment(Segment::Overall)
    }

    /// Metrics of all four segments, in [`Segment::ALL`] order.
    pub fn finish(&self) -> [(Segment, Metrics); 4] {
        Segment::ALL.map(|s| (s, self.segment(s).finish()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(v: f32, v_lead: f32, d: f32, jerk: f32, reward: f32) -> StepRecord {
        StepRecord { v, v_lead, d, a: 0.0, jerk, reward }
    }

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }

    #[test]
    fn every_key_on_a_hand_computed_sequence() {
        // e = [1, -1, 2, 0]; lead = [10, 12, 10, 12] (mean 11, SS 4); d = [10, 4, 31, 0]
        // jerk = [1, -2, 3, 0]; reward = [-1, -2, -3, -4]; v = [11, 11, 12, 12]
        let steps = [
            rec(11.0, 10.0, 10.0, 1.0, -1.0),
            rec(11.0, 12.0, 4.0, -2.0, -2.0),
            rec(12.0, 10.0, 31.0, 3.0, -3.0),
            rec(12.0, 12.0, 0.0, 0.0, -4.0),
        ];
        let mut acc = Accumulator::new();
        steps.iter().for_each(|s| acc.push(s));
        let m = acc.finish();
        assert_eq!(m.steps, 4);
        close(m.avg_reward, -2.5);
        close(m.mae, 1.0);
        close(m.rmse, (6.0f64 / 4.0).sqrt());
        close(m.r2.unwrap(), 1.0 - 6.0 / 4.0);
        close(m.mean_distance, 45.0 / 4.0);
        close(m.min_distance, 0.0);
        close(m.max_distance, 31.0);
        close(m.safe_zone_pct, 25.0);
        close(m.mean_jerk, 0.5);
        close(m.mean_abs_jerk, 1.5);
        close(m.max_abs_jerk, 3.0);
        // jerk mean 0.5; deviations 0.5, -2.5, 2.5, -0.5 -> squares 0.25+6.25+6.25+0.25 = 13
        close(m.jerk_var, 13.0 / 4.0);
        assert_eq!(m.collisions, 1);
        close(m.min_time_gap.unwrap(), 0.0);
    }

    #[test]
    fn undefined_keys_are_none() {
        let mut acc = Accumulator::new();
        acc.push(&rec(0.0, 5.0, 10.0, 0.0, 0.0));
        acc.push(&rec(0.09, 5.0, 10.0, 0.0, 0.0));
        let m = acc.finish();
        assert_eq!(m.r2, None, "constant lead speed");
        assert_eq!(m.min_time_gap, None, "no step with v > 0.1");
        assert_eq!(Accumulator::new().finish(), Metrics::default());
    }

    #[test]
    fn safe_zone_edges_count() {
        let mut acc = Accumulator::new();
        for d in [5.0, 30.0, 4.999, 30.001] {
            acc.push(&rec(10.0, 10.0, d, 0.0, 0.0));
        }
        close(acc.finish().safe_zone_pct, 50.0);
        assert_eq!(acc.finish().steps_outside_safe_zone(), 2);
        // The count survives the share for a sequence's length (the zone's share of 3,600 steps).
        let mut acc = Accumulator::new();
        for k in 0..3600 {
            acc.push(&rec(10.0, 10.0, if k % 900 == 0 { 31.0 } else { 17.5 }, 0.0, 0.0));
        }
        assert_eq!(acc.finish().steps_outside_safe_zone(), 4);
        assert_eq!(Metrics::default().steps_outside_safe_zone(), 0);
    }

    #[test]
    fn segment_boundaries() {
        let mut m = SegmentedAccumulator::with_lengths([2, 3, 1]);
        let mut segs = [Segment::Overall; 7];
        for (k, s) in segs.iter_mut().enumerate() {
            *s = m.push(rec(k as f32, 0.0, 10.0, 0.0, -(k as f32)));
        }
        use Segment::*;
        assert_eq!(segs, [Easy, Easy, Medium, Medium, Medium, Difficult, Difficult]);
        assert_eq!(m.segment(Easy).steps(), 2);
        assert_eq!(m.segment(Medium).steps(), 3);
        assert_eq!(m.segment(Difficult).steps(), 2);
        assert_eq!(m.overall().steps(), 7);
        close(m.segment(Easy).finish().avg_reward, -0.5);
        close(m.segment(Medium).finish().avg_reward, -3.0);
        close(m.overall().finish().avg_reward, -3.0);

        let d = SegmentedAccumulator::new();
        assert_eq!(d.segment_of(1199), Easy);
        assert_eq!(d.segment_of(1200), Medium);
        assert_eq!(d.segment_of(2399), Medium);
        assert_eq!(d.segment_of(2400), Difficult);
        assert_eq!(d.segment_of(3599), Difficult);
    }
}
