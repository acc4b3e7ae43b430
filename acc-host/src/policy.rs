//! Float policies of any shape this build supports, read from model files.
//!
//! acc-core's [`Actor`] has its widths in its type, as firmware wants. The host reads files whose
//! widths it learns at run time, so it dispatches over acc-core's one list of shapes
//! ([`acc_core::for_supported_shapes!`]).

use std::path::Path;

use acc_core::{dynamics::Observation, model, policy::Actor};

use crate::{Error, Result, files};

macro_rules! host_policy {
    ($($variant:ident => ($h1:literal, $h2:literal)),* $(,)?) => {
        /// A float actor of one of the supported shapes.
        #[derive(Debug, Clone)]
        pub enum HostPolicy {
            $(
                #[doc = concat!("`OBS_DIM → ", stringify!($h1), " → ", stringify!($h2), " → ACT_DIM`.")]
                $variant(Box<Actor<$h1, $h2>>),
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
                    if s == Actor::<$h1, $h2>::SHAPE {
                        let mut m = Box::new(Actor::<$h1, $h2>::zeroed(0.0));
                        m.decode_into(bytes).map_err(|error| Error::Model { path: path.to_path_buf(), error })?;
                        return Ok((HostPolicy::$variant(m), header));
                    }
                )*
                Err(Error::UnsupportedShape { path: path.to_path_buf(), shape: s, supported: supported_list() })
            }

            /// The deterministic action `action_scale · tanh(mean)` (m/s²).
            pub fn act(&self, obs: Observation) -> f32 {
                match self {
                    $(HostPolicy::$variant(m) => m.forward(&obs)[0],)*
                }
            }

            /// The layer widths.
            pub fn shape(&self) -> model::Shape {
                match self {
                    $(HostPolicy::$variant(_) => Actor::<$h1, $h2>::SHAPE,)*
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
}
