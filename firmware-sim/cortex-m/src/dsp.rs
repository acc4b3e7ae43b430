//! The Cortex-M4 DSP kernel for the quantised layers: two weight rows per pass, four columns per
//! iteration, `SXTB16` to widen four `i8` weights into two pairs of 16-bit lanes and `SMLAD` to
//! multiply-accumulate a pair at a time. The activations are repacked once per layer into the
//! lane order `SXTB16` produces (`[x0 | x2]`, `[x1 | x3]`, ...), so the weights keep the model
//! file's layout (`weight[o][i]`, nothing laid out offline).
//!
//! Per iteration: 2 weight loads, 1 double-word activation load, 4 `SXTB16`, 4 `SMLAD`, the loop
//! test and branch: 13 instructions for 8 multiply-accumulates.
//!
//! It computes exactly [`Reference`]'s sums: every product and partial sum is the same integer
//! (no partial sum can overflow: weights in `[-127, 127]`, at most `MAX_WIDTH` inputs; `SMLAD`
//! wraps like `i32` addition and would only set the Q flag). The image checks it against the
//! reference on thousands of random layers and on the whole test sequence (`main.rs`). Layers
//! it cannot serve (fewer than 4 or a number of inputs not divisible by 4, weights not
//! word-aligned, wider than its activation buffer) go to the reference.

use acc_core::quant::{DenseKernel, Reference};

/// Activation words the kernel can hold: `MAX_WIDTH / 2` rounded up.
const XP_WORDS: usize = acc_core::quant::infer::MAX_WIDTH.div_ceil(2);

/// The DSP kernel (Cortex-M4 and other ARMv7E-M cores).
#[derive(Debug, Clone, Copy, Default)]
pub struct Dsp;

/// Whether [`Dsp`] runs a layer of these weights itself (else it hands it to the reference).
pub fn serves<const I: usize, const O: usize>(weight: &[[i8; I]; O]) -> bool {
    I >= 4 && I.is_multiple_of(4) && I / 2 <= XP_WORDS && (weight.as_ptr() as usize).is_multiple_of(4)
}

impl DenseKernel for Dsp {
    fn accumulate<const I: usize, const O: usize>(&self, weight: &[[i8; I]; O], x: &[i16; I], acc: &mut [i32; O]) {
        if !serves(weight) {
            return Reference.accumulate(weight, x, acc);
        }
        let mut xp = [0u32; XP_WORDS];
        for (g, quad) in x.chunks_exact(4).enumerate() {
            let lanes = |lo: i16, hi: i16| (lo as u16 as u32) | ((hi as u16 as u32) << 16);
            xp[2 * g] = lanes(quad[0], quad[2]);
            xp[2 * g + 1] = lanes(quad[1], quad[3]);
        }
        let mut rows = weight.chunks_exact(2);
        let mut sums = acc.chunks_exact_mut(2);
        for (pair, out) in (&mut rows).zip(&mut sums) {
            let (mut a0, mut a1) = (0i32, 0i32);
            // SAFETY: `p0` and `p1` point to two rows of `I` bytes each, and the loop reads
            // `n = I / 4` words from each (exactly the rows); both are word-aligned because the
            // first row is (`serves`) and `I` is a multiple of 4, so each `ldr` is an aligned
            // load inside the row. `px` points to `xp`, of which the loop reads `2n = I / 2`
            // words, `I / 2 <= XP_WORDS` (`serves`), with `ldrd` at word-aligned addresses (a
            // `u32` array). `n >= 1` (`I >= 4`), so the `subs`/`bne` loop runs exactly `n` times.
            // The asm only reads memory, touches no stack and clobbers only its declared
            // registers and the flags; SMLAD and SXTB16 exist on every ARMv7E-M core, the only
            // targets this module is built for (the `m4` image).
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
                    px = inout(reg) xp.as_ptr() => _,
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
            out[0] = a0;
            out[1] = a1;
        }
        // An odd last row: the reference.
        if let (Some(row), Some(a)) = (rows.remainder().first(), sums.into_remainder().first_mut()) {
            let mut s = [0i32; 1];
            Reference.accumulate(core::array::from_ref(row), x, &mut s);
            *a = s[0];
        }
    }
}
