//! Tests of the quantiser, the integer path and the quantised file, and the toy policy the
//! guard's tests share.

use super::*;
use crate::{
    Error, OBS_DIM,
    model::{Metadata, NumberFormat},
    policy::Actor,
};

/// The quantised twin of a float policy, calibrated on its own ranges.
pub(crate) fn quantized(m: &Actor<16, 16>) -> QActor<16, 16> {
    let mut q = QMlp::zeroed();
    let (cal, means) = calibrated(m);
    quantize(m, &cal, &means, &mut q).unwrap();
    q
}

/// A deterministic pseudo-random policy with trained-like magnitudes.
pub(crate) fn toy_policy() -> Actor<16, 16> {
    let mut m = Actor::<16, 16>::zeroed(2.0);
    let mut s = 0x1234_5678u32;
    let mut r = |scale: f32| {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        (s as f32 / u32::MAX as f32 - 0.5) * 2.0 * scale
    };
    m.l1.weight.iter_mut().flatten().for_each(|w| *w = r(0.5));
    m.l1.bias.iter_mut().for_each(|w| *w = r(0.5));
    m.l2.weight.iter_mut().flatten().for_each(|w| *w = r(0.25));
    m.l2.bias.iter_mut().for_each(|w| *w = r(0.1));
    m.l3.weight.iter_mut().flatten().for_each(|w| *w = r(0.25));
    m.l3.bias = [0.05];
    m
}

pub(crate) fn calibrated(m: &Actor<16, 16>) -> (Calibration<OBS_DIM>, Means<OBS_DIM, 16, 16>) {
    let (mut cal, mut means) = (Calibration::default(), Means::default());
    for v in 0..30 {
        for d in 0..40 {
            cal.observe(m, &[v as f32, 10.0, d as f32]);
            means.observe(m, &[v as f32, 10.0, d as f32]);
        }
    }
    (cal, means)
}

#[test]
fn integer_tanh_error_bound_over_every_input() {
    let mut worst: f64 = 0.0;
    for x in -(9 << 12)..=(9 << 12) {
        let exact = libm::tanh(x as f64 / 4096.0);
        let got = tanh_q15(x) as f64 / 32768.0;
        worst = worst.max((got - exact).abs());
    }
    assert!(worst < 3e-4, "worst error {worst}");
    assert_eq!(tanh_q15(0), 0);
    assert_eq!(tanh_q15(i32::MAX), 32767);
    assert_eq!(tanh_q15(i32::MIN), -32767);
}

#[test]
fn tanh_table_is_what_libm_gives() {
    let exact = |k: usize| libm::round(libm::tanh(k as f64 / 32.0) * 32768.0).min(32767.0);
    for (k, &v) in infer::TANH_Q15.iter().enumerate() {
        assert_eq!(v as f64, exact(k), "entry {k}");
    }
    // The cut: the last entry and every one the table leaves out (up to |x| = 8) are 32767.
    let n = infer::TANH_Q15.len();
    for k in n - 1..=256 {
        assert_eq!(exact(k), 32767.0, "entry {k}");
    }
}

#[test]
fn requant_rounds_half_up_and_matches_the_real_factor() {
    let r = requant_of(0.5).unwrap();
    assert_eq!((r.multiplier, r.shift), (1 << 30, 31));
    assert_eq!(r.apply(3), 2); // 1.5 -> 2
    assert_eq!(r.apply(-3), -1); // -1.5 -> -1 (half toward +inf)
    assert_eq!(r.apply(5), 3);
    for f in [1e-6, 0.0123, 0.7, 1.0, 3.3, 1234.5] {
        let q = requant_of(f).unwrap();
        let got = q.apply(1_000_000) as f64;
        assert!((got - f * 1e6).abs() <= 0.5 + 1e-6 * f * 1e6, "{f}: {got}");
    }
    assert_eq!(requant_of(f64::NAN), Err(Error::BadWeights));
    assert_eq!(requant_of(-1.0), Err(Error::BadWeights));
    // extreme inputs never overflow
    let q = requant_of(0.999).unwrap();
    assert!(q.apply(i32::MAX) > 0 && q.apply(i32::MIN) < 0);
}

