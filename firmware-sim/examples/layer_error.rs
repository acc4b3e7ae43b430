//! Where a quantised policy loses its precision: on the float policy's trajectory (behind the
//! envelope, as `firmware-sim check` makes it), the action error of each quantisation step alone,
//! the rest of the network left in float, then of the whole integer path.
//!
//! `cargo run --release -p firmware-sim --example layer_error -- MODEL.accp [PROFILES_DIR]`
//!
//! The quantisation is `firmware-sim quantize`'s (calibrated on the run's own profiles and, for a
//! run trained on the lead families, on those); the trajectory is over PROFILES_DIR's test
//! sequence, or the run's own. Beside the first layer's `i16` weights, its `i8` ones (the `Q8`
//! format, `firmware-sim quantize --first-layer int8`), for what they would cost.
//! Each row prints the largest and the 99th-percentile |Δa| (m/s², before the envelope) and the
//! steps over `firmware-sim check`'s 0.1 m/s².

use std::path::Path;

use acc_core::{
    dynamics::Observation,
    envelope::Envelope,
    observation::Window,
    policy::{Actor, Dense},
    quant::{self, QActor, QDense, Weight, infer::ACT_MAX},
};
use acc_host::{files, policy::HostPolicy, profiles::LevelProfiles};
use firmware_sim::policy::{IntegerInputs, calibrate, trained_on_families};

fn main() {
    let mut args = std::env::args().skip(1);
    let model = args.next().expect("usage: layer_error MODEL.accp [PROFILES_DIR]");
    let bytes = files::read(Path::new(&model)).expect("a model file");
    let (float, header) = HostPolicy::decode_with_header(Path::new(&model), &bytes).expect("an f32 model");
    let own = LevelProfiles::generate(header.metadata.profile_seed);
    let check = args.next().map_or_else(|| own.clone(), |d| LevelProfiles::load_dir(Path::new(&d)).expect("profiles"));
    let run = float.rollout(&check.test_sequence(), check.lengths(), Some(Envelope::DEFAULT)).expect("a rollout");
    let previous: Vec<f32> = std::iter::once(0.0).chain(run.records.iter().map(|r| r.a)).collect();
    let families = trained_on_families(header.metadata.config);
    macro_rules! dispatch {
        ($($variant:ident => ($in:literal, $h1:literal, $h2:literal)),* $(,)?) => {
            match &float {
                $(HostPolicy::$variant(m) => report(m, &own, families, &run.observations, &previous),)*
            }
        };
    }
    acc_core::for_supported_shapes!(dispatch);
}

/// The layer `q` back in the float layer's units, for inputs of scales `s_in` and outputs of
/// scale `s_out` (its accumulator's scale is `s_out · M / 2^s`).
fn dequantised<const I: usize, const O: usize, W: Weight>(
    q: &QDense<I, O, W>,
    s_in: &[f64; I],
    s_out: f64,
) -> Dense<I, O> {
    let mut d = Dense { weight: [[0.0; I]; O], bias: [0.0; O] };
    for o in 0..O {
        let r = q.requant(o).expect("a row");
        let s_acc = s_out * r.multiplier as f64 / 2f64.powi(r.shift as i32);
        for ((w, &qw), s) in d.weight[o].iter_mut().zip(&q.weight[o]).zip(s_in) {
            *w = (Into::<i32>::into(qw) as f64 * s_acc / s) as f32;
        }
        d.bias[o] = (q.bias[o] as f64 * s_acc) as f32;
    }
    d
}

/// The activations `h` on the integer grid of scale `s` (saturated as the firmware's).
fn on_grid<const N: usize>(h: [f32; N], s: f64) -> [f32; N] {
    h.map(|v| ((v.max(0.0) as f64 / s).round().min(ACT_MAX as f64) * s) as f32)
}

