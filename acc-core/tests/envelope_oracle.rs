//! The safety envelope against an oracle written apart from it: the contract's worst lead and the
//! ego's "this command, then full braking" rolled out step by step in `i128` on the integer plant
//! (`v ← max(0, v + a)`, `d ← d + u − v`, dt = 1 s), with no closed form, no division and no shared
//! helper. A command is *certified* when every gap of that rollout stays above the standstill gap.
//!
//! Three properties, each over a grid and sampled beyond it (RELIABILITY.md repeats which):
//! - **the bound is the largest certified command** (or full braking when none is);
//! - **the invariant is inductive**: in every state where full braking is certified, the commanded
//!   step leaves full braking certified, for every next lead speed the contract admits (the
//!   lowest, `max(0, y − b_L)`, and faster ones);
//! - **no collision**: from a certified state, random contract leads and random policy commands
//!   through the envelope never bring the gap to the standstill gap, over 300 steps.
//!
//! What is exhaustive: every ego and lead speed on a 0.5 m/s grid to 40 m/s against every gap on a
//! 1 cm grid through the band where the bound moves (from 1 m below the gap where full braking
//! stops being certified to 1 m past the gap where full acceleration is); every ego speed on a
//! 1 cm/s grid to 36 m/s, the lead at ten offsets from it, every gap on a 10 cm grid through the
//! same band. Sampled: 4,096 proptest cases over random readings and random envelope parameters.

use acc_core::envelope::{Envelope, Watch};
use proptest::prelude::*;

/// The plant's acceleration limit (mm/s²).
const PLANT: i128 = 2_000;

/// The envelope's parameters as the oracle reads them, clamped as the envelope documents.
struct Params {
    /// The standstill gap (mm).
    g0: i128,
    /// The contract lead's braking (mm/s²).
    lead_brake: i128,
    /// The ego's braking after the command in a certificate: its full authority, but never
    /// harder than the lead's (mm/s²).
    fallback: i128,
    /// The ego's full braking authority (mm/s²): the command when nothing is certified.
    full: i128,
    /// The lead-speed allowance (mm/s).
    allowance: i128,
}

fn params(e: &Envelope) -> Params {
    let lead_brake = i128::from(e.lead_brake_mm_s2).max(100);
    let full = i128::from(e.max_brake_mm_s2).clamp(100, PLANT);
    Params {
        g0: i128::from(e.standstill_gap_mm).clamp(0, 1_000_000),
        lead_brake,
        fallback: full.min(lead_brake),
        full,
        allowance: i128::from(e.lead_speed_allowance_mm_s).clamp(0, 1 << 17),
    }
}

/// Whether command `a` is certified at ego speed `v`, lead reading `v_lead`, gap `d`, the lead
/// read `drop` mm/s slower than the step before: the ego at `max(0, v + a)` and then braking at
/// the fallback rate, the lead from `max(0, v_lead − J)` braking every step at `b_L` or at the
/// drop, if that is harder, every gap stays above `g₀` until both stand.
fn certified(e: &Envelope, a: i128, v: i32, v_lead: i32, d: i32, drop: i32) -> bool {
    let Params { g0, lead_brake, fallback: brake, allowance, .. } = params(e);
    let lead_brake = lead_brake.max(i128::from(drop));
    let mut x = (i128::from(v).clamp(0, 1 << 17) + a).max(0);
    let mut u = (i128::from(v_lead).clamp(0, 1 << 17) - allowance).max(0);
    let mut gap = i128::from(d).clamp(-(1 << 30), 1 << 30);
    loop {
        u = (u - lead_brake).max(0);
        gap += u - x;
        if gap <= g0 {
            return false;
        }
        if x == 0 && u == 0 {
            return true;
        }
        x = (x - brake).max(0);
    }
}

/// Checks that the envelope's bound is the largest certified command, in one state.
fn check_bound(e: &Envelope, v: i32, v_lead: i32, d: i32, drop: i32) -> i32 {
    let Params { fallback, full, .. } = params(e);
    let b = e.bound(v, v_lead, d, drop);
    let at = |a: i128| certified(e, a, v, v_lead, d, drop);
    if at(i128::from(b)) {
        assert!(b == PLANT as i32 || !at(i128::from(b) + 1), "a larger command is certified at {v} {v_lead} {d}: {b}");
        assert!(b == PLANT as i32 || !at(PLANT), "full acceleration is certified at {v} {v_lead} {d}: {b}");
        assert!(i128::from(b) >= -fallback || !at(-fallback), "below the fallback at {v} {v_lead} {d}: {b}");
    } else {
        assert!(b == -(full as i32), "{b} is not certified at {v} {v_lead} {d}");
        assert!(!at(-full), "full braking is certified at {v} {v_lead} {d}, the bound {b}");
    }
    b
}

