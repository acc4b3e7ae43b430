//! The safety envelope: a small, verifiable rule applied after the learned policy that bounds
//! what it may command, from the (guarded) gap, ego speed and lead speed. The simplex
//! architecture's safety controller, in integers (sensor units: mm, mm/s, mm/s²).
//!
//! With closing speed `Δv = v − v_lead > 0` and gap `d`, braking at `a_req` sheds `Δv` over a
//! distance `Δv² / (2 a_req)` (the plant integrates exactly the command; the discrete step sheds
//! it in slightly less). To keep [`Envelope::stop_gap_mm`] of gap left, the braking needed is
//!
//! ```text
//! a_req = Δv² / (2 (d − stop_gap))
//! ```
//!
//! The envelope's bound on the command is then, in order:
//!
//! 1. **critical region**: closing with `d ≤ stop_gap`, or `a_req ≥ max_brake`: full braking,
//!    `−max_brake`;
//! 2. **braking needed**: closing with `a_req ≥ trigger`: at most `−a_req`;
//! 3. **no acceleration towards a close lead**: `d < min_gap` and not opening (`Δv ≥ 0`): at most 0;
//! 4. otherwise the plant's own limit, `+2000`.
//!
//! The command sent is `min(policy's command, bound)`: the envelope only ever brakes harder than
//! the policy, never less, and the result stays in `[−2000, 2000]`. Below `trigger` the policy
//! is left alone, so that on clean data (where closing is slow) it rarely intervenes.

use crate::dynamics::A_MAX;

/// The plant's acceleration limit in mm/s².
const A_MAX_MM: i32 = A_MAX as i32 * 1000;

/// [`Envelope::required_brake`]'s cap (mm/s²): above the plant's 2,000 and any
/// [`Envelope::max_brake_mm_s2`], so every decision that depends on the value sees it exactly.
pub const BRAKE_CAP_MM_S2: i32 = 2047;

/// The envelope's parameters: part of a controller's deployment configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Envelope {
    /// Gap below which the controller never accelerates towards a lead that is not pulling away
    /// (mm). Default 5 m: the safe zone's lower edge.
    pub min_gap_mm: i32,
    /// Gap that braking must leave (mm); closing at or below it is the critical region. Default 2 m.
    pub stop_gap_mm: i32,
    /// Required deceleration from which the envelope caps the command (mm/s²). Default 1 m/s²:
    /// half the plant's braking authority.
    pub trigger_mm_s2: i32,
    /// Full braking authority (mm/s²). Default 2 m/s², the plant's limit.
    pub max_brake_mm_s2: i32,
}

impl Default for Envelope {
    fn default() -> Self {
        Envelope::DEFAULT
    }
}

impl Envelope {
    /// The deployed defaults (see each field).
    pub const DEFAULT: Envelope =
        Envelope { min_gap_mm: 5_000, stop_gap_mm: 2_000, trigger_mm_s2: 1_000, max_brake_mm_s2: A_MAX_MM };

    /// The braking needed (mm/s², ≥ 0) to shed the closing speed `v − v_lead` before the gap
    /// falls to [`Envelope::stop_gap_mm`], `⌊(v − v_lead)² / (2·room)⌋` capped at
    /// [`BRAKE_CAP_MM_S2`]; `None` in the critical region (no gap left to brake in). 0 when not
    /// closing.
    pub fn required_brake(&self, v: i32, v_lead: i32, d: i32) -> Option<i32> {
        // Saturated at 2^31 mm/s so that its square fits an i64; any closing speed near that
        // (2,000 km/s) needs full braking anyway.
        let closing = (v as i64 - v_lead as i64).min(1 << 31);
        if closing <= 0 {
            return Some(0);
        }
        let room = d as i64 - self.stop_gap_mm as i64;
        if room <= 0 {
            return None;
        }
        // closing ≤ 2^31 and 1 ≤ room < 2^33: num ≤ 2^62, den < 2^34, cap · den < 2^45.
        let (num, den) = (closing * closing, 2 * room);
        if num >= BRAKE_CAP_MM_S2 as i64 * den {
            return Some(BRAKE_CAP_MM_S2);
        }
        // Now ⌊num / den⌋ < 2^11: restoring division, eleven quotient bits, shifts and
        // subtractions only (a core without a divider would otherwise link a 64-bit division
        // routine of ≈ 900 bytes). `den << 10 < 2^44`.
        let (mut rem, mut q, mut step) = (num, 0i32, den << 10);
        for bit in (0..11).rev() {
            if rem >= step {
                rem -= step;
                q |= 1 << bit;
            }
            step >>= 1;
        }
        Some(q)
    }

