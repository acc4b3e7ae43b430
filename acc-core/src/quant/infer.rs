//! Integer-only inference: the code that runs on the ECU. No float type appears in this file
//! (a test reads it and checks), so it runs unchanged on a Cortex-M0 without FPU.
//!
//! Number formats:
//!
//! * sensor inputs: `i32` in mm/s and mm;
//! * activations: `i16`, symmetric, one scale per tensor (per input feature for the input);
//! * weights: symmetric, one scale per output channel: `i16` in the first layer, each row's sum
//!   of magnitudes at most [`ROW_L1_MAX`] (its inputs are absolute speeds and gaps whose
//!   difference is what matters: an `i8` row cannot resolve it at highway speed), `i8` in the
//!   others; biases: `i32` at the accumulator's scale; accumulators: `i32`;
//! * requantisation: `y = (x · M + 2^(s-1)) >> s` with a 31-bit multiplier `M` and shift `s`
//!   (the rounding rule: **round half toward +∞**, the arithmetic shift floors), then saturation
//!   to the target range. The inputs compute it in `i64` ([`Requant::apply`]); the layers with
//!   [`Requant::apply_layer`], which for the shifts trained layers have ([`FAST_SHIFTS`]) gives
//!   the same integer from a 32-bit high multiply and a 32-bit shift;
//! * the pre-tanh mean in Q3.12 (`i32`, 1.0 = 4096), the integer tanh in Q15, the action in mm/s².

use super::kernel::{DenseKernel, LayerOutput, Reference};
use crate::{ACT_DIM, OBS_DIM, observation::Layout};

/// One requantisation step `x · M / 2^s`, rounded half toward +∞.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Requant {
    /// The multiplier `M`, in `[2^30, 2^31)` (or 0 for a zero scale).
    pub multiplier: i32,
    /// The right shift `s`, in `1..=62`.
    pub shift: u8,
}

impl Requant {
    /// `(x · M + 2^(s-1)) >> s`. `|x · M| < 2^62` and the rounding term `≤ 2^61`, so the `i64`
    /// arithmetic cannot overflow; shifts outside `1..=62` are treated as 62.
    #[inline]
    pub fn apply(self, x: i32) -> i64 {
        let s = if self.shift == 0 || self.shift > 62 { 62 } else { self.shift as u32 };
        let prod = x as i64 * self.multiplier as i64;
        (prod + (1i64 << (s - 1))) >> s
    }

    /// [`Requant::apply`] saturated to `i32`, for a layer. For a shift in [`FAST_SHIFTS`] (every
    /// layer of every trained policy so far: 36–42) in 32-bit arithmetic: `hi = ⌊x·M / 2^32⌋`
    /// ([`mul_high`]: one `SMMUL` on a Cortex-M4), then `((hi >> (s − 33)) + 1) >> 1`. That is the
    /// same integer, because nested floor divisions by powers of two compose:
    /// `⌊(x·M + 2^(s-1)) / 2^s⌋ = ⌊(⌊⌊x·M / 2^32⌋ / 2^(s-33)⌋ + 1) / 2⌋` for `s ≥ 33` (a test
    /// checks it against `apply` over every shift and extreme inputs). No overflow: `|hi| ≤ 2^30`.
    /// Other shifts (a layer whose accumulator step is a quarter of an output step or more:
    /// degenerate, untrained policies) take the `i64` form.
    #[inline]
    pub fn apply_layer(self, x: i32) -> i32 {
        let u = (self.shift as u32).wrapping_sub(33);
        if u < 30 { ((mul_high(x, self.multiplier) >> u) + 1) >> 1 } else { self.apply_saturated(x) }
    }

    /// [`Requant::apply`] saturated to `i32`: [`Requant::apply_layer`]'s rare path, kept out of
    /// line so that the layers' loops hold only the 32-bit one.
    #[cold]
    #[inline(never)]
    fn apply_saturated(self, x: i32) -> i32 {
        self.apply(x).clamp(i32::MIN as i64, i32::MAX as i64) as i32
    }

