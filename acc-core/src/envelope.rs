//! The safety envelope: a small, verifiable rule applied after the learned policy that bounds
//! what it may command, from the (guarded) gap, ego speed and lead speed, so that no lead within
//! a declared contract can force a collision. The simplex architecture's safety controller, in
//! integers (sensor units: mm, mm/s, mm/s²); docs/SEMANTICS.md §8 has the contract and the proof.
//!
//! The plant steps with `dt = 1 s`: `v ← max(0, v + a)`, then `d ← d + u − v`, where `u` is the
//! lead's speed during the step; the reading after the step is `[v, u, d]`. The **contract**: from
//! its reading, the lead covers at least what a lead from the reading less an allowance `J`
//! ([`Envelope::lead_speed_allowance_mm_s`]) braking at `b_L` ([`Envelope::lead_brake_mm_s2`])
//! every step covers (a lead whose speed falls by at most `b_L` per step always does).
//!
//! A vehicle whose speed in the step just taken was `x` and that brakes at `b` from now on covers,
//! in all the steps to come, the [`braking_distance`]
//!
//! ```text
//! D_b(x) = Σ_{i ≥ 1} max(0, x − i·b)
//! ```
//!
//! A command `a` is **certified** when, with the ego's next speed `x' = max(0, v + a)` followed by
//! braking at `β = min(max_brake, b_L)` and the worst lead the contract allows (the speed
//! `y = max(0, v_lead − J)` falling by `b_L` every step), every future gap stays above the
//! standstill gap `g₀` ([`Envelope::standstill_gap_mm`]). With `u₀ = max(0, y − b_L)` (the worst
//! lead's next speed), that is exactly
//!
//! ```text
//! d + u₀ − x' > g₀    and    d + D_{b_L}(y) − x' − D_β(x') > g₀
//! ```
//!
//! the gap after the next step and the gap once both have stopped: because the ego sheds speed no
//! faster than the lead, the gap either only falls (ego faster) or rises and then falls, so one of
//! the two is the smallest future gap. Both sides fall as `a` grows, so the envelope's bound is the
//! largest certified command, found by inverting the piecewise-linear `x + D_β(x)` (a loop over its
//! segments, one division); when no command is certified, full braking. The command sent is
//! `min(policy's command, bound)`: the envelope only ever brakes harder than the policy, never
//! less, and the result stays in `[−max_brake, 2000]`.
//!
//! Why that is enough (§8 writes it out): while the contract holds, a certified step followed by
//! braking never closes the gap to `g₀`, and when nothing is certified full braking stays behind
//! the last certified rollout, so the gap stays above `g₀` at every step after the first certified
//! one, whatever the policy commands. For a lead that brakes at most `b_L` per step from its exact
//! reading the certificate is also inductive: braking stays certified into the next step.
//!
//! Beyond the contract: when the lead speed read falls by more than `b_L` in a step (or, with
//! [`Envelope::lead_brake_window`] 2, by more than `b_L` a step over two steps), the certificate
//! takes that drop as the worst lead's braking, and the hardest such drop for as long as the
//! readings keep falling faster than `b_L`, so that reading noise does not ease the answer
//! halfway through a hard brake ([`Watch`] keeps the readings before and the drop it holds). The
//! bound can only fall by it, so nothing above changes; and a lead braking harder than the
//! contract is answered, from the reading that shows it, by full braking whenever nothing slower
//! is certified against it, which makes the impact speed of a collision no command could avoid
//! the least that braking from that reading on reaches. A reading that spikes (moves by more than the contract's
//! braking and back in consecutive steps: [`Envelope::jumpy_spike_mm_s`]) carries noise: for a
//! while after one, window 1 measures over two steps, so that a lead speed jumping down for one
//! step is not answered as a hard brake. Two readings into a steady brake both windows see the
//! same drop, so this only delays the answer to the first reading of a hard brake that comes
//! while the readings count as jumpy.

use crate::dynamics::A_MAX;

/// The plant's acceleration limit in mm/s².
const A_MAX_MM: i32 = A_MAX as i32 * 1000;

/// The smallest braking rate (mm/s²) the envelope computes with: a parameter below it is taken
/// as it, so that every distance stays within `i32` (a contract lead that never slows has no
/// bounded braking distance).
pub const MIN_BRAKE_MM_S2: i32 = 100;

