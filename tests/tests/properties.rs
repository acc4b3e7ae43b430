//! Property tests: the plant's bounds, streaming metrics against a batch recomputation, the
//! quantised forward pass's output range over every input including integer extremes, and
//! decoders that never panic on arbitrary bytes.

use acc_core::{
    controller::Controller,
    dynamics::{Env, StepRecord},
    guard::SensorFrame,
    metrics::Accumulator,
    policy::Actor,
    profile,
    quant::{self, Calibration, QActor},
};
use proptest::prelude::*;

/// The golden fixture's quantised twins: what the quantiser writes (`Q8Wide`, an `i16` first
/// layer) and the earlier `Q8` file (an `i8` one, widened at decode).
fn golden_qs() -> [Box<QActor<16, 16>>; 2] {
    ["golden-16x16-wide.q8.accp", "golden-16x16.q8.accp"].map(|name| {
        let bytes = std::fs::read(acc_tests::fixture(name)).unwrap();
        let mut q = Box::new(QActor::zeroed());
        q.decode_into(&bytes).unwrap();
        q
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn plant_keeps_its_bounds(lead in prop::collection::vec(0.0f32..40.0, 1..300), actions in prop::collection::vec(-1e6f32..1e6, 300)) {
        let (mut env, _) = Env::reset(&lead).unwrap();
        for &u in &actions {
            let s = env.step(u).unwrap();
            prop_assert!(s.record.v >= 0.0);
            prop_assert!(s.record.a.abs() <= 2.0);
            prop_assert!(s.record.jerk.abs() <= 4.0);
            if s.truncated { break; }
        }
    }

    #[test]
    fn streaming_metrics_equal_a_batch_recomputation(recs in prop::collection::vec((0.0f32..30.0, 0.0f32..30.0, -5.0f32..60.0, -4.0f32..4.0, -300.0f32..0.0), 1..400)) {
        let recs: Vec<StepRecord> = recs.iter().map(|&(v, v_lead, d, jerk, reward)| StepRecord { v, v_lead, d, a: 0.0, jerk, reward }).collect();
        let mut acc = Accumulator::new();
        recs.iter().for_each(|r| acc.push(r));
        let m = acc.finish();
        let n = recs.len() as f64;
        let e: Vec<f64> = recs.iter().map(|r| r.v as f64 - r.v_lead as f64).collect();
        let mean_lead = recs.iter().map(|r| r.v_lead as f64).sum::<f64>() / n;
        let ss: f64 = recs.iter().map(|r| (r.v_lead as f64 - mean_lead).powi(2)).sum();
        let sse: f64 = e.iter().map(|x| x * x).sum();
        let jm = recs.iter().map(|r| r.jerk as f64).sum::<f64>() / n;
        let jv = recs.iter().map(|r| (r.jerk as f64 - jm).powi(2)).sum::<f64>() / n;
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
        prop_assert!(close(m.mae, e.iter().map(|x| x.abs()).sum::<f64>() / n));
        prop_assert!(close(m.rmse, (sse / n).sqrt()));
        if ss > 1e-6 { prop_assert!(close(m.r2.unwrap(), 1.0 - sse / ss)); }
        prop_assert!(close(m.mean_jerk, jm));
        prop_assert!((m.jerk_var - jv).abs() <= 1e-9 * (1.0 + jv));
        prop_assert!(close(m.avg_reward, recs.iter().map(|r| r.reward as f64).sum::<f64>() / n));
        prop_assert_eq!(m.collisions, recs.iter().filter(|r| r.d <= 0.0).count() as u64);
        let safe = recs.iter().filter(|r| (5.0..=30.0).contains(&r.d)).count() as f64;
        prop_assert!(close(m.safe_zone_pct, 100.0 * safe / n));
    }

    #[test]
    fn quantised_output_stays_in_range_for_every_input(v in any::<i32>(), l in any::<i32>(), d in any::<i32>(), valid in any::<[bool; 3]>()) {
        for q in golden_qs() {
            let a = q.forward(&[v, l, d])[0];
            prop_assert!(a.abs() <= 2000);
            for envelope in [None, Some(acc_core::envelope::Envelope::DEFAULT)] {
                let mut c = Controller::new(&q, envelope);
                for _ in 0..3 {
                    let (a, _) = c.step(&SensorFrame { v, v_lead: l, d, valid });
                    prop_assert!(a.abs() <= 2000);
                }
            }
        }
    }

    #[test]
    fn decoders_never_panic_on_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        let (mut f, mut q) = (Box::new(Actor::<16, 16>::zeroed(0.0)), Box::new(QActor::<16, 16>::zeroed()));
        let _ = f.decode_into(&bytes);
        let _ = q.decode_into(&bytes);
        let _ = acc_core::policy::Weights::from_model_bytes(&bytes);
        let text = String::from_utf8_lossy(&bytes);
        let mut out = [0.0f32; 256];
        let _ = profile::parse_csv(&text, &mut out);
    }
}

const EXTREMES: [i32; 7] = [i32::MIN, i32::MIN + 1, -1, 0, 1, i32::MAX - 1, i32::MAX];

/// `q`'s action for every combination of extreme readings is within the plant's bound (and, the
/// tests running with overflow checks, no sum overflowed on the way).
fn in_range_at_extremes(q: &QActor<16, 16>) {
    for &v in &EXTREMES {
        for &l in &EXTREMES {
            for &d in &EXTREMES {
                assert!(q.forward(&[v, l, d])[0].abs() <= 2000);
            }
        }
    }
}

#[test]
fn a_first_layer_at_its_bounds_cannot_overflow() {
    // Every row at the decoder's limits: magnitudes summing to ROW_L1_MAX, the extreme weight,
    // the largest bias, each sign; the inputs saturate at ±32767.
    let [mut q, _] = golden_qs();
    for (o, row) in q.l1.weight.iter_mut().enumerate() {
        let sign: i16 = if o % 2 == 0 { 1 } else { -1 };
        *row = [32767 * sign, sign, 0];
        q.l1.bias[o] = i32::from(sign) * quant::infer::BIAS_MAX;
    }
    let bytes = q.to_model_bytes(&acc_core::model::Metadata::default()).unwrap();
    let mut back = Box::new(QActor::<16, 16>::zeroed());
    back.decode_into(&bytes).unwrap();
    in_range_at_extremes(&back);
}

#[test]
fn quantised_output_at_integer_extremes() {
    golden_qs().iter().for_each(|q| in_range_at_extremes(q));
    // and the quantiser refuses non-finite weights instead of producing garbage
    let mut m = Actor::<16, 16>::zeroed(2.0);
    m.l1.weight[0][0] = f32::NAN;
    let mut out = QActor::<16, 16>::zeroed();
    assert!(quant::quantize(&m, &Calibration::default(), &quant::Means::default(), &mut out).is_err());
}
