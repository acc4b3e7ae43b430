//! The safety envelope against an oracle written apart from it, in exact arithmetic: the rules
//! of `acc_core::envelope` restated over `i128` with the required braking kept as the rational
//! `Δv² / (2·room)` (compared by cross-multiplying, floored only where the rule commands it), no
//! saturation, no division-free quotient, no shared helper.
//!
//! What is exhaustive and what is sampled (RELIABILITY.md repeats it):
//! - **every breakpoint ± 1 mm** of the deployed envelope's bound, for every closing speed that
//!   is a whole number of cm/s up to 70 m/s (the guard's largest plausible speed) and for closing
//!   speeds −2 … +2 mm/s: the stop gap, the 5 m gap, the full-braking edge and the gap at which
//!   the capped command steps to each of its values between −2.000 and −1.000 m/s²;
//! - **a dense grid where the bound binds**: every closing speed that is a whole number of cm/s
//!   in [−70, 70] m/s, against every gap that is a whole number of cm from −1 m to 1 m past the
//!   gap where braking stops being needed (and to 6 m, past the 5 m rule), at most 250 m (the
//!   guard's largest gap); the lead speed runs over every cm/s of [0, 70] m/s across the sweep;
//! - **sampled**: 4,096 proptest cases each aimed at the braking region (closing, with the gap
//!   inside the braking distance) and at arbitrary readings, for random envelope parameters too.

use acc_core::envelope::Envelope;
use proptest::prelude::*;

/// The plant's acceleration limit (mm/s²).
const PLANT: i128 = 2_000;
/// The guard's largest plausible speed (mm/s) and gap (mm).
const SPEED_MAX: i32 = 70_000;
const GAP_MAX: i32 = 250_000;

/// The largest command the envelope allows (mm/s²), from the rules alone.
fn oracle_bound(e: &Envelope, v: i32, v_lead: i32, d: i32) -> i32 {
    let closing = i128::from(v) - i128::from(v_lead);
    let room = i128::from(d) - i128::from(e.stop_gap_mm);
    let full = i128::from(e.max_brake_mm_s2).clamp(0, PLANT);
    let trigger = i128::from(e.trigger_mm_s2);
    if closing > 0 {
        // Rule 1: no room left, or the braking needed Δv²/(2·room) is at least full braking.
        if room <= 0 || closing * closing >= full * 2 * room {
            return -(full as i32);
        }
        // Rule 2: the braking needed is at least the trigger: command at most −⌊Δv²/(2·room)⌋.
        if closing * closing >= trigger * 2 * room {
            return -((closing * closing / (2 * room)) as i32);
        }
    }
    // Rule 3: close and not opening: no acceleration.
    if i128::from(d) < i128::from(e.min_gap_mm) && closing >= 0 {
        return 0;
    }
    PLANT as i32
}

/// The command the envelope sends for a policy command `a`.
fn oracle_apply(e: &Envelope, a: i32, v: i32, v_lead: i32, d: i32) -> (i32, bool) {
    let a = i128::from(a).clamp(-PLANT, PLANT) as i32;
    let b = oracle_bound(e, v, v_lead, d);
    (a.min(b), b < a)
}

/// Checks one state against the oracle, for a few policy commands around the bound.
fn check(e: &Envelope, v: i32, v_lead: i32, d: i32) {
    let want = oracle_bound(e, v, v_lead, d);
    assert_eq!(e.bound(v, v_lead, d), want, "bound at v {v}, v_lead {v_lead}, d {d}");
    for a in [want - 1, want, want + 1, i32::MIN, i32::MAX] {
        assert_eq!(
            e.apply(a, v, v_lead, d),
            oracle_apply(e, a, v, v_lead, d),
            "apply {a} at v {v}, v_lead {v_lead}, d {d}"
        );
    }
}

/// A lead speed for closing speed `dv` that keeps both speeds in [0, 70] m/s, walking through
/// the whole range as `k` grows.
fn lead_for(dv: i32, k: u64) -> i32 {
    let span = SPEED_MAX - dv.max(0) + dv.min(0);
    let offset = (k.wrapping_mul(0x9e37_79b9) % (span as u64 / 10 + 1)) as i32 * 10;
    offset - dv.min(0)
}

