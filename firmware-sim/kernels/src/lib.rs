//! The quantised layers' products on Cortex-M, as acc-core's [`acc_core::quant::DenseKernel`]s:
//! `dsp::Dsp` for cores with the DSP extension (feature `dsp`: Cortex-M4/M7/M33),
//! `thumb1::Thumb1` for ARMv6-M (feature `thumb1`: Cortex-M0/M0+). Both give acc-core's
//! portable [`Reference`](acc_core::quant::Reference) sums exactly; the firmware images (`../cortex-m`) check that on the
//! target, on thousands of random layers and on the whole test sequence. The firmware image and
//! the C library (`../c-lib`) both link the kernel named [`Deployed`].
//!
//! `unsafe` lives here only in the `asm!` blocks, each with its `// SAFETY:` argument.
#![no_std]
#![deny(missing_docs, unsafe_op_in_unsafe_fn)]

#[cfg(all(feature = "dsp", feature = "thumb1"))]
compile_error!("features `dsp` and `thumb1` are two targets' kernels: enable at most one");

#[cfg(feature = "dsp")]
pub mod dsp;
#[cfg(feature = "thumb1")]
pub mod thumb1;

/// The kernel this build deploys: the feature's, or the portable reference without one.
#[cfg(feature = "dsp")]
pub type Deployed = dsp::Dsp;
/// The kernel this build deploys: the feature's, or the portable reference without one.
#[cfg(feature = "thumb1")]
pub type Deployed = thumb1::Thumb1;
/// The kernel this build deploys: the feature's, or the portable reference without one.
#[cfg(not(any(feature = "dsp", feature = "thumb1")))]
pub type Deployed = acc_core::quant::Reference;

/// Whether the word kernels run a layer of these weights (else the reference): whole words per
/// row (`I` a multiple of 4, at least one), word-aligned weights (a `static` policy's and a
/// decoded one's are), at most `MAX_WIDTH` inputs. The layers they run are a policy's hidden and
/// output ones (`I` its hidden widths); its first layer, `i16` or `i8`, runs acc-core's own loop.
pub fn serves<const I: usize, const O: usize>(weight: &[[i8; I]; O]) -> bool {
    I >= 4
        && I.is_multiple_of(4)
        && I <= acc_core::quant::infer::MAX_WIDTH
        && (weight.as_ptr() as usize).is_multiple_of(4)
}

/// The layers a word kernel leaves to the reference: those [`serves`] refuses. Returns the sink
/// back when the word kernel is to run the layer itself, `None` when the layer is done.
#[inline]
pub fn route<const I: usize, const O: usize, S: FnMut(usize, i32)>(
    weight: &[[i8; I]; O],
    x: &[i16; I],
    sink: S,
) -> Option<S> {
    use acc_core::quant::DenseKernel;
    if serves(weight) {
        Some(sink)
    } else {
        acc_core::quant::Reference.sums(weight, x, sink);
        None
    }
}