/// Gaps (mm) are saturated to `±GAP_LIMIT_MM` before the arithmetic (2^30 mm, far beyond any
/// radar; a power of two, one instruction on a Cortex-M).
const GAP_LIMIT_MM: i32 = 1 << 30;

/// Speeds (mm/s) are saturated to `[0, SPEED_LIMIT_MM]` before the arithmetic: 2^17 mm/s
/// (131 m/s), above the guard's [`crate::guard::SPEED_MAX_MM`], so every speed the guard passes is taken as it
/// is, and every distance stays within `i32`.
pub const SPEED_LIMIT_MM: i32 = 1 << 17;

/// The largest standstill gap (mm) the envelope computes with.
const STANDSTILL_LIMIT_MM: i32 = 1_000_000;

/// The distance (mm) a vehicle covers in all the steps to come when its speed in the step just
/// taken was `speed` (mm/s) and it brakes at `brake` (mm/s² > 0) every step from now on:
/// `Σ_{i ≥ 1} max(0, speed − i·brake)`. With `n = ⌊speed / brake⌋` steps of motion that is
/// `n·speed − brake·n(n+1)/2`.
///
/// # Panics
///
/// If `brake ≤ 0` (the envelope passes at least [`MIN_BRAKE_MM_S2`]), or on `i32` overflow with
/// overflow checks on (not for speeds up to [`SPEED_LIMIT_MM`] plus the plant's 2 m/s and brakes
/// of at least [`MIN_BRAKE_MM_S2`]).
pub fn braking_distance(speed: i32, brake: i32) -> i32 {
    let speed = speed.max(0);
    let n = speed / brake;
    n * speed - brake * (n * (n + 1) / 2)
}

/// The envelope's parameters: part of a controller's deployment configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Envelope {
    /// The gap (mm) that full braking must leave behind the worst lead of the contract: the
    /// margin kept at standstill, and what covers the readings' rounding and small gap errors.
    /// Default 1.5 m. Taken in `[0, 1000 m]`.
    pub standstill_gap_mm: i32,
    /// The contract: how much the lead's speed may fall per step of 1 s (mm/s²). Default 2 m/s²,
    /// the ego's own braking authority. Taken as at least [`MIN_BRAKE_MM_S2`].
    pub lead_brake_mm_s2: i32,
    /// The ego's full braking authority (mm/s²). Default 2 m/s², the plant's limit. Taken in
    /// `[MIN_BRAKE_MM_S2, 2000]`.
    pub max_brake_mm_s2: i32,
    /// The contract's allowance on the lead speed (mm/s): the lead may from now on be this much
    /// slower than read before its braking counts (reading noise, a lead speed that jumps). Default
    /// 0.5 m/s. Taken in `[0, SPEED_LIMIT_MM]`.
    pub lead_speed_allowance_mm_s: i32,
    /// Over how many steps [`Watch`] measures the lead's braking from its readings, to answer a
    /// lead braking harder than the contract: 1 (default) takes one reading's drop, so a hard
    /// brake is answered at first sight, and so is a lead whose speed jumps down by more than
    /// `b_L` for one step; 2 takes the mean drop over two steps, which a single jump rarely
    /// moves past `b_L`, one step later against a hard brake; 0 never (the contract's braking
    /// only). Taken as at most 2. Window 1 measures over 2 while the readings are jumpy
    /// ([`Envelope::jumpy_spike_mm_s`]).
    pub lead_brake_window: u8,
    /// A lead speed read that moved by more than this in one step (mm/s) and back by more than
    /// this in the next, a spike up or down, marks the readings as jumpy: a vehicle does not brake
    /// and speed up (or the reverse) that hard in consecutive seconds, a reading with noise in it
    /// does, as the paper's lead speed (σ = 1 m/s a step on its difficult level) does often. For
    /// the next [`Envelope::jumpy_steps`] readings a [`Envelope::lead_brake_window`] of 1 measures
    /// over 2 steps, so that a single jump down is not answered as a hard brake. Default 2 m/s,
    /// the contract's braking. 0 or less: never.
    pub jumpy_spike_mm_s: i32,
    /// For how many readings after a spike ([`Envelope::jumpy_spike_mm_s`]) window 1 measures
    /// over 2 steps. Default 120 (2 minutes). 0: never.
    pub jumpy_steps: u8,
}

impl Default for Envelope {
    fn default() -> Self {
        Envelope::DEFAULT
    }
}

