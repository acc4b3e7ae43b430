//! Float policies of any shape this build supports, read from model files.
//!
//! acc-core's [`Mlp`] has its widths in its type, as firmware wants. The host reads files whose
//! widths it learns at run time, so it dispatches over acc-core's one list of shapes
//! ([`acc_core::for_supported_shapes!`]).

use std::path::Path;

use acc_core::{model, policy::Mlp};

use crate::{Error, Result, files};

macro_rules! host_policy {
    ($($variant:ident => ($h1:literal, $h2:literal)),* $(,)?) => {
        /// A float actor of one of the supported shapes.
        #[derive(Debug, Clone)]
        pub enum HostPolicy {
            $(
                #[doc = concat!("`3 → ", stringify!($h1), " → ", stringify!($h2), " → 1`.")]
                $variant(Box<Mlp<3, $h1, $h2, 1>>),
            )*
        }

        impl HostPolicy {
            /// Decodes an f32 model file whose shape is one of [`acc_core::shapes::SUPPORTED`].
            pub fn decode(path: &Path, bytes: &[u8]) -> Result<Self> {
                let header = model::read_header(bytes).map_err(|error| Error::Model { path: path.to_path_buf(), error })?;
                header.expect(model::NumberFormat::F32, header.shape).map_err(|error| Error::Model { path: path.to_path_buf(), error })?;
                let s = header.shape;
                $(
                    if s == Mlp::<3, $h1, $h2, 1>::SHAPE {
                        let mut m = Box::new(Mlp::<3, $h1, $h2, 1>::zeroed(0.0));
                        m.decode_into(bytes).map_err(|error| Error::Model { path: path.to_path_buf(), error })?;
                        return Ok(HostPolicy::$variant(m));
                    }
                )*
                Err(Error::UnsupportedShape { path: path.to_path_buf(), shape: s, supported: supported_list() })
            }

            /// The deterministic action `action_scale · tanh(mean)` (m/s²).
            pub fn act(&self, obs: [f32; 3]) -> f32 {
                match self {
                    $(HostPolicy::$variant(m) => m.forward(&obs)[0],)*
                }
            }

            /// The layer widths.
            pub fn shape(&self) -> model::Shape {
                match self {
                    $(HostPolicy::$variant(_) => Mlp::<3, $h1, $h2, 1>::SHAPE,)*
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
