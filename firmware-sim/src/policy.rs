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
    quant::{self, Calibration, Feedback, FirstLayer, Means, QActor},
};

use crate::feedback::Moments;
pub use acc_host::qpolicy::QPolicy;
use acc_host::{families, files, policy::HostPolicy, profiles::LevelProfiles, rollout};

use crate::{Error, Result};

macro_rules! shapes {
    ($($variant:ident => ($in:literal, $h1:literal, $h2:literal)),* $(,)?) => {
        /// Quantises a float policy of a supported shape (calibrated on `profiles`), its first
        /// layer's weights int16 (the `Q8Wide` format).
        pub fn quantize_policy(float: &HostPolicy, profiles: &LevelProfiles, meta: &Metadata<'_>) -> Result<(Vec<u8>, u64)> {
            quantize_policy_with(float, profiles, meta, Options::default())
        }

        /// [`quantize_policy`] with the choices in `options`.
        pub fn quantize_policy_with(
            float: &HostPolicy,
            profiles: &LevelProfiles,
            meta: &Metadata<'_>,
            options: Options,
        ) -> Result<(Vec<u8>, u64)> {
            match float {
                $(HostPolicy::$variant(m) => quantize_mlp(m, profiles, meta, options),)*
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
/// `profiles`, (b) over every training chunk of every level from the episode reset state and,
/// with `families` (a run trained on the broad lead families, whose speeds reach 36 m/s), (c)
/// over [`FAMILY_CALIBRATION_SEEDS`] episodes of each broad family.
/// The previous command's input, in a layout that has one, is calibrated to at least the plant's
/// ±2 m/s² (docs/SEMANTICS.md §8). Returns the calibration and the number of inputs seen (each the
/// policy's layout of one step).
pub fn calibrate<const H1: usize, const H2: usize, const IN: usize>(
    m: &Actor<H1, H2, IN>,
    profiles: &LevelProfiles,
    families: bool,
) -> Result<(Calibration<IN>, Box<Means<IN, H1, H2>>)> {
    calibrate_into(m, profiles, families, None)
}

/// [`calibrate`], the layer inputs' covariances gathered into `moments` too (for error-feedback
/// rounding).
pub fn calibrate_into<const H1: usize, const H2: usize, const IN: usize>(
    m: &Actor<H1, H2, IN>,
    profiles: &LevelProfiles,
    families: bool,
    mut moments: Option<&mut Moments>,
) -> Result<(Calibration<IN>, Box<Means<IN, H1, H2>>)> {
    let (mut cal, mut means) = (Calibration::default(), Box::<Means<IN, H1, H2>>::default());
    let test = profiles.test_sequence();
    let mut episodes: Vec<&[f32]> = vec![&test];
    for level in profile::Level::ALL {
        let p = profiles.level(level);
        episodes.extend((0..profile::chunk_count(p.len())).filter_map(|i| profile::chunk(p, i)));
    }
    let mut family_episodes: Vec<Vec<f32>> = Vec::new();
    if families {
        for (i, f) in families::BROAD.iter().enumerate() {
            for seed in FAMILY_CALIBRATION_SEEDS {
                family_episodes.push(families::episode(&f.family, seed, i as u64, FAMILY_CALIBRATION_STEPS).1);
            }
        }
    }
    episodes.extend(family_episodes.iter().map(Vec::as_slice));
    for lead in episodes {
        let lengths = [lead.len(), 0, 0];
        let mut window = Window::new(m.observation);
        rollout::run_with_previous(lead, lengths, |o, a_prev| {
            let x = window.next(o, a_prev);
            cal.observe(m, &x);
            means.observe(m, &x);
            if let Some(moments) = moments.as_deref_mut() {
                moments.observe(m, &x);
            }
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

/// The seeds of the broad families' calibration episodes (none a validation or held-out seed).
pub const FAMILY_CALIBRATION_SEEDS: core::ops::Range<u64> = 0..10;
/// The steps of each broad family's calibration episode.
pub const FAMILY_CALIBRATION_STEPS: usize = 1_200;

/// Whether the run whose configuration (TOML text, a model file's metadata) is `config` trained on
/// the broad lead families (`leads = "broad"` or `"paper+broad"`; docs/SEMANTICS.md §14).
pub fn trained_on_families(config: &str) -> bool {
    let leads = config.parse::<toml::Table>().ok().and_then(|t| t.get("leads")?.as_str().map(str::to_string));
    leads.is_some_and(|l| l != "paper")
}

/// The first layer's weight type of a quantisation (docs/SEMANTICS.md, "Quantised policy").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum FirstLayerWeights {
    /// int16 (the `Q8Wide` format): the precision policies trained to 36 m/s need.
    #[default]
    Int16,
    /// int8 (the `Q8` format): `IN · H1` bytes less flash in the images, where the check still
    /// passes (the paper-trained policies).
    Int8,
}

/// How the quantiser rounds each row's weights (docs/SEMANTICS.md, "Quantised policy").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Rounding {
    /// Each weight to its nearest integer.
    #[default]
    Nearest,
    /// One input at a time, each error carried onto the inputs not yet rounded as the
    /// calibration data's covariance says (error feedback, GPTQ).
    Feedback,
}

/// The quantiser's choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Options {
    /// The first layer's weight type.
    pub first_layer: FirstLayerWeights,
    /// How each row's weights are rounded.
    pub rounding: Rounding,
}

fn quantize_mlp<const H1: usize, const H2: usize, const IN: usize>(
    m: &Actor<H1, H2, IN>,
    profiles: &LevelProfiles,
    meta: &Metadata<'_>,
    options: Options,
) -> Result<(Vec<u8>, u64)> {
    let mut moments = (options.rounding == Rounding::Feedback).then(Moments::new::<H1, H2, IN>);
    let (cal, means) = calibrate_into(m, profiles, trained_on_families(meta.config), moments.as_mut())?;
    let factors = moments.map(|mo| mo.factors());
    let feedback = factors.as_ref().map(|[input, hidden1, hidden2]| Feedback { input, hidden1, hidden2 });
    let bytes = match options.first_layer {
        FirstLayerWeights::Int16 => encode::<H1, H2, IN, i16>(m, &cal, &means, feedback.as_ref(), meta)?,
        FirstLayerWeights::Int8 => encode::<H1, H2, IN, i8>(m, &cal, &means, feedback.as_ref(), meta)?,
    };
    Ok((bytes, cal.count))
}

fn encode<const H1: usize, const H2: usize, const IN: usize, W1: FirstLayer>(
    m: &Actor<H1, H2, IN>,
    cal: &Calibration<IN>,
    means: &Means<IN, H1, H2>,
    feedback: Option<&Feedback<'_>>,
    meta: &Metadata<'_>,
) -> Result<Vec<u8>> {
    let mut q = Box::new(QActor::<H1, H2, IN, W1>::zeroed());
    match feedback {
        None => quant::quantize(m, cal, means, &mut q),
        Some(f) => quant::quantize_with_feedback(m, cal, means, f, &mut q),
    }
    .map_err(Error::Quantise)?;
    q.to_model_bytes(meta).map_err(Error::Quantise)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_on_the_broad_families_is_told_by_its_configuration() {
        assert!(!trained_on_families("schedule = \"mixed\"\nseed = 0\n\n[sac]\nactor_hidden1 = 64\n"));
        assert!(!trained_on_families("leads = \"paper\"\n"));
        assert!(trained_on_families("schedule = \"mixed\"\nleads = \"broad\"\n"));
        assert!(trained_on_families("leads = \"paper+broad\"\n[sac]\nobservation = \"filters+prev\"\n"));
        // An imported model has no configuration; a `leads` key inside a table is not the run's.
        assert!(!trained_on_families(""));
        assert!(!trained_on_families("[sac]\nleads = \"broad\"\n"));
        assert!(!trained_on_families("not toml ["));
    }
}
