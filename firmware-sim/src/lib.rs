//! Host side of the firmware: post-training quantisation of a float model file, the
//! deterministic integer control loop over the test sequence, the float-vs-fixed check and the
//! C header export. The loop itself is acc-core's [`acc_core::quant::closed_loop`], the same code
//! the Cortex-M images run.

pub mod faults;

use std::{fmt::Write as _, path::Path};

use acc_core::{
    dynamics::StepRecord,
    model::{self, Metadata, NumberFormat},
    policy::Mlp,
    profile,
    quant::{self, Calibration, LoopSummary, QMlp},
};
use acc_eval::{Error, Result, policy::HostPolicy, profiles::LevelProfiles, rollout::Rollout};

macro_rules! shapes {
    ($($variant:ident => ($h1:literal, $h2:literal)),* $(,)?) => {
        /// A quantised actor of one of the supported shapes.
        #[derive(Debug, Clone)]
        pub enum QPolicy {
            $(
                #[doc = concat!("`3 → ", stringify!($h1), " → ", stringify!($h2), " → 1`.")]
                $variant(Box<QMlp<3, $h1, $h2, 1>>),
            )*
        }

        impl QPolicy {
            /// Decodes a quantised model file.
            pub fn decode(path: &Path, bytes: &[u8]) -> Result<Self> {
                let err = |error| Error::Model { path: path.to_path_buf(), error };
                let header = model::read_header(bytes).map_err(err)?;
                header.expect(NumberFormat::Q8, header.shape).map_err(err)?;
                $(
                    if header.shape == QMlp::<3, $h1, $h2, 1>::SHAPE {
                        let mut q = Box::new(QMlp::<3, $h1, $h2, 1>::zeroed());
                        q.decode_into(bytes).map_err(err)?;
                        return Ok(QPolicy::$variant(q));
                    }
                )*
                Err(Error::UnsupportedShape { path: path.to_path_buf(), shape: header.shape, supported: acc_eval::policy::supported_list() })
            }

            /// The closed loop over `lead` (see [`quant::closed_loop`]).
            pub fn closed_loop(
                &self,
                lead: &[f32],
                lengths: [usize; 3],
                sensor: impl FnMut(usize, [f32; 3]) -> [f32; 3],
                on_step: impl FnMut(&StepRecord, i32),
            ) -> Result<LoopSummary> {
                let r = match self {
                    $(QPolicy::$variant(q) => quant::closed_loop(q, lead, lengths, sensor, on_step),)*
                };
                r.map_err(|error| Error::Rollout { step: 0, error })
            }

            /// The action (mm/s²) for one observation, through the sensor conversion.
            pub fn act_mm(&self, obs: [f32; 3]) -> i32 {
                let f = quant::frame_of(&obs);
                let raw = [f.v, f.v_lead, f.d];
                match self {
                    $(QPolicy::$variant(q) => q.forward(&raw)[0],)*
                }
            }

            /// The C header of this policy.
            pub fn c_header(&self, guard: &str) -> String {
                match self {
                    $(QPolicy::$variant(q) => c_header(q, guard),)*
                }
            }
        }

        /// Quantises a float policy of a supported shape.
        pub fn quantize_policy(float: &HostPolicy, profiles: &LevelProfiles, meta: &Metadata<'_>) -> Result<(Vec<u8>, u64)> {
            match float {
                $(HostPolicy::$variant(m) => quantize_mlp(m, profiles, meta),)*
            }
        }
    };
}

acc_eval::for_supported_shapes!(shapes);

impl QPolicy {
    /// Reads and decodes a quantised model file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::decode(path, &acc_eval::files::read(path)?)
    }
}

/// Calibration data: closed-loop rollouts of the float policy (a) over the test sequence of
/// `profiles` and (b) over every training chunk of every level from the episode reset state.
/// Returns the calibration and the number of observations.
pub fn calibrate<const H1: usize, const H2: usize>(
    m: &Mlp<3, H1, H2, 1>,
    profiles: &LevelProfiles,
) -> Result<Calibration<3>> {
    let mut cal = Calibration::default();
    let test = profiles.test_sequence();
    let mut episodes: Vec<&[f32]> = vec![&test];
    for level in profile::Level::ALL {
        let p = profiles.level(level);
        episodes.extend((0..profile::chunk_count(p.len())).filter_map(|i| profile::chunk(p, i)));
    }
    for lead in episodes {
        let lengths = [lead.len(), 0, 0];
        acc_eval::rollout::run(lead, lengths, |o| {
            cal.observe(m, &o);
            m.forward(&o)[0]
        })?;
    }
    Ok(cal)
}

fn quantize_mlp<const H1: usize, const H2: usize>(
    m: &Mlp<3, H1, H2, 1>,
    profiles: &LevelProfiles,
    meta: &Metadata<'_>,
) -> Result<(Vec<u8>, u64)> {
    let cal = calibrate(m, profiles)?;
    let mut q = Box::new(QMlp::<3, H1, H2, 1>::zeroed());
    let err = |error| Error::Model { path: "(quantisation)".into(), error };
    quant::quantize(m, &cal, &mut q).map_err(err)?;
    Ok((q.to_model_bytes(meta).map_err(err)?, cal.count))
}

