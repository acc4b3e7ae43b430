//! Quantised policies of any shape this build supports, read from model files: the integer
//! twin of [`crate::policy::HostPolicy`]. Decoding and running only: the quantiser is
//! firmware-sim's.

use std::path::Path;

use acc_core::{
    closed_loop::{LoopSummary, closed_loop_with},
    controller::Controller,
    dynamics::{Observation, StepRecord},
    envelope::Envelope,
    guard::{GuardReport, SensorFrame},
    model,
    observation::Layout,
    quant::{QActor, Reference},
    scene::Scene,
};

use crate::{Error, Result, files, policy::supported_list};

macro_rules! shapes {
    ($($variant:ident => ($in:literal, $h1:literal, $h2:literal)),* $(,)?) => {
        /// A quantised actor of one of the supported shapes.
        #[derive(Debug, Clone)]
        pub enum QPolicy {
            $(
                #[doc = concat!("`", stringify!($in), " → ", stringify!($h1), " → ", stringify!($h2), " → ACT_DIM`.")]
                $variant(Box<QActor<$h1, $h2, $in>>),
            )*
        }

        /// The firmware controller (guard, input window, quantised policy, envelope) of a
        /// [`QPolicy`], stepped one frame at a time.
        #[derive(Debug, Clone)]
        pub enum QController<'p> {
            $(
                #[doc = concat!("Over a `", stringify!($in), " → ", stringify!($h1), " → ", stringify!($h2), "` policy.")]
                $variant(Controller<'p, $h1, $h2, acc_core::quant::Reference, $in>),
            )*
        }

        impl QPolicy {
            /// Decodes a quantised model file.
            pub fn decode(path: &Path, bytes: &[u8]) -> Result<Self> {
                let err = |error| Error::Model { path: path.to_path_buf(), error };
                let header = model::read_header(bytes).map_err(err)?;
                header.expect_quantised(header.shape).map_err(err)?;
                $(
                    if header.shape == QActor::<$h1, $h2, $in>::SHAPE {
                        let mut q = Box::new(QActor::<$h1, $h2, $in>::zeroed());
                        q.decode_into(bytes).map_err(err)?;
                        return Ok(QPolicy::$variant(q));
                    }
                )*
                Err(Error::UnsupportedShape { path: path.to_path_buf(), shape: header.shape, supported: supported_list() })
            }

            /// The closed loop through `scene` with the safety envelope `envelope` or none (see
            /// [`closed_loop_with`]; acc-core's portable kernel).
            pub fn closed_loop(
                &self,
                envelope: Option<Envelope>,
                scene: Scene<'_>,
                lengths: [usize; 3],
                sensor: impl FnMut(usize, Observation) -> Observation,
                on_step: impl FnMut(&StepRecord, i32),
            ) -> Result<LoopSummary> {
                let r = match self {
                    $(QPolicy::$variant(q) => closed_loop_with(Reference, q, envelope, scene, lengths, sensor, on_step),)*
                };
                r.map_err(|error| Error::Rollout { step: None, error })
            }

            /// The firmware controller over this policy, behind `envelope` (or none), fresh.
            pub fn controller(&self, envelope: Option<Envelope>) -> QController<'_> {
                match self {
                    $(QPolicy::$variant(q) => QController::$variant(Controller::new(q, envelope)),)*
                }
            }

            /// The action (mm/s²) on the integer input `raw` in the policy's layout (mm/s, mm,
            /// mm/s²); no sensor guard, no envelope.
            ///
            /// # Panics
            ///
            /// When `raw` is not [`QPolicy::observation`]'s width (a programmer error).
            pub fn act_on(&self, raw: &[i32]) -> i32 {
                let width = self.observation().width();
                match self {
                    $(QPolicy::$variant(q) => {
                        let x: &[i32; $in] = raw.try_into().unwrap_or_else(|_| panic!("{} inputs for a {width}-input policy", raw.len()));
                        q.forward(x)[0]
                    })*
                }
            }

            /// What the policy sees.
            pub fn observation(&self) -> Layout {
                match self {
                    $(QPolicy::$variant(q) => q.observation,)*
                }
            }
        }

        impl QController<'_> {
            /// One control step on the frame `f`: the command (mm/s², within ±2000) and what the
            /// guard and the envelope did ([`Controller::step`]).
            pub fn step(&mut self, f: &SensorFrame) -> (i32, GuardReport) {
                match self {
                    $(QController::$variant(c) => c.step(f),)*
                }
            }
        }
    };
}

acc_core::for_supported_shapes!(shapes);

impl QPolicy {
    /// Reads and decodes a quantised model file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::decode(path, &files::read(path)?)
    }
}
