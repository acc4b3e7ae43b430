//! Float policies of any shape this build supports, read from model files.
//!
//! acc-core's [`Actor`] has its widths in its type, as firmware wants. The host reads files whose
//! widths it learns at run time, so it dispatches over acc-core's one list of shapes
//! ([`acc_core::for_supported_shapes!`]).

use std::path::Path;

use acc_core::{
    dynamics::Observation,
    envelope::{Envelope, Watch},
    model,
    observation::{Layout, Window},
    policy::Actor,
};

use crate::{
    Error, Result, files,
    rollout::{self, Rollout},
};

macro_rules! host_policy {
    ($($variant:ident => ($in:literal, $h1:literal, $h2:literal)),* $(,)?) => {
        /// A float actor of one of the supported shapes.
        #[derive(Debug, Clone)]
        pub enum HostPolicy {
            $(
                #[doc = concat!("`", stringify!($in), " → ", stringify!($h1), " → ", stringify!($h2), " → ACT_DIM`.")]
                $variant(Box<Actor<$h1, $h2, $in>>),
            )*
        }

        impl HostPolicy {
            /// Decodes an f32 model file whose shape is one of [`acc_core::shapes::SUPPORTED`].
            pub fn decode(path: &Path, bytes: &[u8]) -> Result<Self> {
                Self::decode_with_header(path, bytes).map(|(policy, _)| policy)
            }

            /// [`HostPolicy::decode`], also returning the file's header (its metadata borrows
            /// `bytes`), read once.
            pub fn decode_with_header<'b>(path: &Path, bytes: &'b [u8]) -> Result<(Self, model::Header<'b>)> {
                let header = model::read_header(bytes).map_err(|error| Error::Model { path: path.to_path_buf(), error })?;
                header.expect(model::NumberFormat::F32, header.shape).map_err(|error| Error::Model { path: path.to_path_buf(), error })?;
                let s = header.shape;
                $(
                    if s == Actor::<$h1, $h2, $in>::SHAPE {
                        let mut m = Box::new(Actor::<$h1, $h2, $in>::zeroed(0.0));
                        m.decode_into(bytes).map_err(|error| Error::Model { path: path.to_path_buf(), error })?;
                        return Ok((HostPolicy::$variant(m), header));
                    }
                )*
                Err(Error::UnsupportedShape { path: path.to_path_buf(), shape: s, supported: supported_list() })
            }

            /// The deterministic action `action_scale · tanh(mean)` (m/s²) on the input `x` in the
            /// policy's layout.
            ///
            /// # Panics
            ///
            /// When `x` is not [`HostPolicy::observation`]'s width (a programmer error: build it
            /// with [`HostPolicy::controller`]'s window).
            pub fn act_on(&self, x: &[f32]) -> f32 {
                let width = self.observation().width();
                match self {
                    $(HostPolicy::$variant(m) => {
                        let x: &[f32; $in] = x.try_into().unwrap_or_else(|_| panic!("{} inputs for a {width}-input policy", x.len()));
                        m.forward(x)[0]
                    })*
                }
            }

            /// What the policy sees.
            pub fn observation(&self) -> Layout {
                match self {
                    $(HostPolicy::$variant(m) => m.observation,)*
                }
            }

            /// The layer widths.
            pub fn shape(&self) -> model::Shape {
                match self {
                    $(HostPolicy::$variant(_) => Actor::<$h1, $h2, $in>::SHAPE,)*
                }
            }
        }
    };
}

acc_core::for_supported_shapes!(host_policy);

pub use acc_core::shapes::SUPPORTED;

/// The supported shapes as text, for error messages.
pub fn supported_list() -> String {
    acc_core::shapes::SupportedList.to_string()
}

impl HostPolicy {
    /// Reads and decodes a model file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::decode(path, &files::read(path)?)
    }

    /// The policy as a controller that keeps its layout's window between steps, behind the
    /// safety envelope `envelope` (or none).
    pub fn controller(&self, envelope: Option<Envelope>) -> FloatController<'_> {
        FloatController { policy: self, window: Window::new(self.observation()), envelope: envelope.map(Watch::new) }
    }

    /// The policy in closed loop over `lead` (segments of the given lengths), behind the safety
    /// envelope `envelope` (or none): the float evaluation of a deployment.
    pub fn rollout(&self, lead: &[f32], lengths: [usize; 3], envelope: Option<Envelope>) -> Result<Rollout> {
        let mut c = self.controller(envelope);
        rollout::run_with_previous(lead, lengths, |o, a_prev| c.act(o, a_prev))
    }
}

/// A [`HostPolicy`] with its input window and envelope: the float twin of the firmware's
/// controller.
#[derive(Debug, Clone)]
pub struct FloatController<'p> {
    policy: &'p HostPolicy,
    /// The readings and the command the layout keeps (m/s, m, m/s²).
    pub window: Window<f32>,
    /// The safety envelope at work, or none.
    envelope: Option<Watch>,
}

impl FloatController<'_> {
    /// The action (m/s²) for the reading `obs`, given the acceleration the plant applied in the
    /// step before (0 before the first), behind the controller's envelope (or none).
    pub fn act(&mut self, obs: Observation, a_prev: f32) -> f32 {
        self.window.push(obs, a_prev);
        let a = self.policy.act_on(&self.window.input());
        self.envelope.as_mut().map_or(a, |e| e.apply_si(a, &obs))
    }
}
