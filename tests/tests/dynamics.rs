//! The dynamics (docs/SEMANTICS.md §4) over the whole test sequence.

use acc_core::{
    dynamics::{Env, INITIAL_GAP},
    profile::TestSequence,
};

#[test]
fn gap_integration_equals_cumulative_sum_positions_over_3600_steps() {
    // d_k = x_L(k) - x_E(k), x_L(k) = Σ_{i≤k} v_L[i]·dt, the ego 17.5 m behind at the start.
    let test = TestSequence::generate(0);
    let lead = test.as_slice();
    let (mut env, mut obs) = Env::reset(lead).unwrap();
    let (mut x_lead, mut x_ego) = (0.0f64, -(INITIAL_GAP as f64));
    let mut worst: f64 = 0.0;
    for k in 0..lead.len() {
        // a policy that keeps the gap bounded but moves a lot
        let [v, v_lead, d] = obs;
        let u = 0.6 * (v_lead - v) + 0.15 * (d - 17.5) + if k % 7 == 0 { 1.0 } else { 0.0 };
        let step = env.step(u).unwrap();
        x_lead += lead[k] as f64;
        x_ego += step.record.v as f64;
        worst = worst.max((step.record.d as f64 - (x_lead - x_ego)).abs());
        obs = step.observation;
        assert_eq!(step.truncated, k + 1 == lead.len());
    }
    assert!(worst < 1e-3, "gap drifts {worst} m from the cumulative-sum positions");
}

#[test]
fn speed_never_negative_and_accel_clamped_under_extreme_policies() {
    let test = TestSequence::generate(1);
    for u in [-1e30f32, -3.0, 3.0, 1e30] {
        let (mut env, _) = Env::reset(test.as_slice()).unwrap();
        loop {
            let s = env.step(u).unwrap();
            assert!(s.record.v >= 0.0 && s.record.a.abs() <= 2.0 && s.record.jerk.abs() <= 4.0);
            if s.truncated {
                break;
            }
        }
    }
}