    /// The largest command (mm/s²) the envelope allows in this state, in `[−max_brake, 2000]`.
    pub fn bound(&self, v: i32, v_lead: i32, d: i32) -> i32 {
        let max_brake = self.max_brake_mm_s2.clamp(0, A_MAX_MM);
        // Rules 1 and 2 are for closing only: a zero or negative `max_brake` or `trigger` must
        // not turn "no braking needed" (0) into a cap.
        let closing = v > v_lead;
        match self.required_brake(v, v_lead, d) {
            None => -max_brake,
            Some(req) if closing && req >= max_brake => -max_brake,
            Some(req) if closing && req >= self.trigger_mm_s2 => -req,
            Some(_) if d < self.min_gap_mm && v >= v_lead => 0,
            Some(_) => A_MAX_MM,
        }
    }

    /// The command to send: `min(a, bound)`, within `[−2000, 2000]`; and whether the envelope
    /// changed it.
    pub fn apply(&self, a: i32, v: i32, v_lead: i32, d: i32) -> (i32, bool) {
        let a = a.clamp(-A_MAX_MM, A_MAX_MM);
        let b = self.bound(v, v_lead, d);
        if b < a { (b, true) } else { (a, false) }
    }

    /// The same rule on a float command and a plant observation `[v, v_lead, d]` (SI units), for
    /// the host's float evaluation: the observation is converted to sensor units as the firmware
    /// does ([`crate::guard::to_milli`]) and the integer bound is applied. A non-finite reading
    /// leaves the command to the plant's own limits.
    pub fn apply_si(&self, a: f32, obs: &[f32; 3]) -> f32 {
        let [v, v_lead, d] = obs.map(crate::guard::to_milli);
        match (v, v_lead, d) {
            (Some(v), Some(v_lead), Some(d)) => libm::fminf(a, self.bound(v, v_lead, d) as f32 / 1000.0),
            _ => a,
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_division_free_brake_is_the_capped_quotient() {
        let e = Envelope::DEFAULT;
        let mut st = 0x1357_9bdfu32;
        let mut next = || {
            st ^= st << 13;
            st ^= st >> 17;
            st ^= st << 5;
            st
        };
        let mut cases = edge_cases();
        for _ in 0..20_000 {
            let v = (next() % 80_000) as i32;
            let v_lead = (next() % 80_000) as i32;
            let d = (next() % 260_000) as i32;
            cases.push((v, v_lead, d));
        }
        for (v, v_lead, d) in cases {
            let closing = (v as i64 - v_lead as i64).min(1 << 31);
            let room = d as i64 - e.stop_gap_mm as i64;
            let exact = if closing <= 0 {
                Some(0)
            } else if room <= 0 {
                None
            } else {
                Some((closing * closing / (2 * room)).min(BRAKE_CAP_MM_S2 as i64) as i32)
            };
            assert_eq!(e.required_brake(v, v_lead, d), exact, "v {v}, v_lead {v_lead}, d {d}");
        }
    }

    /// The edges: quotients at and around the cap, the smallest room, extreme readings.
    fn edge_cases() -> std::vec::Vec<(i32, i32, i32)> {
        let mut c = std::vec![(i32::MAX, i32::MIN, i32::MAX), (i32::MAX, 0, 2_001), (1, 0, 2_001), (0, 0, 0)];
        // closing² / (2·room) = 2047 and 2046 exactly, and just below/above
        for q in [2046i64, 2047, 2048] {
            let room = 10_000i64;
            let closing = libm::sqrt((q * 2 * room) as f64) as i64;
            for dc in -1..=1 {
                c.push(((closing + dc) as i32, 0, (room + 2_000) as i32));
            }
        }
        c
    }

    use super::*;

    const E: Envelope = Envelope::DEFAULT;

    #[test]
    fn the_rules_by_hand() {
        // Not closing, far: the policy is free.
        assert_eq!(E.bound(10_000, 10_000, 20_000), 2_000);
        // Closing at 3 m/s with 20 m: a_req = 9e6 / (2 · 18_000) = 250 mm/s² < trigger: free.
        assert_eq!(E.bound(13_000, 10_000, 20_000), 2_000);
        // Closing at 6 m/s with 12 m: a_req = 36e6 / 20_000 = 1_800: capped at −1.8 m/s².
        assert_eq!(E.bound(16_000, 10_000, 12_000), -1_800);
        // Closing at 8 m/s with 12 m: a_req = 3_200 ≥ 2_000: full braking.
        assert_eq!(E.bound(18_000, 10_000, 12_000), -2_000);
        // Closing inside the stop gap: full braking.
        assert_eq!(E.bound(10_001, 10_000, 2_000), -2_000);
        assert_eq!(E.bound(10_001, 10_000, -50_000), -2_000);
        // Close but slowly closing or level: no acceleration.
        assert_eq!(E.bound(10_000, 10_000, 4_000), 0);
        assert_eq!(E.bound(10_500, 10_000, 4_999), 0);
        // Close but opening: free.
        assert_eq!(E.bound(9_000, 10_000, 3_000), 2_000);
        // apply never raises a command, and says when it lowers one.
        assert_eq!(E.apply(1_500, 16_000, 10_000, 12_000), (-1_800, true));
        assert_eq!(E.apply(-2_000, 16_000, 10_000, 12_000), (-2_000, false));
        assert_eq!(E.apply(5_000, 10_000, 10_000, 20_000), (2_000, false));
        assert_eq!(E.apply_si(1.5, &[16.0, 10.0, 12.0]), -1.8);
        assert_eq!(E.apply_si(1.5, &[f32::NAN, 10.0, 12.0]), 1.5);
        // Braking rules apply only when closing, whatever the thresholds: with no braking
        // authority and no trigger, an opening lead far ahead still leaves the policy free (the
        // envelope oracle found these returning 0).
        let degenerate = Envelope { trigger_mm_s2: 0, max_brake_mm_s2: 0, ..E };
        assert_eq!(degenerate.bound(9_000, 10_000, 50_000), 2_000);
        assert_eq!(Envelope { trigger_mm_s2: -5, ..E }.bound(10_000, 10_000, 50_000), 2_000);
    }

    #[test]
    fn exhaustive_sweep_over_a_coarse_integer_grid() {
        // Speeds 0..70 m/s and gaps −10..250 m in 1 m/s and 1 m steps, commands −2..2 m/s² in
        // 0.25 m/s² steps and far beyond: the bound's three properties hold everywhere.
        let commands: Vec<i32> = (-8..=8).map(|k| k * 250).chain([i32::MIN, -5_000, 5_000, i32::MAX]).collect();
        for v in (0..=70_000).step_by(1_000) {
            for v_lead in (0..=70_000).step_by(1_000) {
                for d in (-10_000..=250_000).step_by(1_000) {
                    let critical = v > v_lead && E.required_brake(v, v_lead, d).is_none_or(|r| r >= 2_000);
                    for &a in &commands {
                        let (out, _) = E.apply(a, v, v_lead, d);
                        assert!((-2_000..=2_000).contains(&out), "{out} at {v} {v_lead} {d} {a}");
                        assert!(out <= a.clamp(-2_000, 2_000), "raised {a} to {out} at {v} {v_lead} {d}");
                        if critical {
                            assert_eq!(out, -2_000, "no full braking at {v} {v_lead} {d}");
                        }
                    }
                }
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn bounds_hold_for_every_input(v: i32, v_lead: i32, d: i32, a: i32) {
            let (out, changed) = E.apply(a, v, v_lead, d);
            proptest::prop_assert!((-2_000..=2_000).contains(&out));
            proptest::prop_assert!(out <= a.clamp(-2_000, 2_000));
            proptest::prop_assert_eq!(changed, out != a.clamp(-2_000, 2_000));
            if v > v_lead && E.required_brake(v, v_lead, d).is_none_or(|r| r >= 2_000) {
                proptest::prop_assert_eq!(out, -2_000);
            }
        }
    }
}
