//! The Cortex-M4 DSP kernel for the quantised layers: two weight rows per pass, four columns per
//! iteration, `SXTB16` to widen four `i8` weights into two pairs of 16-bit lanes and `SMLAD` to
//! multiply-accumulate a pair at a time. The activations are repacked once per layer into the
//! lane order `SXTB16` produces (`[x0 | x2]`, `[x1 | x3]`, ...), so the weights keep the model
//! file's layout (`weight[o][i]`, nothing laid out offline).
//!
//! Per iteration: 2 weight loads, 1 double-word activation load, 4 `SXTB16`, 4 `SMLAD`, the loop
//! test and branch: 13 instructions for 8 multiply-accumulates. An odd last row (the output
//! layer's one) runs the same loop on one row: 8 instructions for 4.
//!
//! It computes exactly [`Reference`](acc_core::quant::Reference)'s sums: every product and partial sum is the same integer
//! (no partial sum can overflow: weights in `[-127, 127]`, at most `MAX_WIDTH` inputs; `SMLAD`
//! wraps like `i32` addition and would only set the Q flag). The image checks it against the
//! reference on thousands of random layers and on the whole test sequence (`main.rs`). Layers
//! it cannot serve ([`super::serves`]) go to the reference.
//!
//! Each row's sum goes straight to the layer's sink (its bias and requantisation), so nothing
//! but the repacked activations (`2·I` bytes) is kept on the stack.

use core::mem::MaybeUninit;

use acc_core::quant::DenseKernel;

use super::route;

/// The DSP kernel (Cortex-M4 and other ARMv7E-M cores).
#[derive(Debug, Clone, Copy, Default)]
pub struct Dsp;

/// The activations in the lane order `SXTB16` gives the weights: per group of four,
/// `x0, x2, x1, x3`, so that word `2g` is `[x0 | x2]` and word `2g + 1` is `[x1 | x3]`. As many
/// `i16` as the layer has inputs (no buffer of the widest layer), 8-byte aligned for `LDRD`.
#[repr(C, align(8))]
struct Lanes<const I: usize>([MaybeUninit<i16>; I]);

impl<const I: usize> Lanes<I> {
    /// Writes `x` in lane order (in place: returning the buffer by value would copy it).
    fn fill(&mut self, x: &[i16; I]) {
        for (dst, q) in self.0.chunks_exact_mut(4).zip(x.chunks_exact(4)) {
            dst[0].write(q[0]);
            dst[1].write(q[2]);
            dst[2].write(q[1]);
            dst[3].write(q[3]);
        }
    }
}

impl DenseKernel for Dsp {
    #[inline]
    fn sums<const I: usize, const O: usize>(&self, weight: &[[i8; I]; O], x: &[i16; I], sink: impl FnMut(usize, i32)) {
        let Some(mut sink) = route(weight, x, sink) else { return };
        let mut lanes = Lanes([const { MaybeUninit::uninit() }; I]);
        lanes.fill(x);
        let mut rows = weight.chunks_exact(2);
        for (k, pair) in (&mut rows).enumerate() {
            let (mut a0, mut a1) = (0i32, 0i32);
            // SAFETY: `p0` and `p1` point to two rows of `I` bytes each, and the loop reads
            // `n = I / 4` words from each (exactly the rows); both are word-aligned because the
            // first row is (`serves`) and `I` is a multiple of 4, so each `ldr` is an aligned
            // load inside the row. `px` points to `lanes`, `I` `i16` = `I / 2` words, 8-byte
            // aligned, of which the loop reads exactly those `I / 2` words (`ldrd` at 8-byte
            // steps), every one written by `Lanes::fill` (`I` is a multiple of 4, so the chunks
            // cover the whole buffer). `n >= 1` (`I >= 4`), so the `subs`/`bne` loop runs exactly
            // `n` times. The asm only reads memory, touches no stack and clobbers only its
            // declared registers and the flags; SMLAD and SXTB16 exist on every ARMv7E-M core,
            // the only targets this module is built for (feature `dsp`).
            unsafe {
                core::arch::asm!(
                    "2:",
                    "ldr {w0}, [{p0}], #4",
                    "ldr {w1}, [{p1}], #4",
                    "ldrd {xa}, {xb}, [{px}], #8",
                    "sxtb16 {t}, {w0}",
                    "smlad {a0}, {t}, {xa}, {a0}",
                    "sxtb16 {t}, {w0}, ror #8",
                    "smlad {a0}, {t}, {xb}, {a0}",
                    "sxtb16 {t}, {w1}",
                    "smlad {a1}, {t}, {xa}, {a1}",
                    "sxtb16 {t}, {w1}, ror #8",
                    "smlad {a1}, {t}, {xb}, {a1}",
                    "subs {n}, {n}, #1",
                    "bne 2b",
                    p0 = inout(reg) pair[0].as_ptr() => _,
                    p1 = inout(reg) pair[1].as_ptr() => _,
                    px = inout(reg) lanes.0.as_ptr() => _,
                    n = inout(reg) I / 4 => _,
                    a0 = inout(reg) a0,
                    a1 = inout(reg) a1,
                    w0 = out(reg) _,
                    w1 = out(reg) _,
                    xa = out(reg) _,
                    xb = out(reg) _,
                    t = out(reg) _,
                    options(nostack, readonly),
                );
            }
            sink(2 * k, a0);
            sink(2 * k + 1, a1);
        }
        // An odd last row (the output layer's only one): the same on one row.
        if let Some(row) = rows.remainder().first() {
            let mut a = 0i32;
            // SAFETY: as above, for the one row `p0` (word-aligned: the rows before it are whole
            // words, `I` being a multiple of 4) and the same `lanes`; `n = I / 4 >= 1`.
            unsafe {
                core::arch::asm!(
                    "2:",
                    "ldr {w}, [{p}], #4",
                    "ldrd {xa}, {xb}, [{px}], #8",
                    "sxtb16 {t}, {w}",
                    "smlad {a}, {t}, {xa}, {a}",
                    "sxtb16 {t}, {w}, ror #8",
                    "smlad {a}, {t}, {xb}, {a}",
                    "subs {n}, {n}, #1",
                    "bne 2b",
                    p = inout(reg) row.as_ptr() => _,
                    px = inout(reg) lanes.0.as_ptr() => _,
                    n = inout(reg) I / 4 => _,
                    a = inout(reg) a,
                    w = out(reg) _,
                    xa = out(reg) _,
                    xb = out(reg) _,
                    t = out(reg) _,
                    options(nostack, readonly),
                );
            }
            sink(O - 1, a);
        }
    }
}
