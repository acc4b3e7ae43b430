//! The dot products of a quantised layer, as a choice: [`Reference`] is the portable kernel
//! (safe, float-free) that defines the results; a target may bring a faster one (the Cortex-M4
//! firmware's DSP kernel) that must give the very same accumulators.
//!
//! Only the products are pluggable: the bias, the saturation and the requantisation stay in
//! [`QDense::forward_with`], so a kernel cannot change how an accumulator becomes an output.

use super::QDense;

/// Computes a layer's accumulators `acc_o = Σ_i w_oi x_i` (no bias).
///
/// An implementation must return exactly the reference's sums for every input: with weights in
/// `[-127, 127]` (the decoder rejects −128) and `I ≤ MAX_WIDTH`, no partial sum overflows `i32`,
/// so any summation order gives the same integer.
pub trait DenseKernel {
    /// Writes `acc[o] = Σ_i weight[o][i] · x[i]`.
    fn accumulate<const I: usize, const O: usize>(&self, weight: &[[i8; I]; O], x: &[i16; I], acc: &mut [i32; O]);
}

/// The portable kernel: one multiply-accumulate at a time, in index order.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Reference;

impl DenseKernel for Reference {
    #[inline]
    fn accumulate<const I: usize, const O: usize>(&self, weight: &[[i8; I]; O], x: &[i16; I], acc: &mut [i32; O]) {
        for (a, row) in acc.iter_mut().zip(weight) {
            let mut s: i32 = 0;
            for (&w, &xi) in row.iter().zip(x) {
                s += w as i32 * xi as i32;
            }
            *a = s;
        }
    }
}

impl<const I: usize, const O: usize> QDense<I, O> {
    /// `acc_o = bias_o + Σ_i w_oi x_i` in `i32` with `kernel`'s products, then requantised into
    /// `[lo, hi]` (what [`QDense::forward`] does with the [`Reference`] kernel).
    #[inline]
    pub fn forward_with<K: DenseKernel>(&self, kernel: &K, x: &[i16; I], y: &mut [i32; O], lo: i32, hi: i32) {
        const { assert!(I <= super::infer::MAX_WIDTH, "layer too wide for i32 accumulators") };
        kernel.accumulate(&self.weight, x, y);
        for ((yo, &b), rq) in y.iter_mut().zip(&self.bias).zip(&self.requant) {
            // |b| ≤ 2^30 and |Σ| ≤ I · 127 · 32768: no overflow for I ≤ MAX_WIDTH; saturate anyway.
            let b = b.clamp(-super::infer::BIAS_MAX, super::infer::BIAS_MAX);
            *yo = rq.apply_clamped(yo.saturating_add(b), lo, hi);
        }
    }
}