/// A run of the firmware loop with its records.
#[derive(Debug, Clone)]
pub struct FirmwareRun {
    /// The rollout rebuilt from the records.
    pub rollout: Rollout,
    /// The actions (mm/s²).
    pub actions_mm: Vec<i32>,
    /// Hash, faults, metrics.
    pub summary: LoopSummary,
}

/// Runs the quantised policy over the test sequence of `profiles`.
pub fn run_firmware(q: &QPolicy, profiles: &LevelProfiles) -> Result<FirmwareRun> {
    let lead = profiles.test_sequence();
    let mut records = Vec::with_capacity(lead.len());
    let mut actions_mm = Vec::with_capacity(lead.len());
    let summary = q.closed_loop(
        &lead,
        profiles.lengths(),
        |_, o| o,
        |r, a| {
            records.push(*r);
            actions_mm.push(a);
        },
    )?;
    Ok(FirmwareRun { rollout: Rollout::from_records(&lead, profiles.lengths(), records), actions_mm, summary })
}

/// The largest per-step action difference (m/s²) between the float policy and its quantised twin
/// on the given observations (normally the float trajectory's).
pub fn max_action_difference(float: &HostPolicy, q: &QPolicy, observations: &[[f32; 3]]) -> f64 {
    observations.iter().map(|&o| (float.act(o) as f64 - q.act_mm(o) as f64 / 1000.0).abs()).fold(0.0, f64::max)
}

fn c_array<T: std::fmt::Display>(out: &mut String, ty: &str, name: &str, dims: &str, values: impl Iterator<Item = T>) {
    let _ = write!(out, "static const {ty} {name}{dims} = {{");
    for (i, v) in values.enumerate() {
        if i % 16 == 0 {
            out.push_str("\n    ");
        }
        let _ = write!(out, "{v}, ");
    }
    out.push_str("\n};\n\n");
}

fn c_dense<const I: usize, const O: usize>(out: &mut String, name: &str, d: &quant::QDense<I, O>) {
    c_array(out, "int8_t", &format!("{name}_weight"), &format!("[{O}][{I}]"), d.weight.iter().flatten());
    c_array(out, "int32_t", &format!("{name}_bias"), &format!("[{O}]"), d.bias.iter());
    c_array(out, "int32_t", &format!("{name}_multiplier"), &format!("[{O}]"), d.requant.iter().map(|r| r.multiplier));
    c_array(out, "uint8_t", &format!("{name}_shift"), &format!("[{O}]"), d.requant.iter().map(|r| r.shift));
}

/// A C header with the shapes, weights and requantisation parameters as `const` arrays.
pub fn c_header<const H1: usize, const H2: usize>(q: &QMlp<3, H1, H2, 1>, guard: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "/* Quantised ACC actor, generated by `firmware-sim export-c`. Do not edit.");
    let _ = writeln!(s, " *");
    let _ = writeln!(s, " * Inference (integer only; see acc-core/src/quant/infer.rs, which is the reference):");
    let _ = writeln!(
        s,
        " *   requant(x, M, s) = (int64)x * M + (1 << (s - 1)) >> s   (round half toward +inf), then saturate"
    );
    let _ = writeln!(
        s,
        " *   x_i  = sat16(requant(sensor_i, INPUT_MULTIPLIER[i], INPUT_SHIFT[i]))   sensors in mm/s, mm/s, mm"
    );
    let _ = writeln!(
        s,
        " *   h1_o = clamp(requant(L1_BIAS[o] + sum_i L1_WEIGHT[o][i] * x_i, L1_MULTIPLIER[o], L1_SHIFT[o]), 0, 32767)"
    );
    let _ = writeln!(s, " *   h2_o = likewise with L2_*; mean = clamp(requant(L3 ...), -32768, 32768)   (Q3.12)");
    let _ = writeln!(
        s,
        " *   accel_mm_s2 = (ACTION_SCALE_MM * tanh_q15(mean) + 16384) >> 15   (tanh: table of 257 Q15 entries, step 1/32)"
    );
    let _ = writeln!(s, " */\n#ifndef {guard}\n#define {guard}\n\n#include <stdint.h>\n");
    let _ =
        writeln!(s, "#define ACC_INPUTS 3\n#define ACC_HIDDEN1 {H1}\n#define ACC_HIDDEN2 {H2}\n#define ACC_OUTPUTS 1");
    let _ = writeln!(s, "#define ACC_ACTION_SCALE_MM {}\n", q.action_scale_mm);
    c_array(&mut s, "int32_t", "ACC_INPUT_MULTIPLIER", "[3]", q.input.iter().map(|r| r.multiplier));
    c_array(&mut s, "uint8_t", "ACC_INPUT_SHIFT", "[3]", q.input.iter().map(|r| r.shift));
    c_dense(&mut s, "ACC_L1", &q.l1);
    c_dense(&mut s, "ACC_L2", &q.l2);
    c_dense(&mut s, "ACC_L3", &q.l3);
    c_array(&mut s, "int16_t", "ACC_TANH_Q15", "[257]", (0..=256).map(|k| quant::tanh_q15(k << 7)));
    let _ = writeln!(s, "#endif /* {guard} */");
    s
}