    /// [`Requant::apply`] saturated to `[lo, hi]`.
    #[inline]
    pub fn apply_clamped(self, x: i32, lo: i32, hi: i32) -> i32 {
        let y = self.apply(x);
        if y < lo as i64 {
            lo
        } else if y > hi as i64 {
            hi
        } else {
            y as i32
        }
    }
}

/// `⌊a·b / 2^32⌋`, the high word of the 64-bit product.
#[inline]
pub fn mul_high(a: i32, b: i32) -> i32 {
    // ARMv6-M (Cortex-M0) has no 32×32→64 multiply, and the `i64` product calls a 64×64
    // routine (`__aeabi_lmul`, ≈ 40 instructions); stable Rust has no cfg for the instruction,
    // and these are the Arm cores without compare-and-swap. Elsewhere one instruction (`SMMUL`).
    #[cfg(all(target_arch = "arm", not(target_has_atomic = "32")))]
    return mul_high_16(a, b);
    #[cfg(not(all(target_arch = "arm", not(target_has_atomic = "32"))))]
    return ((a as i64 * b as i64) >> 32) as i32;
}

/// [`mul_high`] from four 16×16 products in 32-bit arithmetic (Hacker's Delight, `mulhs`):
/// `a = a_h·2^16 + a_l` with `a_l` unsigned, likewise `b`. No partial result overflows `i32`
/// (`|a_h·b_l| + 2^16 ≤ 2^31 − 1`); a test checks it against the `i64` product.
#[inline]
pub fn mul_high_16(a: i32, b: i32) -> i32 {
    let (ah, al) = (a >> 16, a & 0xffff);
    let (bh, bl) = (b >> 16, b & 0xffff);
    let low = ((al as u32 * bl as u32) >> 16) as i32;
    let m1 = ah * bl + low;
    let m2 = al * bh + (m1 & 0xffff);
    ah * bh + (m1 >> 16) + (m2 >> 16)
}

/// The shifts for which [`Requant::apply_layer`] computes in 32 bits: from 33, where that form
/// equals the `i64` one, to 62, the largest a file may hold.
pub const FAST_SHIFTS: core::ops::RangeInclusive<u8> = 33..=62;

/// Largest activation magnitude.
pub const ACT_MAX: i32 = i16::MAX as i32;
/// Largest bias magnitude a quantiser may emit: with `i16` activations and `i8` weights a layer
/// of up to [`MAX_WIDTH`] inputs keeps its accumulator inside `i32`.
pub const BIAS_MAX: i32 = 1 << 30;
/// The widest layer input whose `i32` accumulator cannot overflow:
/// `MAX_WIDTH · 127 · 32767 + 2^30 ≤ i32::MAX`.
pub const MAX_WIDTH: usize = 258;

/// Largest sum of weight magnitudes of one first-layer (`i16`) row: with `i16` inputs its
/// products sum to at most `2^15 · 32767 < 2^30`, so with the bias (`≤ BIAS_MAX`) the `i32`
/// accumulator cannot overflow, whatever the input width.
pub const ROW_L1_MAX: i32 = 1 << 15;

/// A quantised layer's weight type: `i8` (the hidden and output layers, whose products a
/// target's kernel may compute, and a first layer written in the `Q8` format) or `i16` (the first
/// layer as the quantiser writes it by default). A first layer of either runs the portable loop.
pub trait Weight: Copy + Into<i32> + PartialEq + core::fmt::Debug + sealed::Sealed {
    /// The type's name in Rust source (`"i8"`, `"i16"`), for code generated around a policy.
    const NAME: &'static str;
    /// Zero.
    const ZERO: Self;
    /// The largest magnitude a quantiser writes (the most negative value is never written).
    const MAX: i32;
    /// `v`, which the caller has checked lies within `±MAX`.
    fn from_checked(v: i32) -> Self;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for i8 {}
    impl Sealed for i16 {}
}