/// Checks the induction in one state: when full braking is certified, the envelope's command
/// leaves it certified after every admissible lead step.
fn check_step(e: &Envelope, v: i32, v_lead: i32, d: i32) {
    let Params { lead_brake, fallback: brake, .. } = params(e);
    if !certified(e, -brake, v, v_lead, d, 0) {
        return;
    }
    let a = e.bound(v, v_lead, d, 0);
    let x = (v + a).max(0);
    let lowest = (i128::from(v_lead) - lead_brake).max(0) as i32;
    for u in [lowest, lowest + 1, v_lead, v_lead + 2_000] {
        let d_next = d + u - x;
        assert!(
            certified(e, -brake, x, u, d_next, v_lead - u),
            "the step {a} from {v} {v_lead} {d} leaves no certificate after lead speed {u}"
        );
    }
}

/// The gaps of one (ego, lead) pair where the bound moves: from 1 m below the smallest gap at
/// which full braking is certified to 1 m past the smallest at which full acceleration is.
fn band(e: &Envelope, v: i32, v_lead: i32, drop: i32) -> (i32, i32) {
    let first = |a: i128| {
        let (mut lo, mut hi) = (-1_000_000i32, 2_000_000i32);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if certified(e, a, v, v_lead, mid, drop) { hi = mid } else { lo = mid + 1 }
        }
        lo
    };
    (first(-params(e).fallback) - 1_000, first(PLANT) + 1_000)
}

#[test]
fn every_speed_on_a_half_metre_grid_and_every_centimetre_of_gap() {
    let e = Envelope::DEFAULT;
    let mut checked = 0u64;
    for v in (0..=40_000).step_by(500) {
        for v_lead in (0..=40_000).step_by(500) {
            let (from, to) = band(&e, v, v_lead, 0);
            for d in (from..=to).step_by(10) {
                check_bound(&e, v, v_lead, d, 0);
                check_step(&e, v, v_lead, d);
                checked += 1;
            }
        }
    }
    assert!(checked > 5_000_000, "{checked}");
}

#[test]
fn every_centimetre_per_second_of_ego_speed() {
    let e = Envelope::DEFAULT;
    let mut checked = 0u64;
    for v in (0..=36_000).step_by(10) {
        for offset in [-20_000, -8_000, -3_000, -1_000, -10, 0, 10, 1_000, 3_000, 8_000] {
            let v_lead = (v + offset).max(0);
            let (from, to) = band(&e, v, v_lead, 0);
            for d in (from..=to).step_by(100) {
                check_bound(&e, v, v_lead, d, 0);
                check_step(&e, v, v_lead, d);
                checked += 1;
            }
        }
    }
    assert!(checked > 5_000_000, "{checked}");
}

