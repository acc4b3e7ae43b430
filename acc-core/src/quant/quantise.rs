//! The post-training quantiser: weights to `i16` (first layer) or `i8` (the others) per output
//! channel, biases to `i32`, scales to integer multipliers and shifts. This part uses floats; it
//! runs on the host once.
//!
//! Scales: an input feature `i` maps `[-m_i, m_i]` (the calibrated maximum times
//! [`HEADROOM`]) onto `±32767`; likewise each hidden layer's post-ReLU output. Input scales are
//! folded into the first layer's weights before they are quantised, so one accumulator scale
//! per output channel remains. Values beyond the calibrated range saturate. A row's weight scale
//! maps its largest magnitude onto the type's largest (`±127`, `±32767`), or, in the first layer,
//! its sum of magnitudes onto [`ROW_L1_MAX`](infer::ROW_L1_MAX) less one per input (what rounding
//! may add) where that is the coarser, so that no accumulator can overflow; and never so fine
//! that the row's bias leaves [`BIAS_MAX`](infer::BIAS_MAX) (a unit whose bias dwarfs its
//! weights, at the `i16` first layer's fine step).
//!
//! Why the first layer is wider: its inputs are absolute speeds (to 36 m/s on the lead families)
//! and gaps, and the policy reacts to their differences, so its pre-activations are sums of large
//! terms that nearly cancel. Rounding each weight to one of ±127 steps errs by up to 0.4 % of the
//! row's largest term, times speeds of 30 m/s: measured on the 7-input policies trained on the
//! lead families, that alone moved the action by up to 0.19 m/s² (layers 2 and 3 by ≤ 0.05).
//!
//! Bias correction: rounding a row's weights errs by `Σ_i (w_q,i − w_i/s_w) · x_i` accumulator
//! steps, whose expectation over the calibration data is the same sum at the mean input; each
//! integer bias absorbs it (`b_q = round(b/s_w − that)`), so the layer is right on average. A
//! first layer computing a near-cancelling difference of the two speeds, or a wide layer whose
//! rounding errors add up one way, is off by a steady amount that the correction removes.
//!
//! Error feedback ([`quantize_with_feedback`], [`Feedback`]): instead of each weight to its
//! nearest integer, a row's weights are rounded one input at a time and each error is carried
//! onto the inputs not yet rounded, weighted by the calibration data's covariance (GPTQ), so that
//! what is left is the row's error where its inputs do not move together. A row whose carried
//! targets leave the weight type's range, or whose rounded magnitudes would pass the first
//! layer's bound, is rounded to nearest instead, so every bound above holds either way.

use super::{
    Calibration, HEADROOM, Means,
    infer::{self, QDense, QMlp, Requant, Weight},
};
use crate::{
    Error,
    policy::{Dense, Mlp},
};

/// The integer multiplier and shift closest to the real factor `r > 0`: `r ≈ M / 2^s`,
/// `M ∈ [2^30, 2^31)`.
pub fn requant_of(r: f64) -> Result<Requant, Error> {
    if r == 0.0 {
        return Ok(Requant { multiplier: 0, shift: 31 });
    }
    if !(r.is_finite() && r > 0.0) {
        return Err(Error::BadWeights);
    }
    let mut s: i32 = 0;
    let mut m = r;
    while m < (1u64 << 30) as f64 {
        m *= 2.0;
        s += 1;
    }
    while m >= (1u64 << 31) as f64 {
        m /= 2.0;
        s -= 1;
    }
    let mut mi = libm::round(m) as i64;
    if mi == 1i64 << 31 {
        mi >>= 1;
        s -= 1;
    }
    if !(1..=62).contains(&s) {
        return Err(Error::BadWeights);
    }
    Ok(Requant { multiplier: mi as i32, shift: s as u8 })
}

fn round_i32(x: f64, limit: i32) -> Result<i32, Error> {
    let r = libm::round(x);
    if !r.is_finite() || libm::fabs(r) > limit as f64 { Err(Error::BadWeights) } else { Ok(r as i32) }
}