impl Envelope {
    /// The deployed defaults (see each field).
    pub const DEFAULT: Envelope = Envelope {
        standstill_gap_mm: 1500,
        lead_brake_mm_s2: 2_000,
        max_brake_mm_s2: A_MAX_MM,
        lead_speed_allowance_mm_s: 500,
        lead_brake_window: 1,
        jumpy_spike_mm_s: 2_000,
        jumpy_steps: 120,
    };

    /// The largest command (mm/s²) the envelope allows in this state, in `[−max_brake, 2000]`:
    /// the largest certified one, or full braking when none is. `lead_drop` is how far the lead
    /// speed read fell per step (mm/s a step; 0 or less when it did not; [`Watch`] measures it):
    /// when it fell by more than the contract's `b_L`, the certificate's worst lead brakes at that
    /// rate instead, so a lead seen braking harder than the contract is answered by full braking
    /// as soon as nothing slower is certified (the ego's own braking in the certificate stays the
    /// contract's). Speeds are taken in `[0, SPEED_LIMIT_MM]`, the gap in `±2^30 mm`. Never
    /// panics, for any input.
    pub fn bound(&self, v: i32, v_lead: i32, d: i32, lead_drop: i32) -> i32 {
        let g0 = self.standstill_gap_mm.clamp(0, STANDSTILL_LIMIT_MM);
        let contract = self.contract_brake();
        let full = self.max_brake_mm_s2.clamp(MIN_BRAKE_MM_S2, A_MAX_MM);
        // The ego's braking in the certificate: never harder than the contract lead's (see the
        // type's docs), and not raised by a harder lead, so a seen drop only ever lowers the bound.
        let brake = full.min(contract);
        let allowance = self.lead_speed_allowance_mm_s.clamp(0, SPEED_LIMIT_MM);
        let lead_brake = contract.max(lead_drop);
        let v = v.clamp(0, SPEED_LIMIT_MM);
        // The worst lead: speed `lead` now, `lead_next` (u₀) in the coming step, then braking.
        let lead = (v_lead.clamp(0, SPEED_LIMIT_MM) - allowance).max(0);
        let lead_next = (lead - lead_brake).max(0);
        let room = d.clamp(-GAP_LIMIT_MM, GAP_LIMIT_MM) - g0;
        // The ego's next speed `x` must keep both gaps above g₀: after the step, x < room + u₀
        // (C1); once both stand, x + D(x) < room + D_L(lead) = reach (C2).
        let reach = room + braking_distance(lead, lead_brake);
        let mut x = (v + A_MAX_MM).min(room + lead_next - 1);
        if x >= 0 && x + braking_distance(x, brake) >= reach {
            x = largest_below(reach, brake);
        }
        if x < 0 || x - v < -full { -full } else { x - v }
    }

    /// The contract's braking `b_L` as the envelope computes with it (mm/s², at least
    /// [`MIN_BRAKE_MM_S2`]).
    fn contract_brake(&self) -> i32 {
        self.lead_brake_mm_s2.max(MIN_BRAKE_MM_S2)
    }
}

/// The envelope at work: its parameters and what it keeps between steps: the lead speeds it took
/// in the last two, from which it sees a lead braking harder than the contract
/// ([`Envelope::bound`]'s `lead_drop`), the hardest such drop while the lead keeps braking that
/// hard, and how many more readings count as jumpy ([`Envelope::jumpy_spike_mm_s`]). The
/// firmware controller holds one; so does every host path that runs a controller behind the
/// envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Watch {
    /// The envelope's parameters.
    pub envelope: Envelope,
    /// The lead speeds (mm/s, saturated as the envelope takes it) of the step before and of the
    /// one before that; −1 before there were any (no drop, and no spike, from a missing reading).
    lead_before: [i32; 2],
    /// How many more readings window 1 measures over 2 steps.
    jumpy: u8,
    /// The hardest drop per step (mm/s) measured since the lead's readings began to fall faster
    /// than the contract, while they still do; 0 when they do not.
    hold: i32,
}

impl Watch {
    /// The envelope `envelope`, before its first step.
    pub const fn new(envelope: Envelope) -> Self {
        Watch { envelope, lead_before: [-1; 2], jumpy: 0, hold: 0 }
    }

