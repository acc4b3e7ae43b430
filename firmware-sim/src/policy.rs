//! Quantised policies of any supported shape ([`QPolicy`], the integer twin of
//! [`acc_host::policy::HostPolicy`]), and post-training quantisation of a float policy:
//! calibration on closed-loop rollouts, then acc-core's quantiser.

use std::path::Path;

use acc_core::{
    closed_loop::{LoopSummary, closed_loop},
    dynamics::{Observation, StepRecord},
    envelope::Envelope,
    guard::{frame_of, to_milli},
    model::{self, Metadata, NumberFormat},
    observation::{Layout, Window},
    policy::Actor,
    profile,
    quant::{self, Calibration, Means, QActor},
};
use acc_host::{
    files,
    policy::{self, HostPolicy},
    profiles::LevelProfiles,
    rollout,
};

use crate::{Error, Result};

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

        impl QPolicy {
            /// Decodes a quantised model file.
            pub fn decode(path: &Path, bytes: &[u8]) -> Result<Self> {
                let err = |error| acc_host::Error::Model { path: path.to_path_buf(), error };
                let header = model::read_header(bytes).map_err(err)?;
                header.expect(NumberFormat::Q8, header.shape).map_err(err)?;
                $(
                    if header.shape == QActor::<$h1, $h2, $in>::SHAPE {
                        let mut q = Box::new(QActor::<$h1, $h2, $in>::zeroed());
                        q.decode_into(bytes).map_err(err)?;
                        return Ok(QPolicy::$variant(q));
                    }
                )*
                Err(acc_host::Error::UnsupportedShape { path: path.to_path_buf(), shape: header.shape, supported: policy::supported_list() }.into())
            }

            /// The closed loop over `lead` with the safety envelope `envelope` or none (see
            /// [`closed_loop`]).
            pub fn closed_loop(
                &self,
                envelope: Option<Envelope>,
                lead: &[f32],
                lengths: [usize; 3],
                sensor: impl FnMut(usize, Observation) -> Observation,
                on_step: impl FnMut(&StepRecord, i32),
            ) -> Result<LoopSummary> {
                let r = match self {
                    $(QPolicy::$variant(q) => closed_loop(q, envelope, lead, lengths, sensor, on_step),)*
                };
                r.map_err(Error::LeadProfile)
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

            /// The C header of this policy.
            pub fn c_header(&self, guard: &str) -> String {
                match self {
                    $(QPolicy::$variant(q) => crate::c_header::c_header(q, guard),)*
                }
            }
        }

        /// Quantises a float policy of a supported shape (calibrated on `profiles`).
        pub fn quantize_policy(float: &HostPolicy, profiles: &LevelProfiles, meta: &Metadata<'_>) -> Result<(Vec<u8>, u64)> {
            match float {
                $(HostPolicy::$variant(m) => quantize_mlp(m, profiles, meta),)*
            }
        }
    };
}

acc_core::for_supported_shapes!(shapes);

/// The integer input window a quantised policy's controller keeps, fed from float observations
/// (through the sensor conversion) and float applied accelerations: the firmware's view of a
/// float trajectory.
#[derive(Debug, Clone)]
pub struct IntegerInputs {
    /// The window (mm/s, mm, mm/s²).
    pub window: Window<i32>,
}

impl IntegerInputs {
    /// An empty window for `layout`.
    pub fn new(layout: Layout) -> Self {
        IntegerInputs { window: Window::new(layout) }
    }

    /// Records the reading `obs` and the acceleration `a_prev` (m/s²) applied before it; returns
    /// the frame's integer readings.
    pub fn push(&mut self, obs: Observation, a_prev: f32) -> [i32; 3] {
        let f = frame_of(&obs);
        let raw = [f.v, f.v_lead, f.d];
        self.window.push(raw, to_milli(a_prev).unwrap_or(0));
        raw
    }
}

impl QPolicy {
    /// Reads and decodes a quantised model file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::decode(path, &files::read(path)?)
    }

    /// Reads an f32 model file and quantises it as `firmware-sim quantize` does (calibrated on
    /// `profiles`, the file's metadata kept), without writing the result.
    pub fn quantise_file(path: &Path, profiles: &LevelProfiles) -> Result<Self> {
        let bytes = files::read(path)?;
        let (float, header) = HostPolicy::decode_with_header(path, &bytes)?;
        let (q, _) = quantize_policy(&float, profiles, &header.metadata)?;
        Self::decode(path, &q)
    }
}

/// Calibration data: closed-loop rollouts of the float policy (a) over the test sequence of
/// `profiles` and (b) over every training chunk of every level from the episode reset state.
/// Returns the calibration and the number of inputs seen (each the policy's layout of one step).
pub fn calibrate<const H1: usize, const H2: usize, const IN: usize>(
    m: &Actor<H1, H2, IN>,
    profiles: &LevelProfiles,
) -> Result<(Calibration<IN>, Box<Means<IN, H1, H2>>)> {
    let (mut cal, mut means) = (Calibration::default(), Box::<Means<IN, H1, H2>>::default());
    let test = profiles.test_sequence();
    let mut episodes: Vec<&[f32]> = vec![&test];
    for level in profile::Level::ALL {
        let p = profiles.level(level);
        episodes.extend((0..profile::chunk_count(p.len())).filter_map(|i| profile::chunk(p, i)));
    }
    for lead in episodes {
        let lengths = [lead.len(), 0, 0];
        let mut window = Window::new(m.observation);
        rollout::run_with_previous(lead, lengths, |o, a_prev| {
            let x = window.next(o, a_prev);
            cal.observe(m, &x);
            means.observe(m, &x);
            m.forward(&x)[0]
        })?;
    }
    Ok((cal, means))
}

fn quantize_mlp<const H1: usize, const H2: usize, const IN: usize>(
    m: &Actor<H1, H2, IN>,
    profiles: &LevelProfiles,
    meta: &Metadata<'_>,
) -> Result<(Vec<u8>, u64)> {
    let (cal, means) = calibrate(m, profiles)?;
    let mut q = Box::new(QActor::<H1, H2, IN>::zeroed());
    quant::quantize(m, &cal, &means, &mut q).map_err(Error::Quantise)?;
    Ok((q.to_model_bytes(meta).map_err(Error::Quantise)?, cal.count))
}