#[test]
fn quantised_policy_tracks_the_float_policy() {
    let m = toy_policy();
    let q = quantized(&m);
    let mut worst: f32 = 0.0;
    for v in 0..25 {
        for d in 0..35 {
            let obs = [v as f32 * 1.1, 9.5, d as f32 * 1.07];
            let f = m.forward(&obs)[0];
            let i = q.forward(&[(obs[0] * 1000.0) as i32, (obs[1] * 1000.0) as i32, (obs[2] * 1000.0) as i32])[0];
            worst = worst.max((f - i as f32 / 1000.0).abs());
        }
    }
    assert!(worst < 0.05, "largest action difference {worst} m/s²");
}

#[test]
fn q8_model_file_round_trip_and_kind_checks() {
    let m = toy_policy();
    let q = quantized(&m);
    let meta = Metadata { schedule: "test", seed: 1, profile_seed: 2, steps: 3, config: "" };
    let bytes = q.to_model_bytes(&meta).unwrap();
    let mut back = QMlp::zeroed();
    let header = back.decode_into(&bytes).unwrap();
    assert_eq!(back, q);
    assert_eq!(header.metadata, meta);
    // a quantised file is refused by the float reader, and the other way round
    let mut f = Actor::<16, 16>::zeroed(0.0);
    assert_eq!(
        f.decode_into(&bytes),
        Err(Error::WrongNumberFormat { found: NumberFormat::Q8Wide, expected: NumberFormat::F32 })
    );
    let fbytes = m.to_model_bytes(&meta).unwrap();
    assert!(matches!(back.decode_into(&fbytes), Err(Error::WrongNumberFormat { .. })));
    let mut other = QActor::<8, 8>::zeroed();
    assert!(matches!(other.decode_into(&bytes), Err(Error::ShapeMismatch { .. })));
}

#[test]
fn the_integer_path_has_no_float_type() {
    let src = include_str!("infer.rs");
    for (n, line) in src.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        assert!(!code.contains("f32") && !code.contains("f64"), "float type on line {}: {line}", n + 1);
    }
}

#[test]
fn a_weight_of_minus_128_is_refused_at_decode() {
    // The accumulator bound behind MAX_WIDTH holds for |w| ≤ 127 only.
    let mut q = quantized(&toy_policy());
    q.l2.weight[3][7] = i8::MIN;
    let bytes = q.to_model_bytes(&Metadata::default()).unwrap();
    assert_eq!(QActor::<16, 16>::zeroed().decode_into(&bytes), Err(Error::BadWeights));
    q.l2.weight[3][7] = -127;
    let bytes = q.to_model_bytes(&Metadata::default()).unwrap();
    assert!(QActor::<16, 16>::zeroed().decode_into(&bytes).is_ok());
}

#[test]
fn a_first_layer_row_beyond_its_magnitude_bound_is_refused_at_decode() {
    // The accumulator bound behind ROW_L1_MAX: a row's magnitudes sum to at most 2^15.
    let mut q = quantized(&toy_policy());
    q.l1.weight[5] = [16_384, -16_384, 1];
    let bytes = q.to_model_bytes(&Metadata::default()).unwrap();
    assert_eq!(QActor::<16, 16>::zeroed().decode_into(&bytes), Err(Error::BadWeights));
    q.l1.weight[5] = [16_384, -16_384, 0];
    let bytes = q.to_model_bytes(&Metadata::default()).unwrap();
    assert!(QActor::<16, 16>::zeroed().decode_into(&bytes).is_ok());
    q.l1.weight[5] = [i16::MIN, 0, 0];
    let bytes = q.to_model_bytes(&Metadata::default()).unwrap();
    assert_eq!(QActor::<16, 16>::zeroed().decode_into(&bytes), Err(Error::BadWeights));
    // The quantiser keeps every row within the bound.
    for row in &quantized(&toy_policy()).l1.weight {
        assert!(row.iter().map(|&w| (w as i32).abs()).sum::<i32>() <= infer::ROW_L1_MAX);
    }
}