    /// The bound ([`Envelope::bound`]) on the reading `[v, v_lead, d]`, with the lead's drop per
    /// step over the envelope's [`Envelope::lead_brake_window`] (2 for window 1 while the
    /// readings are jumpy), or the hardest since the drops passed the contract's `b_L` while they
    /// still do; remembers `v_lead`.
    pub fn bound(&mut self, v: i32, v_lead: i32, d: i32) -> i32 {
        let e = &self.envelope;
        let v_lead = v_lead.clamp(0, SPEED_LIMIT_MM);
        let [one, two] = self.lead_before;
        // The mean over two steps rounded down (a shift): only a drop over `b_L` counts.
        let drop = match (e.lead_brake_window, self.jumpy) {
            (0, _) => 0,
            (1, 0) => one - v_lead,
            _ => (two - v_lead) >> 1,
        };
        // A spike: the last two steps moved the reading by more than `r` each, opposite ways.
        let (r, before, now) = (e.jumpy_spike_mm_s, one - two, v_lead - one);
        let spike = two >= 0 && r > 0 && ((before > r && now < -r) || (before < -r && now > r));
        self.jumpy = if spike { e.jumpy_steps } else { self.jumpy.saturating_sub(1) };
        self.lead_before = [v_lead, one];
        // While the lead keeps braking harder than the contract, its hardest braking measured
        // since it began: reading noise that makes one step's drop look smaller does not ease
        // the answer.
        self.hold = if drop > e.contract_brake() { self.hold.max(drop) } else { 0 };
        e.bound(v, v_lead, d, self.hold)
    }

    /// The command to send on the reading `[v, v_lead, d]`: `min(a, bound)`, within
    /// `[−2000, 2000]`; and whether the envelope changed it.
    pub fn apply(&mut self, a: i32, v: i32, v_lead: i32, d: i32) -> (i32, bool) {
        let a = a.clamp(-A_MAX_MM, A_MAX_MM);
        let b = self.bound(v, v_lead, d);
        if b < a { (b, true) } else { (a, false) }
    }

    /// The same rule on a float command and a plant observation `[v, v_lead, d]` (SI units), for
    /// the host's float evaluation: the observation is converted to sensor units as the firmware
    /// does ([`crate::guard::to_milli`]) and the integer bound is applied. A non-finite reading
    /// leaves the command to the plant's own limits and the remembered lead speed as it was.
    pub fn apply_si(&mut self, a: f32, obs: &[f32; 3]) -> f32 {
        let [v, v_lead, d] = obs.map(crate::guard::to_milli);
        match (v, v_lead, d) {
            (Some(v), Some(v_lead), Some(d)) => libm::fminf(a, self.bound(v, v_lead, d) as f32 / 1000.0),
            _ => a,
        }
    }
}

