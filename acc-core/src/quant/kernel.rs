//! The dot products of a quantised layer, as a choice: [`Reference`] is the portable kernel
//! (safe, float-free) that defines the results; a target may bring a faster one (the Cortex-M4
//! firmware's DSP kernel) that must give the very same accumulators.
//!
//! Only the products of the `i8` layers (the hidden and output ones) are pluggable: the bias, the
//! saturation and the requantisation stay in [`QDense::forward_with`], so a kernel cannot change
//! how an accumulator becomes an output. The first layer, of either weight type, always runs its own
//! portable loop.
//! A kernel hands each row's sum to a sink as soon as it has it, so no `[i32; O]` buffer of
//! accumulators exists: the layer writes its requantised outputs straight into the next
//! layer's `i16` input.

use super::{QDense, infer};

/// Computes a layer's accumulators `acc_o = Σ_i w_oi x_i` (no bias).
///
/// An implementation must give exactly the reference's sums for every input: with weights in
/// `[-127, 127]` (the decoder rejects −128) and `I ≤ MAX_WIDTH`, no partial sum overflows `i32`,
/// so any summation order gives the same integer.
pub trait DenseKernel {
    /// Calls `sink(o, Σ_i weight[o][i] · x[i])` once for every row `o < O`, in any order.
    fn sums<const I: usize, const O: usize>(&self, weight: &[[i8; I]; O], x: &[i16; I], sink: impl FnMut(usize, i32));

    /// Writes `acc[o] = Σ_i weight[o][i] · x[i]` (the sums into an array, for tests).
    fn accumulate<const I: usize, const O: usize>(&self, weight: &[[i8; I]; O], x: &[i16; I], acc: &mut [i32; O]) {
        self.sums(weight, x, |o, s| {
            if let Some(a) = acc.get_mut(o) {
                *a = s;
            }
        });
    }
}

/// The portable kernel: one multiply-accumulate at a time, in index order.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Reference;

impl DenseKernel for Reference {
    #[inline]
    fn sums<const I: usize, const O: usize>(
        &self,
        weight: &[[i8; I]; O],
        x: &[i16; I],
        mut sink: impl FnMut(usize, i32),
    ) {
        for (o, row) in weight.iter().enumerate() {
            let mut s: i32 = 0;
            for (&w, &xi) in row.iter().zip(x) {
                s += w as i32 * xi as i32;
            }
            sink(o, s);
        }
    }
}

/// What a layer writes: `i16` hidden activations, or the `i32` pre-tanh mean.
pub trait LayerOutput: Copy {
    /// `v`, which the layer has saturated to bounds this type holds.
    fn from_saturated(v: i32) -> Self;
}

impl LayerOutput for i32 {
    #[inline]
    fn from_saturated(v: i32) -> i32 {
        v
    }
}

impl LayerOutput for i16 {
    /// Truncates, so bounds beyond `i16` would wrap (the layers' bounds are `[0, 32767]`).
    #[inline]
    fn from_saturated(v: i32) -> i16 {
        v as i16
    }
}

impl<const I: usize, const O: usize> QDense<I, O> {
    /// `y_o = clamp(requant_o(bias_o + Σ_i w_oi x_i), lo, hi)` with `kernel`'s products (what
    /// [`QDense::forward`] does with the [`Reference`] kernel), the requantisation in its 32-bit
    /// form ([`infer::Requant::apply_layer`]). The sum saturates in `i32`, which for a decoded
    /// layer never happens: `|bias| ≤ 2^30` and `|Σ| ≤ MAX_WIDTH · 127 · 32767`.
    #[inline]
    pub fn forward_with<K: DenseKernel, T: LayerOutput>(
        &self,
        kernel: &K,
        x: &[i16; I],
        y: &mut [T; O],
        lo: i32,
        hi: i32,
    ) {
        const { assert!(I <= infer::MAX_WIDTH, "layer too wide for i32 accumulators") };
        kernel.sums(&self.weight, x, |o, s| self.output(o, s, y, lo, hi));
    }
}