#[test]
fn a_unit_whose_bias_dwarfs_its_weights_still_quantises() {
    // At the `i16` first layer's fine weight step, a bias of 1 over weights of 1e-4 would be
    // ~2^32 steps; the row's step is coarsened to hold it, and the unit still computes its value.
    let mut m = toy_policy();
    m.l1.weight[2] = [1e-4, -1e-4, 1e-4];
    m.l1.bias[2] = 1.0;
    let (cal, means) = calibrated(&m);
    let mut q = QActor::<16, 16>::zeroed();
    quantize(&m, &cal, &means, &mut q).unwrap();
    assert!(q.l1.bias.iter().all(|b| b.abs() <= infer::BIAS_MAX));
    let mut worst: f32 = 0.0;
    for v in 0..25 {
        let x = [v as f32, 10.0, 20.0];
        let raw = x.map(|v| (v * 1000.0) as i32);
        worst = worst.max((m.forward(&x)[0] - q.forward(&raw)[0] as f32 / 1000.0).abs());
    }
    assert!(worst < 0.05, "largest action difference {worst} m/s²");
}

#[test]
fn a_first_layer_of_cancelling_speeds_keeps_its_precision_at_highway_speed() {
    // A policy reacting to the speed difference through large, nearly cancelling weights on the
    // absolute speeds (as policies trained to 36 m/s do): at 30 m/s an `i8` row's rounding
    // (≤ ½ of 1/127 of the largest weight, times 30 m/s) would move the pre-activations by
    // up to 0.1 per unit weight; the `i16` row keeps the action within 0.01 m/s².
    let mut m = toy_policy();
    for (o, row) in m.l1.weight.iter_mut().enumerate() {
        let k = 0.8 + 0.03 * o as f32;
        *row = [-k, k * (1.0 + 0.002 * o as f32), 0.05];
    }
    let (mut cal, mut means) = (Calibration::default(), Means::default());
    let inputs = || (0..=36).flat_map(|v| (-4..=4).map(move |dv| [v as f32, (v + dv).max(0) as f32, 5.0 + v as f32]));
    for x in inputs() {
        cal.observe(&m, &x);
        means.observe(&m, &x);
    }
    let mut q = QActor::<16, 16>::zeroed();
    quantize(&m, &cal, &means, &mut q).unwrap();
    let mut worst: f32 = 0.0;
    for x in inputs() {
        let raw = x.map(|v| (v * 1000.0) as i32);
        worst = worst.max((m.forward(&x)[0] - q.forward(&raw)[0] as f32 / 1000.0).abs());
    }
    assert!(worst < 0.01, "largest action difference {worst} m/s²");
}

#[test]
fn the_layer_requantisation_is_the_saturated_i64_one_for_every_shift() {
    let mut s = 0x9e37_79b9u32;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s
    };
    for shift in 1..=62u8 {
        for m in [0, 1, 1 << 30, (1 << 30) + 12_345, i32::MAX] {
            let r = Requant { multiplier: m, shift };
            let mut xs = [0, 1, -1, 2, -2, i32::MAX, i32::MIN, i32::MAX - 1, i32::MIN + 1].to_vec();
            xs.extend((0..200).map(|_| next() as i32));
            // the rounding boundaries: x·M exactly at half an output step, and one off
            if m > 0 {
                let half = 1i64 << (shift - 1);
                for k in [-3i64, -1, 1, 3] {
                    let x = (k * half) / m as i64;
                    xs.extend([x - 1, x, x + 1].map(|v| v.clamp(i32::MIN as i64, i32::MAX as i64) as i32));
                }
            }
            for x in xs {
                let exact = r.apply(x).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
                assert_eq!(r.apply_layer(x), exact, "x {x}, M {m}, s {shift}");
            }
        }
    }
}

#[test]
fn trained_like_layers_take_the_32_bit_path() {
    let q = quantized(&toy_policy());
    for s in q.l1.shift.iter().chain(&q.l2.shift).chain(&q.l3.shift) {
        assert!(infer::FAST_SHIFTS.contains(s), "shift {s}");
    }
}

