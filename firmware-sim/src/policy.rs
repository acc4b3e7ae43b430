//! Post-training quantisation of a float policy of any supported shape: calibration on
//! closed-loop rollouts, then acc-core's quantiser; the result decodes as acc-host's
//! [`QPolicy`].

use std::path::Path;

use acc_core::{
    dynamics::Observation,
    guard::{frame_of, to_milli},
    model::Metadata,
    observation::{Layout, Window},
    policy::Actor,
    profile,
    quant::{self, Calibration, Means, QActor},
};
pub use acc_host::qpolicy::QPolicy;
use acc_host::{files, policy::HostPolicy, profiles::LevelProfiles, rollout};

use crate::{Error, Result};

macro_rules! shapes {
    ($($variant:ident => ($in:literal, $h1:literal, $h2:literal)),* $(,)?) => {
        /// Quantises a float policy of a supported shape (calibrated on `profiles`).
        pub fn quantize_policy(float: &HostPolicy, profiles: &LevelProfiles, meta: &Metadata<'_>) -> Result<(Vec<u8>, u64)> {
            match float {
                $(HostPolicy::$variant(m) => quantize_mlp(m, profiles, meta),)*
            }
        }

        /// The C header of a quantised policy (`firmware-sim export-c`).
        pub fn export_c(q: &QPolicy, guard: &str) -> String {
            match q {
                $(QPolicy::$variant(q) => crate::c_header::c_header(q, guard),)*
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

/// Reads an f32 model file and quantises it as `firmware-sim quantize` does (calibrated on
/// `profiles`, the file's metadata kept), without writing the result.
pub fn quantise_file(path: &Path, profiles: &LevelProfiles) -> Result<QPolicy> {
    let bytes = files::read(path)?;
    let (float, header) = HostPolicy::decode_with_header(path, &bytes)?;
    let (q, _) = quantize_policy(&float, profiles, &header.metadata)?;
    Ok(QPolicy::decode(path, &q)?)
}

/// Calibration data: closed-loop rollouts of the float policy (a) over the test sequence of
/// `profiles` and (b) over every training chunk of every level from the episode reset state.
/// The previous command's input, in a layout that has one, is calibrated to at least the plant's
/// ±2 m/s² (docs/SEMANTICS.md §8). Returns the calibration and the number of inputs seen (each the
/// policy's layout of one step).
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
    // The previous command is bounded by the plant, not by what the policy happens to command:
    // behind the safety envelope it can be anything in ±2 m/s² (full braking included), so its
    // range is the plant's whole range, whatever the rollouts saw.
    if m.observation.previous_command() {
        let last = &mut cal.input[IN - 1];
        *last = last.max(acc_core::dynamics::A_MAX);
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
