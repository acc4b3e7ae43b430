//! The Cortex-M0 kernel (ARMv6-M, Thumb-1: no DSP extension, no 64-bit multiply, 8 low
//! registers of which Rust lets asm use r0–r5). One row per pass, four columns per iteration:
//! one `LDM` of four packed weights, two `LDM`s of two activations each (widened to `i32` once
//! per layer), the weights unpacked by `SXTB` and shifts, four `MULS`, four `ADD`s into a high
//! register (`r8`), the loop test: 19 instructions for 4 multiply-accumulates (4.75 per MAC, against
//! the reference loop's 7).
//!
//! It computes exactly [`Reference`](acc_core::quant::Reference)'s sums (every product and partial sum is the same `i32`;
//! none overflows, as for any order: weights in `[-127, 127]`, at most `MAX_WIDTH` inputs). The
//! M0 image checks it against the reference on thousands of random layers and on the whole test
//! sequence (`main.rs`). Layers it cannot serve ([`super::serves`]) go to the reference.

use core::mem::MaybeUninit;

use acc_core::quant::DenseKernel;

use super::route;

/// The Thumb-1 kernel (Cortex-M0, M0+, M1).
#[derive(Debug, Clone, Copy, Default)]
pub struct Thumb1;

/// The activations widened to `i32`, so that `LDM` loads two of them in one instruction.
#[repr(C, align(4))]
struct Wide<const I: usize>([MaybeUninit<i32>; I]);

impl DenseKernel for Thumb1 {
    #[inline]
    fn sums<const I: usize, const O: usize>(&self, weight: &[[i8; I]; O], x: &[i16; I], sink: impl FnMut(usize, i32)) {
        let Some(mut sink) = route(weight, x, sink) else { return };
        let mut wide = Wide([const { MaybeUninit::uninit() }; I]);
        for (w, &v) in wide.0.iter_mut().zip(x) {
            w.write(v as i32);
        }
        for (o, row) in weight.iter().enumerate() {
            let acc: i32;
            // SAFETY: `r0` walks the row, `I` bytes, word-aligned (`serves`: the weights are, and
            // `I` is a multiple of 4, so every row is), one word per iteration, and the loop
            // ends when it reaches the row's end (`r2` in, kept in `r10`: Thumb-1 asm may use
            // the high registers only as clobbers, so the sum lives in `r8` and leaves in `r2`), after `I / 4 >= 1` iterations (the
            // end is a whole number of words away, so `cmp`/`bne` cannot miss it). `r1` walks
            // `wide`, `I` words, all written above, two words per `ldm`, four per iteration:
            // exactly `I` words in all. The asm only reads memory, touches no stack, and
            // clobbers only the declared registers and the flags; every instruction exists on
            // ARMv6-M, the only target this module is built for (feature `thumb1`).
            unsafe {
                core::arch::asm!(
                    "mov r10, r2",
                    "movs r3, #0",
                    "mov r8, r3",
                    "2:",
                    "ldm r0!, {{r2}}",
                    "ldm r1!, {{r4, r5}}",
                    "sxtb r3, r2",
                    "muls r3, r4, r3",
                    "add r8, r3",
                    "lsls r3, r2, #16",
                    "asrs r3, r3, #24",
                    "muls r3, r5, r3",
                    "add r8, r3",
                    "ldm r1!, {{r4, r5}}",
                    "lsls r3, r2, #8",
                    "asrs r3, r3, #24",
                    "muls r3, r4, r3",
                    "add r8, r3",
                    "asrs r3, r2, #24",
                    "muls r3, r5, r3",
                    "add r8, r3",
                    "cmp r0, r10",
                    "bne 2b",
                    "mov r2, r8",
                    inout("r0") row.as_ptr() => _,
                    inout("r1") wide.0.as_ptr() => _,
                    inout("r2") row.as_ptr().wrapping_add(I) => acc,
                    out("r3") _,
                    out("r4") _,
                    out("r5") _,
                    out("r8") _,
                    out("r10") _,
                    options(nostack, readonly),
                );
            }
            sink(o, acc);
        }
    }
}