#[test]
fn the_reference_kernel_hands_every_row_its_sum_once() {
    let q = quantized(&toy_policy());
    let x: [i16; 16] = core::array::from_fn(|i| (i as i16 - 8) * 4001);
    let mut seen = [0u8; 16];
    let mut acc = [0i32; 16];
    Reference.sums(&q.l2.weight, &x, |o, s| {
        seen[o] += 1;
        acc[o] = s;
    });
    assert_eq!(seen, [1; 16]);
    for (o, row) in q.l2.weight.iter().enumerate() {
        assert_eq!(acc[o], row.iter().zip(&x).map(|(&w, &v)| w as i32 * v as i32).sum::<i32>());
    }
}

#[test]
fn the_16_bit_high_multiply_is_the_i64_one() {
    let edges =
        [0, 1, -1, 0xffff, -0xffff, 0x10000, -0x10000, 0x7fff_ffff, i32::MIN, i32::MIN + 1, 1 << 30, -(1 << 30)];
    let mut s = 0x2545_f491u32;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s as i32
    };
    let mut xs = edges.to_vec();
    xs.extend((0..2000).map(|_| next()));
    for &a in &xs {
        for &b in edges.iter().chain(&xs[..300]) {
            let exact = ((a as i64 * b as i64) >> 32) as i32;
            assert_eq!(infer::mul_high_16(a, b), exact, "{a} * {b}");
            assert_eq!(infer::mul_high(a, b), exact, "{a} * {b}");
        }
    }
}

#[test]
fn the_q8_header_carries_the_float_scale_and_bad_requantisers_are_refused() {
    let q = quantized(&toy_policy());
    let meta = Metadata::default();
    let bytes = q.to_model_bytes(&meta).unwrap();
    // The header's float scale is the integer one in m/s²: 2000 mm/s² → 2.0.
    assert_eq!(q.action_scale_mm, 2_000);
    assert_eq!(crate::model::read_header(&bytes).unwrap().action_scale, 2.0);
    // An input requantiser with a negative multiplier, or a shift outside 1..=62, is refused; a
    // zero multiplier (a zero scale) is not.
    for (multiplier, shift, ok) in
        [(-1, 40, false), (0, 40, true), (1 << 30, 0, false), (1 << 30, 62, true), (1 << 30, 63, false)]
    {
        let mut bad = q.clone();
        bad.input[0] = Requant { multiplier, shift };
        let bytes = bad.to_model_bytes(&meta).unwrap();
        let got = QActor::<16, 16>::zeroed().decode_into(&bytes).map(|_| ());
        assert_eq!(got.is_ok(), ok, "multiplier {multiplier}, shift {shift}: {got:?}");
        if !ok {
            assert_eq!(got, Err(Error::BadWeights));
        }
    }
}

#[test]
fn out_of_range_shifts_requantise_as_the_largest() {
    // A shift of 0 or above 62 (no decoded file has one) is treated as 62, in both the i64 form
    // and the layer form.
    for x in [i32::MIN, -123_456_789, -1, 0, 1, 987_654_321, i32::MAX] {
        let at = |shift: u8| Requant { multiplier: i32::MAX, shift };
        for shift in [0u8, 63, 200] {
            assert_eq!(at(shift).apply(x), at(62).apply(x), "x {x}, shift {shift}");
            assert_eq!(at(shift).apply_layer(x), at(62).apply_layer(x), "x {x}, shift {shift}");
        }
    }
}

#[test]
fn a_saturated_mean_commands_the_whole_scale_rounded() {
    // Zero weights and a final bias past +8 in Q3.12: the mean clamps at 8.0, tanh saturates at
    // 32767, and the command is (2000 · 32767 + 2^14) >> 15 = 2000 mm/s² (1999 without the
    // rounding term); a bias past −8 gives −2000.
    for (bias, want) in [(40_000, 2_000), (-40_000, -2_000), (0, 0)] {
        let mut q = QActor::<16, 16>::zeroed();
        q.input = [Requant { multiplier: 1 << 30, shift: 40 }; 3];
        q.l3.bias = [bias];
        q.l3.multiplier = [1 << 30];
        q.l3.shift = [30];
        q.action_scale_mm = 2_000;
        assert_eq!(q.forward(&[10_000, 10_000, 20_000]), [want], "bias {bias}");
    }
}