/// Quantises one layer whose input has per-feature scales `s_in` (SI units per LSB) and mean
/// `mean_in` (SI units), and whose output goes to scale `s_out` (per LSB); with `row_l1`, each
/// row's rounded magnitudes sum to at most that.
fn quantize_dense<const I: usize, const O: usize, W: Weight>(
    d: &Dense<I, O>,
    s_in: &[f64; I],
    mean_in: &[f64; I],
    s_out: f64,
    row_l1: Option<i32>,
    feedback: Option<&[f64]>,
    q: &mut QDense<I, O, W>,
) -> Result<(), Error> {
    if feedback.is_some_and(|u| u.len() != I * I) {
        return Err(Error::BadWeights);
    }
    for o in 0..O {
        // Fold the input scales into the row, then pick the row's weight scale.
        let row: [f64; I] = core::array::from_fn(|i| d.weight[o][i] as f64 * s_in[i]);
        let max = row.iter().fold(0.0f64, |m, w| libm::fmax(m, libm::fabs(*w)));
        // Rounding adds at most ½ a step per weight, so a sum of `l1 − I` steps stays within `l1`.
        let sum: f64 = row.iter().map(|w| libm::fabs(*w)).sum();
        let by_sum = row_l1.map_or(0.0, |l1| sum / (l1 as f64 - I as f64));
        // A bias large against the row's weights (a unit nearly constant over its inputs) must
        // still fit its integer, with room for the correction below (`≤ I/2 · 32767 < 2^20`).
        let by_bias = libm::fabs(d.bias[o] as f64) / (infer::BIAS_MAX - (1 << 20)) as f64;
        let s_w = if max > 0.0 { libm::fmax(libm::fmax(max / W::MAX as f64, by_sum), by_bias) } else { 1.0 };
        let nearest = |qw: &mut [W; I]| -> Result<(), Error> {
            for (qw, w) in qw.iter_mut().zip(&row) {
                *qw = W::from_checked(round_i32(w / s_w, W::MAX)?);
            }
            Ok(())
        };
        match feedback {
            None => nearest(&mut q.weight[o])?,
            Some(u) => {
                if !round_with_feedback(&row, s_w, s_in, u, &mut q.weight[o])
                    || row_l1
                        .is_some_and(|l1| q.weight[o].iter().map(|&w| Into::<i32>::into(w).abs()).sum::<i32>() > l1)
                {
                    nearest(&mut q.weight[o])?;
                }
            }
        }
        // Accumulator scale = s_w (the input scales are folded in); the bias absorbs the
        // rounded weights' expected error at the mean input.
        let err: f64 =
            (0..I).map(|i| (Into::<i32>::into(q.weight[o][i]) as f64 - row[i] / s_w) * mean_in[i] / s_in[i]).sum();
        q.bias[o] = round_i32(d.bias[o] as f64 / s_w - err, infer::BIAS_MAX)?;
        q.set_requant(o, requant_of(s_w / s_out)?);
    }
    Ok(())
}

/// The scale (units per LSB) of an `i16` activation whose calibrated largest magnitude is `m`:
/// `[-m, m]` widened by [`HEADROOM`] onto `±32767` (a range never seen: one unit).
pub fn activation_scale(m: f32) -> f64 {
    let act = infer::ACT_MAX as f64;
    if m > 0.0 { HEADROOM as f64 * m as f64 / act } else { 1.0 / act }
}

/// Post-training quantisation of `mlp` with the ranges in `cal` and the bias correction of the
/// mean layer inputs in `means`, its first layer's weights `W1` (`i16` unless a smaller image is
/// worth the precision: `i8`, the [`Q8`](crate::model::NumberFormat::Q8) format).
pub fn quantize<const IN: usize, const H1: usize, const H2: usize, const OUT: usize, W1: Weight>(
    mlp: &Mlp<IN, H1, H2, OUT>,
    cal: &Calibration<IN>,
    means: &Means<IN, H1, H2>,
    q: &mut QMlp<IN, H1, H2, OUT, W1>,
) -> Result<(), Error> {
    quantize_rounded(mlp, cal, means, None, q)
}

/// [`quantize`], each row's weights rounded with error feedback ([`Feedback`]) instead of to
/// the nearest integer each.
///
/// # Errors
/// As [`quantize`], and [`Error::BadWeights`] where a factor's length is not its layer's
/// inputs squared.
pub fn quantize_with_feedback<const IN: usize, const H1: usize, const H2: usize, const OUT: usize, W1: Weight>(
    mlp: &Mlp<IN, H1, H2, OUT>,
    cal: &Calibration<IN>,
    means: &Means<IN, H1, H2>,
    feedback: &Feedback<'_>,
    q: &mut QMlp<IN, H1, H2, OUT, W1>,
) -> Result<(), Error> {
    quantize_rounded(mlp, cal, means, Some(feedback), q)
}