/// The largest speed `x ≥ 0` (mm/s) with `x + D_b(x) < reach`, or −1 when there is none.
///
/// `h(x) = x + D_b(x)` is increasing and linear between multiples of `b`: on `[n·b, (n+1)·b]` it
/// is `(n+1)·x − T(n)` with `T(n) = h(n·b) = b·n(n+1)/2`. The loop finds the segment holding
/// `reach − 1`, one division the point. Called with `reach ≤ h(v + 2 m/s)`, so `n ≤ (v + 2 m/s)/b`.
fn largest_below(reach: i32, b: i32) -> i32 {
    let target = reach - 1;
    if target < 0 {
        return -1;
    }
    let (mut n, mut t) = (0, 0);
    while t + b * (n + 1) <= target {
        n += 1;
        t += b * n;
    }
    // `max(1)`: a divisor the optimiser sees is positive, so the division has no panic path.
    (target + t) / (n + 1).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The contract in round numbers: a 2 m standstill gap, no allowance.
    const E: Envelope = Envelope { standstill_gap_mm: 2_000, lead_speed_allowance_mm_s: 0, ..Envelope::DEFAULT };

    #[test]
    fn braking_distances_by_hand() {
        // From 10 m/s at 2 m/s²: 8 + 6 + 4 + 2 m.
        assert_eq!(braking_distance(10_000, 2_000), 20_000);
        assert_eq!(braking_distance(10_999, 2_000), 8_999 + 6_999 + 4_999 + 2_999 + 999);
        assert_eq!(braking_distance(2_000, 2_000), 0);
        assert_eq!(braking_distance(0, 2_000), 0);
        assert_eq!(braking_distance(-5, 2_000), 0);
        for x in 0..=20_000 {
            let sum: i32 = (1..=10).map(|i| (x - i * 2_000).max(0)).sum();
            assert_eq!(braking_distance(x, 2_000), sum, "{x}");
        }
    }

    #[test]
    fn the_bound_by_hand() {
        let bound = |v, v_lead, d| E.bound(v, v_lead, d, 0);
        // Following at 10 m/s behind a lead at 10 m/s: the worst lead covers 8 + 6 + 4 + 2 m from
        // here on, the ego holding 10 m/s then braking 10 + 8 + 6 + 4 + 2 m, so holding speed is
        // certified from a gap of 12 m + 1 mm (g₀ = 2 m) and one mm/s less below it.
        assert_eq!(bound(10_000, 10_000, 12_001), 0);
        assert_eq!(bound(10_000, 10_000, 12_000), -1);
        // Far behind: the plant's limit.
        assert_eq!(bound(10_000, 10_000, 100_000), 2_000);
        // 10 m behind a stopped car at 10 m/s: braking covers 20 m, nothing is certified.
        assert_eq!(bound(10_000, 0, 10_000), -2_000);
        // Standing behind a stopped car: moving off is certified only while the step leaves more
        // than g₀ (here 3 m: a step at 0.999 m/s).
        assert_eq!(bound(0, 0, 3_000), 999);
        assert_eq!(bound(0, 0, 2_000), -2_000);
        // A lead much faster than the ego: free, even inside g₀ (the gap opens at once).
        assert_eq!(bound(5_000, 20_000, 1_000), 2_000);
        // The allowance: a lead that may be 1 m/s slower than read needs more room.
        let wary = Envelope { lead_speed_allowance_mm_s: 1_000, ..E };
        assert!(wary.bound(10_000, 10_000, 12_001, 0) < 0);
        assert_eq!(wary.bound(10_000, 11_000, 12_001, 0), 0);
        // The deployed envelope: 1.5 m and 0.5 m/s, so holding 10 m/s behind a lead read at
        // 10 m/s needs 1.5 m + 10 m + 0.5 m/s over the four steps the worst lead still moves.
        assert_eq!(Envelope::DEFAULT.bound(10_000, 10_000, 13_501, 0), 0);
        assert_eq!(Envelope::DEFAULT.bound(10_000, 10_000, 13_500, 0), -1);
    }

    #[test]
    fn a_lead_seen_braking_harder_than_the_contract_is_the_certificates_worst_lead() {
        // A drop up to b_L is the contract's own braking: the same bound.
        for drop in [-5_000, 0, 1_999, 2_000] {
            assert_eq!(E.bound(10_000, 10_000, 12_001, drop), 0);
        }
        // Seen braking at 3 m/s², the worst lead covers 7 + 4 + 1 m, not 8 + 6 + 4 + 2 m: holding
        // 10 m/s needs 8 m more, and from 12 m the ego must shed 1.6 m/s (8.4 m/s, then braking,
        // covers 8.4 + 6.4 + 4.4 + 2.4 + 0.4 m: 22 m, below the 22.001 m it has).
        assert_eq!(E.bound(10_000, 10_000, 20_001, 3_000), 0);
        assert_eq!(E.bound(10_000, 10_000, 12_001, 3_000), -1_600);
        // A drop never raises the bound, and an absurd one is full braking where the lead may stop
        // at once (5 m/s, 3 m: one step covers 5 m at least).
        assert_eq!(E.bound(5_000, 5_000, 30_000, i32::MAX), 2_000);
        assert_eq!(E.bound(5_000, 5_000, 3_000, i32::MAX), -2_000);
    }

    #[test]
    fn the_watch_remembers_the_lead_speed_and_applies_the_bound() {
        let mut w = Watch::new(E);
        // apply never raises a command, and says when it lowers one.
        assert_eq!(w.apply(1_500, 10_000, 10_000, 12_000), (-1, true));
        assert_eq!(w.apply(-2_000, 10_000, 10_000, 10_000), (-2_000, false));
        assert_eq!(w.apply(5_000, 10_000, 10_000, 100_000), (2_000, false));
        // The lead read 3 m/s slower than the step before: braking at 3 m/s² is its worst.
        assert_eq!(w.apply(2_000, 10_000, 7_000, 20_000), (E.bound(10_000, 7_000, 20_000, 3_000), true));
        // A steady lead again: the contract's bound.
        assert_eq!(w.apply(2_000, 10_000, 7_000, 20_000), (E.bound(10_000, 7_000, 20_000, 0).min(2_000), true));
        // The float path: the same bound on the observation in sensor units; a non-finite reading
        // passes the command and leaves the memory (7 m/s) as it was.
        let mut w = Watch::new(E);
        assert_eq!(w.apply_si(1.5, &[10.0, 10.0, 12.0]), -0.001);
        assert_eq!(w.apply_si(1.5, &[f32::NAN, 10.0, 12.0]), 1.5);
        assert_eq!(w.apply_si(1.5, &[10.0, f32::INFINITY, 12.0]), 1.5);
        assert_eq!(w.apply_si(1.5, &[10.0, 7.0, 20.0]), E.bound(10_000, 7_000, 20_000, 3_000) as f32 / 1000.0);
    }

    #[test]
    fn the_window_sets_over_how_many_steps_the_lead_s_braking_is_measured() {
        let bound = |window, readings: &[i32]| {
            let mut w = Watch::new(Envelope { lead_brake_window: window, ..E });
            readings.iter().map(|&u| w.bound(10_000, u, 20_000)).last().unwrap()
        };
        let (contract, seen) = (E.bound(10_000, 7_000, 20_000, 0), E.bound(10_000, 7_000, 20_000, 3_000));
        assert!(seen < contract);
        // One reading 3 m/s down: window 1 answers it, window 2 sees 1.5 m/s² a step, 0 never.
        assert_eq!(bound(1, &[10_000, 10_000, 7_000]), seen);
        assert_eq!(bound(2, &[10_000, 10_000, 7_000]), contract);
        assert_eq!(bound(0, &[10_000, 10_000, 7_000]), contract);
        // Two steps at 3 m/s²: window 2 answers them too (beyond 2 is taken as 2), 0 still never.
        assert_eq!(bound(2, &[13_000, 10_000, 7_000]), seen);
        assert_eq!(bound(9, &[13_000, 10_000, 7_000]), seen);
        assert_eq!(bound(0, &[13_000, 10_000, 7_000]), contract);
        // Before two readings, window 2 takes the contract.
        assert_eq!(bound(2, &[10_000, 7_000]), contract);
    }

    #[test]
    fn after_a_spike_window_1_measures_over_two_steps() {
        let (contract, seen) = (E.bound(10_000, 7_000, 20_000, 0), E.bound(10_000, 7_000, 20_000, 3_000));
        let bound = |e: Envelope, readings: &[i32]| {
            let mut w = Watch::new(e);
            readings.iter().map(|&u| w.bound(10_000, u, 20_000)).last().unwrap()
        };
        // No spike: a steady lead, a hard start from standing (3 m/s² twice), a move of exactly
        // 2 m/s either way before or after a larger one back, and none before two readings.
        assert_eq!(bound(E, &[10_000, 10_000, 7_000]), seen);
        assert_eq!(bound(E, &[4_000, 4_000, 7_000, 10_000, 10_000, 7_000]), seen);
        for moves in [[12_000, 9_999], [12_001, 10_001], [8_000, 10_001], [7_999, 9_999]] {
            assert_eq!(bound(E, &[&[10_000][..], &moves, &[10_000, 7_000]].concat()), seen, "{moves:?}");
        }
        assert_eq!(bound(E, &[13_000, 10_000, 7_000]), seen);
        // A spike, down and back or up and back, by more than 2 m/s: the next 120 readings measure
        // over two steps (a single jump down is the contract's), the 121st over one again.
        assert_eq!(bound(E, &[10_000, 7_999, 10_000, 10_000, 7_000]), contract);
        assert_eq!(bound(E, &[10_000, 13_000, 10_000, 10_000, 7_000]), contract);
        let jumpy = |quiet: usize| [&[10_000, 7_000, 10_000][..], &[10_000; 1000][..quiet], &[7_000]].concat();
        assert_eq!(bound(E, &jumpy(119)), contract);
        assert_eq!(bound(E, &jumpy(120)), seen);
        // Each spike starts the count again (here the last reading of `jumpy(100)` and the next).
        assert_eq!(bound(E, &[&jumpy(100)[..], &[10_000; 101], &[7_000]].concat()), contract);
        // Two steps at 3 m/s² are answered while jumpy too.
        let twice = [10_000, 7_000, 10_000, 13_000, 10_000, 7_000];
        assert_eq!(bound(E, &twice), seen);
        // A spike of 0 or less, or 0 steps, never makes the readings jumpy; window 0 stays 0.
        for e in [Envelope { jumpy_spike_mm_s: 0, ..E }, Envelope { jumpy_steps: 0, ..E }] {
            assert_eq!(bound(e, &jumpy(1)), seen);
        }
        assert_eq!(bound(Envelope { lead_brake_window: 0, ..E }, &twice), contract);
    }

    #[test]
    fn a_hard_brake_is_held_while_the_readings_keep_falling_faster_than_the_contract() {
        let bound = |readings: &[i32]| {
            let mut w = Watch::new(E);
            readings.iter().map(|&u| w.bound(10_000, u, 20_000)).last().unwrap()
        };
        // Drops of 3.4, then 2.6 m/s: the second step's certificate still brakes at 3.4 m/s².
        assert_eq!(bound(&[16_000, 12_600, 10_000]), E.bound(10_000, 10_000, 20_000, 3_400));
        // A harder drop raises it.
        assert_eq!(bound(&[16_000, 13_400, 9_400]), E.bound(10_000, 9_400, 20_000, 4_000));
        // A drop within the contract (here 2 m/s) releases it: the next hard drop counts alone.
        assert_eq!(bound(&[16_000, 12_600, 10_600, 8_000]), E.bound(10_000, 8_000, 20_000, 2_600));
        assert_eq!(bound(&[16_000, 12_600, 10_600]), E.bound(10_000, 10_600, 20_000, 0));
    }

    #[test]
    fn the_bound_is_the_largest_certified_command() {
        // The certificate written as its two conditions, checked beside the bound over a grid,
        // against the contract lead (2 m/s²) and one seen braking at 3 m/s².
        let certified = |a: i32, v: i32, v_lead: i32, d: i32, lead_brake: i32| {
            let x = (v + a).max(0);
            let lead_next = (v_lead - lead_brake).max(0);
            d + lead_next - x > 2_000
                && d + braking_distance(v_lead, lead_brake) - x - braking_distance(x, 2_000) > 2_000
        };
        for (drop, lead_brake) in [(0, 2_000), (3_000, 3_000)] {
            for v in (0..=36_000).step_by(500) {
                for v_lead in (0..=36_000).step_by(500) {
                    for d in (-1_000..=160_000).step_by(250) {
                        let b = E.bound(v, v_lead, d, drop);
                        let at = |a| certified(a, v, v_lead, d, lead_brake);
                        assert!((-2_000..=2_000).contains(&b));
                        if at(b) {
                            assert!(b == 2_000 || !at(b + 1), "not the largest at {v} {v_lead} {d} {drop}");
                        } else {
                            assert!(b == -2_000 && !at(-2_000), "{b} uncertified at {v} {v_lead} {d} {drop}");
                        }
                    }
                }
            }
        }
    }

    proptest::proptest! {
        #[test]
        fn bounds_hold_for_every_input(v: i32, v_lead: i32, d: i32, a: i32, drop: i32, before: i32, g0: i32, bl: i32, be: i32, j: i32, window: u8, spike: i32, steps: u8) {
            let any = Envelope { standstill_gap_mm: g0, lead_brake_mm_s2: bl, max_brake_mm_s2: be, lead_speed_allowance_mm_s: j, lead_brake_window: window, jumpy_spike_mm_s: spike, jumpy_steps: steps };
            for e in [E, any] {
                let mut w = Watch::new(e);
                w.apply(0, v, before, d);
                w.apply(0, v, before, d);
                let (out, changed) = w.apply(a, v, v_lead, d);
                let brake = e.max_brake_mm_s2.clamp(MIN_BRAKE_MM_S2, 2_000);
                proptest::prop_assert!((-2_000..=2_000).contains(&out));
                proptest::prop_assert!(e.bound(v, v_lead, d, drop) >= -brake);
                // A seen drop only ever lowers the bound.
                proptest::prop_assert!(e.bound(v, v_lead, d, drop) <= e.bound(v, v_lead, d, 0));
                proptest::prop_assert!(out <= a.clamp(-2_000, 2_000));
                proptest::prop_assert_eq!(changed, out != a.clamp(-2_000, 2_000));
            }
        }
    }
}