#[test]
fn clamped_requantisation_saturates_at_both_ends() {
    let r = Requant { multiplier: 1 << 30, shift: 30 };
    assert_eq!(
        [r.apply_clamped(-50, -10, 10), r.apply_clamped(50, -10, 10), r.apply_clamped(7, -10, 10)],
        [-10, 10, 7]
    );
    assert_eq!([r.apply_clamped(-10, -10, 10), r.apply_clamped(10, -10, 10)], [-10, 10]);
}

#[test]
fn a_dense_layers_forward_is_its_reference_kernel_forward() {
    let q = quantized(&toy_policy());
    let x: [i16; 16] = core::array::from_fn(|i| (i as i16 - 8) * 1_000);
    let (mut a, mut b) = ([0i16; 16], [0i16; 16]);
    q.l2.forward(&x, &mut a, 0, infer::ACT_MAX);
    q.l2.forward_with(&Reference, &x, &mut b, 0, infer::ACT_MAX);
    assert_eq!(a, b);
    assert!(a.iter().any(|&v| v != 0), "{a:?}");
}

#[test]
fn error_feedback_over_uncorrelated_inputs_rounds_to_nearest() {
    // A diagonal factor carries nothing from one input to the next: the same integers as `quantize`.
    let m = toy_policy();
    let (cal, means) = calibrated(&m);
    let diagonal =
        |n: usize| -> [f64; 256] { core::array::from_fn(|ij| if ij < n * n && ij % (n + 1) == 0 { 0.7 } else { 0.0 }) };
    let (u1, u2) = (diagonal(OBS_DIM), diagonal(16));
    let feedback = Feedback { input: &u1[..OBS_DIM * OBS_DIM], hidden1: &u2, hidden2: &u2 };
    let mut q = QActor::<16, 16>::zeroed();
    quantize_with_feedback(&m, &cal, &means, &feedback, &mut q).unwrap();
    assert_eq!(q, quantized(&m));
    // A factor of the wrong size is refused.
    let short = Feedback { input: &u1[..OBS_DIM], ..feedback };
    assert_eq!(quantize_with_feedback(&m, &cal, &means, &short, &mut q), Err(Error::BadWeights));
}

#[test]
fn error_feedback_carries_a_rounding_error_onto_an_input_that_moves_with_it() {
    // Two inputs that move together (x0 ≈ x1, covariance [[1, 0.99], [0.99, 1]]) and a row of
    // 0.4 steps each: rounding each to nearest gives 0 and 0, off by 0.8 steps of their common
    // value; feedback rounds the first down and carries its error onto the second, which rounds up.
    let c = [[1.0, 0.99], [0.99, 1.0]];
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    let inv = [[c[1][1] / det, -c[0][1] / det], [-c[1][0] / det, c[0][0] / det]];
    // Uᵀ U = C⁻¹ with U upper: u00² = inv00, u00·u01 = inv01, u01² + u11² = inv11.
    let u00 = libm::sqrt(inv[0][0]);
    let u01 = inv[0][1] / u00;
    let u = [u00, u01, 0.0, libm::sqrt(inv[1][1] - u01 * u01)];
    let mut q = [0i8; 2];
    assert!(quantise::round_with_feedback(&[0.4, 0.4], 1.0, &[1.0, 1.0], &u, &mut q));
    assert_eq!(q, [0, 1]);
    // The output's mean-square error over the covariance: 0.045 against nearest's 0.64.
    let mse = |d: [f64; 2]| d[0] * d[0] * c[0][0] + 2.0 * d[0] * d[1] * c[0][1] + d[1] * d[1] * c[1][1];
    assert!(mse([-0.4, 0.6]) < mse([-0.4, -0.4]) / 10.0);
}