impl Weight for i8 {
    const NAME: &'static str = "i8";
    const ZERO: i8 = 0;
    const MAX: i32 = i8::MAX as i32;
    fn from_checked(v: i32) -> i8 {
        v as i8
    }
}

impl Weight for i16 {
    const NAME: &'static str = "i16";
    const ZERO: i16 = 0;
    const MAX: i32 = i16::MAX as i32;
    fn from_checked(v: i32) -> i16 {
        v as i16
    }
}

/// `tanh` input format: Q3.12.
pub const TANH_IN_FRAC_BITS: u32 = 12;
/// `tanh` output format: Q15 (32767 ≈ 1).
pub const TANH_ONE: i32 = 1 << 15;

/// `round(32768 · tanh(k / 32))` for `k = 0..172`, capped at 32767: from `k = 171` on every entry
/// is 32767, so the table stops after the first of them ([`tanh_q15`] returns 32767 past its
/// end, the value every later entry and interpolation between them would give; a test checks
/// the entries and the cut against `libm`).
#[rustfmt::skip]
pub(crate) const TANH_Q15: [i16; 172] = [
    0, 1024, 2045, 3063, 4075, 5079, 6073, 7056, 8025, 8980, 9919, 10840, 11743, 12625, 13486, 14326,
    15143, 15936, 16706, 17452, 18173, 18870, 19542, 20189, 20813, 21411, 21986, 22538, 23066, 23571, 24054, 24516,
    24956, 25376, 25776, 26157, 26519, 26864, 27191, 27502, 27797, 28076, 28341, 28592, 28830, 29055, 29268, 29470,
    29660, 29840, 30010, 30170, 30322, 30465, 30600, 30727, 30847, 30960, 31067, 31167, 31262, 31351, 31435, 31515,
    31589, 31659, 31726, 31788, 31846, 31901, 31953, 32002, 32048, 32091, 32132, 32170, 32206, 32240, 32271, 32301,
    32329, 32356, 32381, 32404, 32426, 32447, 32466, 32484, 32501, 32517, 32532, 32547, 32560, 32573, 32584, 32596,
    32606, 32616, 32625, 32634, 32642, 32649, 32657, 32663, 32670, 32676, 32681, 32686, 32691, 32696, 32700, 32704,
    32708, 32712, 32715, 32718, 32721, 32724, 32727, 32729, 32732, 32734, 32736, 32738, 32740, 32741, 32743, 32745,
    32746, 32747, 32749, 32750, 32751, 32752, 32753, 32754, 32755, 32755, 32756, 32757, 32758, 32758, 32759, 32759,
    32760, 32760, 32761, 32761, 32762, 32762, 32762, 32763, 32763, 32763, 32764, 32764, 32764, 32764, 32765, 32765,
    32765, 32765, 32765, 32766, 32766, 32766, 32766, 32766, 32766, 32766, 32766, 32767,
];

/// Integer `tanh`: Q3.12 in, Q15 out, by linear interpolation in a table of
/// `round(32768 · tanh(k / 32))` (`TANH_Q15`; step 1/32 on `[0, 8)`, odd symmetry, saturated at
/// ±32767 where the table ends, at `|x| ≥ 171/32 ≈ 5.3`, from where every value is 32767). Error against the real `tanh`:
/// at most `3·10⁻⁴` (interpolation `≤ h²/8 · max|tanh''| = 9.4·10⁻⁵`, table and arithmetic
/// rounding `≤ 4.6·10⁻⁵`, plus the Q3.12 input's own resolution); a test sweeps every input.
#[inline]
pub fn tanh_q15(x_q12: i32) -> i32 {
    let neg = x_q12 < 0;
    let ax = x_q12.unsigned_abs();
    // 1/32 in Q12 is 128: index = |x| / 128, fraction in 1/128ths.
    let idx = (ax >> 7) as usize;
    let frac = (ax & 127) as i32;
    let y = match (TANH_Q15.get(idx), TANH_Q15.get(idx + 1)) {
        (Some(&a), Some(&b)) => a as i32 + (((b as i32 - a as i32) * frac + 64) >> 7),
        _ => ACT_MAX,
    };
    if neg { -y } else { y }
}