#[test]
fn every_metre_per_second_behind_a_lead_seen_braking_harder_than_the_contract() {
    let e = Envelope::DEFAULT;
    let mut checked = 0u64;
    for drop in [2_001, 2_500, 3_000, 4_000, 6_000, 12_000] {
        for v in (0..=36_000).step_by(1_000) {
            for v_lead in (0..=36_000).step_by(1_000) {
                let (from, to) = band(&e, v, v_lead, drop);
                for d in (from..=to).step_by(100) {
                    check_bound(&e, v, v_lead, d, drop);
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 1_000_000, "{checked}");
}

/// A small deterministic generator for the rollouts (xorshift).
struct Draw(u64);

impl Draw {
    fn below(&mut self, n: u64) -> i32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n) as i32
    }
}

#[test]
fn contract_leads_never_bring_the_gap_to_the_standstill_gap() {
    let e = Envelope::DEFAULT;
    let mut draw = Draw(0x2545_f491_4f6c_dd1d);
    let mut episodes = 0;
    while episodes < 20_000 {
        let (mut v, mut u) = (draw.below(36_001), draw.below(36_001));
        let mut d = draw.below(150_000);
        if !certified(&e, -2_000, v, u, d, 0) {
            continue;
        }
        episodes += 1;
        let mut watch = Watch::new(e);
        for step in 0..300 {
            // The policy: anything, often full acceleration. The lead: any speed the contract
            // admits, often its hardest braking, sometimes a hard rise (never a spike: the
            // contract's lead falls by at most 2 m/s a step).
            let policy = if draw.below(3) == 0 { 2_000 } else { draw.below(4_001) - 2_000 };
            let (a, _) = watch.apply(policy, v, u, d);
            v = (v + a).max(0);
            u = match draw.below(8) {
                0..=3 => (u - 2_000).max(0),
                4 => (u + 2_501 + draw.below(2_000)).min(40_000),
                _ => (u - 2_000 + draw.below(4_001)).clamp(0, 40_000),
            };
            d += u - v;
            assert!(d > e.standstill_gap_mm, "gap {d} at step {step} of episode {episodes}");
        }
    }
}

/// The first contact of the ego braking at 2 m/s² from speed `v` and gap `d` against the lead
/// speeds `lead`: the step and the closing speed, or `None`.
fn full_braking_contact(mut v: i32, mut d: i32, lead: &[i32]) -> Option<(usize, i32)> {
    for (k, &u) in lead.iter().enumerate() {
        v = (v - 2_000).max(0);
        d += u - v;
        if d <= 0 {
            return Some((k, v - u));
        }
    }
    None
}

#[test]
fn beyond_the_contract_the_impact_is_the_least_that_braking_from_the_first_seen_step_reaches() {
    // A lead braking at 2.5 to 8 m/s² to a stop from a state certified under the contract, the
    // policy commanding anything, readings that were never jumpy (`Envelope::jumpy_spike_mm_s`;
    // no spike before the brake): the envelope sees the harder braking one step after it begins
    // (its command for that step was chosen before), and from there the ego touches the lead
    // exactly when full braking from there would, at the same step and the same closing speed.
    let e = Envelope::DEFAULT;
    let mut draw = Draw(0x9e37_79b9_7f4a_7c15);
    let (mut episodes, mut contacts) = (0, 0);
    while episodes < 20_000 {
        let (mut v, u0) = (draw.below(36_001), draw.below(36_001));
        let mut d = draw.below(120_000);
        if !certified(&e, -2_000, v, u0, d, 0) {
            continue;
        }
        let brake = 2_500 + draw.below(5_501);
        let lead: Vec<i32> = (1..).map(|k| (u0 - k * brake).max(0)).take_while(|&u| u > 0).chain([0; 40]).collect();
        let mut watch = Watch::new(e);
        // The step before the threat read the lead at its speed then.
        watch.bound(v, u0, d);
        let mut seen = None;
        let mut contact = None;
        let mut u_read = u0;
        for (k, &u) in lead.iter().enumerate() {
            if k == 1 {
                seen = Some((v, d));
            }
            let policy = if draw.below(3) == 0 { 2_000 } else { draw.below(4_001) - 2_000 };
            let (a, _) = watch.apply(policy, v, u_read, d);
            v = (v + a).max(0);
            d += u - v;
            u_read = u;
            if d <= 0 {
                contact = Some((k, v - u));
                break;
            }
        }
        // A contact in the threat step itself came before any reading of it.
        let Some((v1, d1)) = seen else {
            assert_eq!(contact.map(|(k, _)| k), Some(0));
            continue;
        };
        episodes += 1;
        let least = full_braking_contact(v1, d1, &lead[1..]).map(|(k, s)| (k + 1, s));
        assert_eq!(contact, least, "episode {episodes}: lead at {u0} braking at {brake}");
        contacts += usize::from(contact.is_some());
    }
    assert!(contacts > 1_000, "{contacts} contacts");
}

/// Envelope parameters around the deployed ones, including degenerate ones.
fn envelopes() -> impl Strategy<Value = Envelope> {
    let jumpy = (-500..=5_000i32, 0..=255u8);
    (-1_000..=20_000i32, -500..=8_000i32, -500..=3_000i32, -500..=5_000i32, 0..=3u8, jumpy).prop_map(
        |(g0, bl, be, j, w, (spike, steps))| Envelope {
            standstill_gap_mm: g0,
            lead_brake_mm_s2: bl,
            max_brake_mm_s2: be,
            lead_speed_allowance_mm_s: j,
            lead_brake_window: w,
            jumpy_spike_mm_s: spike,
            jumpy_steps: steps,
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn random_states_and_parameters_match_the_oracle(
        // Past the guard's 70 m/s, to 120 m/s: below the envelope's 131 m/s saturation, plus the
        // step's 2 m/s (beyond it the envelope computes with a slower ego than the plant's).
        v in 0..=120_000i32,
        v_lead in 0..=120_000i32,
        d in -5_000..=400_000i32,
        drop in -10_000..=40_000i32,
        custom in envelopes(),
    ) {
        for e in [Envelope::DEFAULT, custom] {
            check_bound(&e, v, v_lead, d, 0);
            check_bound(&e, v, v_lead, d, drop);
            check_step(&Envelope { lead_speed_allowance_mm_s: 0, ..e }, v, v_lead, d);
        }
    }
}