fn quantize_rounded<const IN: usize, const H1: usize, const H2: usize, const OUT: usize, W1: Weight>(
    mlp: &Mlp<IN, H1, H2, OUT>,
    cal: &Calibration<IN>,
    means: &Means<IN, H1, H2>,
    feedback: Option<&Feedback<'_>>,
    q: &mut QMlp<IN, H1, H2, OUT, W1>,
) -> Result<(), Error> {
    if !mlp.is_finite() {
        return Err(Error::BadWeights);
    }
    // Inputs: raw sensors are in mm (1e-3 SI units); the activation has scale s_x.
    let s_x: [f64; IN] = core::array::from_fn(|i| activation_scale(cal.input[i]));
    for (r, s) in q.input.iter_mut().zip(&s_x) {
        *r = requant_of(1e-3 / s)?;
    }
    let s_h1 = activation_scale(cal.hidden1);
    let s_h2 = activation_scale(cal.hidden2);
    let (m_x, m_h1, m_h2) = means.means();
    let (f1, f2, f3) = feedback.map_or((None, None, None), |f| (Some(f.input), Some(f.hidden1), Some(f.hidden2)));
    quantize_dense(&mlp.l1, &s_x, &m_x, s_h1, Some(infer::ROW_L1_MAX), f1, &mut q.l1)?;
    quantize_dense(&mlp.l2, &[s_h1; H1], &m_h1, s_h2, None, f2, &mut q.l2)?;
    let s_mean = 1.0 / (1u32 << infer::TANH_IN_FRAC_BITS) as f64;
    quantize_dense(&mlp.l3, &[s_h2; H2], &m_h2, s_mean, None, f3, &mut q.l3)?;
    q.action_scale_mm = round_i32(mlp.action_scale as f64 * 1000.0, 1 << 16)?;
    q.observation = mlp.observation;
    Ok(())
}

/// Error-feedback rounding (GPTQ: Frantar et al., 2022, "Optimal Brain Compression" and
/// "GPTQ"): for each layer, the upper Cholesky factor `U` of the inverse of its inputs'
/// (damped) covariance over the calibration observations, row-major, `I × I`, in the float
/// layer's units (SI units for the inputs, the activations for the hidden layers): `Uᵀ U = C⁻¹`.
///
/// A row's weights are rounded one input at a time; each rounding error is carried onto the
/// inputs not yet rounded in the proportion the covariance says they can stand in for it, so
/// that the row's output errs as little as the calibration data allows (in the mean square, the
/// mean error being the bias correction's). Where inputs move together (the first layer's
/// absolute speeds) the errors cancel instead of adding.
#[derive(Debug, Clone, Copy)]
pub struct Feedback<'a> {
    /// The first layer's factor (`IN × IN`).
    pub input: &'a [f64],
    /// The second layer's (`H1 × H1`).
    pub hidden1: &'a [f64],
    /// The third layer's (`H2 × H2`).
    pub hidden2: &'a [f64],
}

/// Rounds the row `row` (in accumulator steps times `s_w`) into `q` with the feedback factor `u`;
/// false where a carried target leaves the weight type's range (the caller then rounds to nearest).
pub(crate) fn round_with_feedback<const I: usize, W: Weight>(
    row: &[f64; I],
    s_w: f64,
    s_in: &[f64; I],
    u: &[f64],
    q: &mut [W; I],
) -> bool {
    let mut target: [f64; I] = core::array::from_fn(|i| row[i] / s_w);
    for i in 0..I {
        let r = libm::round(target[i]);
        if !(r.is_finite() && libm::fabs(r) <= W::MAX as f64) {
            return false;
        }
        q[i] = W::from_checked(r as i32);
        let d = u[i * I + i];
        if d <= 0.0 {
            continue;
        }
        // The error in the float layer's units, carried onto the later inputs' targets.
        let e = (target[i] - r) * s_w / s_in[i] / d;
        for j in i + 1..I {
            target[j] -= e * u[i * I + j] * s_in[j] / s_w;
        }
    }
    true
}