/// A dense layer of `W` weights (`i8` unless said) with per-output-channel requantisation.
///
/// `repr(C, align(4))`: the weights come first and start on a word, wherever the layer lives (a
/// `static`, a decoded copy in a C caller's storage), so word-wide kernels can load four at a
/// time (firmware-sim's acc-kernels check the alignment and fall back to the reference without it).
#[derive(Debug, Clone, PartialEq)]
#[repr(C, align(4))]
pub struct QDense<const I: usize, const O: usize, W = i8> {
    /// `weight[o][i]`.
    pub weight: [[W; I]; O],
    /// Biases at the accumulator's scale.
    pub bias: [i32; O],
    /// Accumulator → output requantisation multipliers `M`, per output channel.
    pub multiplier: [i32; O],
    /// Accumulator → output requantisation shifts `s`, per output channel (apart from the
    /// multipliers: an array of [`Requant`] would pad each to 8 bytes, 3 of them wasted in flash).
    pub shift: [u8; O],
}

impl<const I: usize, const O: usize, W: Weight> QDense<I, O, W> {
    /// All zeros.
    pub const fn zeroed() -> Self {
        QDense { weight: [[W::ZERO; I]; O], bias: [0; O], multiplier: [0; O], shift: [31; O] }
    }

    /// Output channel `o`'s requantisation (`None` past the last channel).
    #[inline]
    pub fn requant(&self, o: usize) -> Option<Requant> {
        Some(Requant { multiplier: *self.multiplier.get(o)?, shift: *self.shift.get(o)? })
    }

    /// Sets output channel `o`'s requantisation (nothing past the last channel).
    pub fn set_requant(&mut self, o: usize, r: Requant) {
        if let (Some(m), Some(s)) = (self.multiplier.get_mut(o), self.shift.get_mut(o)) {
            (*m, *s) = (r.multiplier, r.shift);
        }
    }

    /// Writes `y_o = clamp(requant_o(bias_o + s), lo, hi)` for the row sum `s` of output `o`:
    /// how every layer turns an accumulator into its output, whatever computed the sum. The sum
    /// saturates in `i32`, which for a decoded layer never happens (`|bias| ≤ 2^30`, and each
    /// weight type's bound keeps `|s| < 2^30`).
    #[inline]
    pub(crate) fn output<T: LayerOutput>(&self, o: usize, s: i32, y: &mut [T; O], lo: i32, hi: i32) {
        if let (Some(yo), Some(&b), Some(rq)) = (y.get_mut(o), self.bias.get(o), self.requant(o)) {
            *yo = T::from_saturated(rq.apply_layer(s.saturating_add(b)).max(lo).min(hi));
        }
    }

    /// The first layer: `acc_o = bias_o + Σ_i w_oi x_i` in `i32` (one multiply-accumulate at a
    /// time, in index order), requantised into `[lo, hi]`. No kernel choice: its `I·O` products
    /// are a small share of a step's, and its rows are bounded by [`ROW_L1_MAX`], not by their
    /// width.
    #[inline]
    pub fn forward_first<T: LayerOutput>(&self, x: &[i16; I], y: &mut [T; O], lo: i32, hi: i32) {
        for (o, row) in self.weight.iter().enumerate() {
            let mut s: i32 = 0;
            for (&w, &xi) in row.iter().zip(x) {
                s += w.into() * xi as i32;
            }
            self.output(o, s, y, lo, hi);
        }
    }
}