fn report<const H1: usize, const H2: usize, const IN: usize>(
    m: &Actor<H1, H2, IN>,
    own: &LevelProfiles,
    families: bool,
    observations: &[Observation],
    previous: &[f32],
) {
    let (cal, means) = calibrate(m, own, families).expect("calibration");
    let mut q = Box::new(QActor::<H1, H2, IN>::zeroed());
    quant::quantize(m, &cal, &means, &mut q).expect("quantisation");
    let mut q8 = Box::new(QActor::<H1, H2, IN, i8>::zeroed());
    quant::quantize(m, &cal, &means, &mut q8).expect("quantisation");
    let s_x: [f64; IN] = core::array::from_fn(|i| quant::activation_scale(cal.input[i]));
    let (s_h1, s_h2) = (quant::activation_scale(cal.hidden1), quant::activation_scale(cal.hidden2));
    let s_mean = 1.0 / (1u32 << quant::infer::TANH_IN_FRAC_BITS) as f64;
    let with = |layer: usize| {
        let mut v = m.clone();
        match layer {
            0 => v.l1 = dequantised(&q8.l1, &s_x, s_h1),
            1 => v.l1 = dequantised(&q.l1, &s_x, s_h1),
            2 => v.l2 = dequantised(&q.l2, &[s_h1; H1], s_h2),
            _ => v.l3 = dequantised(&q.l3, &[s_h2; H2], s_mean),
        }
        v
    };
    let swapped = [with(0), with(1), with(2), with(3)];
    let names = [
        "layer 1 weights as i8 (--first-layer int8)",
        "layer 1 weights (i16)",
        "layer 2 weights (i8)",
        "layer 3 weights (i8)",
        "inputs (i16)",
        "hidden 1 (i16)",
        "hidden 2 (i16)",
        "the integer path",
    ];
    let mut errors: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut window = Window::<f32>::new(m.observation);
    let mut ints = IntegerInputs::new(m.observation);
    for (&o, &a_prev) in observations.iter().zip(previous) {
        let x: [f32; IN] = window.next(o, a_prev);
        ints.push(o, a_prev);
        let raw: [i32; IN] = ints.window.input_array();
        let a = m.forward(&x)[0];
        let x_grid: [f32; IN] =
            core::array::from_fn(|i| (q.input[i].apply_clamped(raw[i], -ACT_MAX, ACT_MAX) as f64 * s_x[i]) as f32);
        let mut h1 = [0.0; H1];
        m.l1.forward(&x, &mut h1);
        let h1 = h1.map(|v| v.max(0.0));
        let mut h2 = [0.0; H2];
        m.l2.forward(&h1, &mut h2);
        let from_h2 = |h2: &[f32; H2]| {
            let mut mean = [0.0; 1];
            m.l3.forward(h2, &mut mean);
            m.action_scale * mean[0].tanh()
        };
        let from_h1 = |h1: &[f32; H1]| {
            let mut h2 = [0.0; H2];
            m.l2.forward(h1, &mut h2);
            from_h2(&h2.map(|v| v.max(0.0)))
        };
        let row = [
            swapped[0].forward(&x)[0],
            swapped[1].forward(&x)[0],
            swapped[2].forward(&x)[0],
            swapped[3].forward(&x)[0],
            m.forward(&x_grid)[0],
            from_h1(&on_grid(h1, s_h1)),
            from_h2(&on_grid(h2, s_h2)),
            q.forward(&raw)[0] as f32 / 1000.0,
        ];
        for (e, b) in errors.iter_mut().zip(row) {
            e.push((b - a).abs() as f64);
        }
    }
    println!("{:<44} {:>10} {:>10} {:>7}", "quantised alone", "max |Δa|", "p99 |Δa|", "> 0.1");
    for (name, mut e) in names.iter().zip(errors) {
        e.sort_by(f64::total_cmp);
        let p99 = e[(e.len() * 99 / 100).min(e.len() - 1)];
        let over = e.iter().filter(|&&v| v > 0.1).count();
        println!("{name:<44} {:>10.4} {p99:>10.4} {over:>7}", e[e.len() - 1]);
    }
}