#[test]
fn every_breakpoint_plus_and_minus_one_mm() {
    let e = Envelope::DEFAULT;
    let stop = e.stop_gap_mm;
    let speeds = (0..=SPEED_MAX).step_by(10).chain(-2..=2);
    let mut checked = 0u64;
    for (k, dv) in speeds.enumerate() {
        let v_lead = lead_for(dv, k as u64);
        let v = v_lead + dv;
        let mut edges = vec![stop, e.min_gap_mm];
        if dv > 0 {
            let sq = i64::from(dv) * i64::from(dv);
            // The gap at which ⌊Δv²/(2·room)⌋ falls below `level`: room > Δv²/(2·level).
            for level in i64::from(e.trigger_mm_s2)..=i64::from(e.max_brake_mm_s2) {
                let edge = i64::from(stop) + sq / (2 * level) + 1;
                if edge <= i64::from(GAP_MAX) {
                    edges.push(edge as i32);
                }
            }
        }
        for edge in edges {
            for d in edge - 1..=edge + 1 {
                check(&e, v, v_lead, d);
                checked += 1;
            }
        }
    }
    assert!(checked > 5_000_000, "{checked}");
}

#[test]
fn a_dense_grid_where_the_bound_binds() {
    let e = Envelope::DEFAULT;
    let mut k = 0u64;
    for dv in (-SPEED_MAX..=SPEED_MAX).step_by(10) {
        // Past the gap where braking stops being needed (Δv²/(2·room) < trigger), plus 1 m.
        let sq = i64::from(dv.max(0)).pow(2);
        let binds_to = i64::from(e.stop_gap_mm) + sq / (2 * i64::from(e.trigger_mm_s2)) + 1_000;
        let to = binds_to.max(i64::from(e.min_gap_mm) + 1_000).min(i64::from(GAP_MAX)) as i32;
        for d in (-1_000..=to).step_by(10) {
            let v_lead = lead_for(dv, k);
            k += 1;
            let v = v_lead + dv;
            let want = oracle_bound(&e, v, v_lead, d);
            assert_eq!(e.bound(v, v_lead, d), want, "bound at v {v}, v_lead {v_lead}, d {d}");
        }
    }
    assert!(k > 50_000_000, "{k}");
}

/// Envelope parameters around the deployed ones, including degenerate orders.
fn envelopes() -> impl Strategy<Value = Envelope> {
    (0..=20_000i32, 0..=10_000i32, 0..=3_000i32, -500..=3_000i32).prop_map(
        |(min_gap_mm, stop_gap_mm, trigger, brake)| Envelope {
            min_gap_mm,
            stop_gap_mm,
            trigger_mm_s2: trigger,
            max_brake_mm_s2: brake,
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn the_braking_region_matches_the_oracle(
        dv in 1..=SPEED_MAX,
        // Inside the braking distance for decelerations from 0.25 to 4 m/s² (the trigger and full
        // braking edges and beyond), or just past the stop gap.
        per_mille in 0u32..=1_000,
        v_lead in 0..=SPEED_MAX,
        a in any::<i32>(),
        deployed in any::<bool>(),
        custom in envelopes(),
    ) {
        let e = if deployed { Envelope::DEFAULT } else { custom };
        let v_lead = v_lead.min(SPEED_MAX - dv);
        let distance = i64::from(dv).pow(2) / 500; // Δv² / (2 · 250 mm/s²)
        let d = (i64::from(e.stop_gap_mm) + 1 + distance * i64::from(per_mille) / 1_000).min(i64::from(i32::MAX)) as i32;
        prop_assert_eq!(e.bound(v_lead + dv, v_lead, d), oracle_bound(&e, v_lead + dv, v_lead, d));
        prop_assert_eq!(e.apply(a, v_lead + dv, v_lead, d), oracle_apply(&e, a, v_lead + dv, v_lead, d));
    }

    #[test]
    fn any_readings_match_the_oracle(v: i32, v_lead: i32, d: i32, a: i32, custom in envelopes()) {
        for e in [Envelope::DEFAULT, custom] {
            prop_assert_eq!(e.apply(a, v, v_lead, d), oracle_apply(&e, a, v, v_lead, d));
        }
    }
}