impl<const I: usize, const O: usize> QDense<I, O> {
    /// `acc_o = bias_o + Σ_i w_oi x_i` in `i32`, then requantised into `[lo, hi]` (the
    /// [`Reference`] kernel's products); `y` is `i16` (hidden activations) or `i32`.
    #[inline]
    pub fn forward<T: LayerOutput>(&self, x: &[i16; I], y: &mut [T; O], lo: i32, hi: i32) {
        self.forward_with(&Reference, x, y, lo, hi);
    }
}

/// The quantised actor `IN → H1 → H2 → OUT`, integer only; its first layer's weights are `W1`
/// (`i16` as the quantiser writes them unless asked, `i8` for a smaller image where they suffice).
#[derive(Debug, Clone, PartialEq)]
pub struct QMlp<const IN: usize, const H1: usize, const H2: usize, const OUT: usize, W1 = i16> {
    /// Sensor (mm, mm/s) → `i16` input activation, per feature.
    pub input: [Requant; IN],
    /// First layer; output `i16` after ReLU.
    pub l1: QDense<IN, H1, W1>,
    /// Second layer; output `i16` after ReLU.
    pub l2: QDense<H1, H2>,
    /// Output layer; output the pre-tanh mean in Q3.12.
    pub l3: QDense<H2, OUT>,
    /// The output scale in mm/s² (2000 for `2·tanh`).
    pub action_scale_mm: i32,
    /// What the inputs are (its [`width`](Layout::width) is `IN`), recorded in the model file.
    pub observation: Layout,
}

/// The quantised actor of this crate's environment: `OBS_DIM` readings → `H1` → `H2` → one
/// acceleration (`ACT_DIM`); what the controller, the images and the C library run.
/// `IN` is the input width of the policy's [`Layout`] (the paper's `OBS_DIM` unless said).
pub type QActor<const H1: usize, const H2: usize, const IN: usize = OBS_DIM, W1 = i16> = QMlp<IN, H1, H2, ACT_DIM, W1>;

impl<const IN: usize, const H1: usize, const H2: usize, const OUT: usize, W1: Weight> QMlp<IN, H1, H2, OUT, W1> {
    /// All zeros.
    pub const fn zeroed() -> Self {
        QMlp {
            input: [Requant { multiplier: 0, shift: 31 }; IN],
            l1: QDense::zeroed(),
            l2: QDense::zeroed(),
            l3: QDense::zeroed(),
            action_scale_mm: 0,
            observation: Layout::PAPER,
        }
    }

    /// The action in mm/s² for sensor readings in mm/s and mm: `round(scale · tanh(mean) / 2^15)`.
    pub fn forward(&self, raw: &[i32; IN]) -> [i32; OUT] {
        self.forward_with(&Reference, raw)
    }

    /// [`QMlp::forward`] with `kernel`'s products (which give the reference's, by contract).
    pub fn forward_with<K: DenseKernel>(&self, kernel: &K, raw: &[i32; IN]) -> [i32; OUT] {
        let mut x = [0i16; IN];
        for ((xi, &r), rq) in x.iter_mut().zip(raw).zip(&self.input) {
            *xi = rq.apply_clamped(r, -ACT_MAX, ACT_MAX) as i16;
        }
        let mut h1 = [0i16; H1];
        self.l1.forward_first(&x, &mut h1, 0, ACT_MAX);
        let mut h2 = [0i16; H2];
        self.l2.forward_with(kernel, &h1, &mut h2, 0, ACT_MAX);
        let mut mean = [0i32; OUT];
        // Beyond ±8 the tanh is saturated: clamp there, so nothing overflows downstream.
        self.l3.forward_with(kernel, &h2, &mut mean, -(8 << TANH_IN_FRAC_BITS), 8 << TANH_IN_FRAC_BITS);
        let scale = self.action_scale_mm.clamp(0, 1 << 16);
        mean.map(|m| (scale * tanh_q15(m) + (TANH_ONE >> 1)) >> 15)
    }
}
