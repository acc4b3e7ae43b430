//! Post-training quantisation of the f32 actor into an integer-only policy (docs/SEMANTICS.md,
//! "Quantised policy").
//!
//! * [`infer`]: the integer inference path ([`QMlp`], [`QDense`], [`Requant`], [`tanh_q15`]),
//!   free of any float type; the reference every optimised kernel must match bit for bit.
//! * [`kernel`]: [`DenseKernel`], the layer's dot products as a choice, and [`Reference`], the
//!   portable kernel that defines them (a target may bring a faster one that must agree).
//! * [`calibrate`]: [`Calibration`], the ranges the scales come from.
//! * [`quantise`]: [`quantize`], weights and scales to integers (host only, uses floats).
//! * [`codec`]: the quantised model file.
//!
//! The controller that runs a [`QMlp`] behind the sensor guard is [`crate::controller`].

pub mod calibrate;
pub mod codec;
pub mod infer;
pub mod kernel;
pub mod quantise;

pub use calibrate::{Calibration, HEADROOM, Means};
pub use codec::FirstLayer;
pub use infer::{QActor, QDense, QMlp, Requant, Weight, tanh_q15};
pub use kernel::{DenseKernel, LayerOutput, Reference};
pub use quantise::{Feedback, activation_scale, quantize, quantize_with_feedback, requant_of};

#[cfg(test)]
pub(crate) mod tests;
