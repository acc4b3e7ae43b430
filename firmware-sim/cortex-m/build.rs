//! Bakes the quantised model (`ACC_MODEL`, default: the golden test fixture), the scene (the test
//! sequence of profile seed 0, or `ACC_LEAD`: one scenario's scene CSV, its lead speeds, cuts and
//! reading errors, as `acc-eval scenario-lead` writes it; a profile CSV is a lead alone), the
//! safety envelope setting (`ACC_ENVELOPE=on|off`, default on, as deployed) and the host's trace
//! hash into the image as `static` data, and picks the memory map.

use std::{env, fmt::Write as _, fs, path::PathBuf};

use acc_core::{
    cut::CutGap,
    envelope::Envelope,
    model,
    profile::{self, TestSequence},
    quant::{FirstLayer, QActor, Reference},
    scene::{Scene, SceneBuf},
};

/// The policy of `bytes`, whose number format is `format`, its first layer's weights as the file
/// holds them (`i8` for the `Q8` format: the smaller image), with the host's trace hash, into `out`.
fn emit<const H1: usize, const H2: usize, const IN: usize>(
    bytes: &[u8],
    format: model::NumberFormat,
    scene: (Scene<'_>, [usize; 3]),
    envelope: bool,
    out: &mut String,
) {
    match format {
        model::NumberFormat::Q8 => emit_as::<H1, H2, IN, i8>(bytes, scene, envelope, out),
        _ => emit_as::<H1, H2, IN, i16>(bytes, scene, envelope, out),
    }
}

fn emit_as<const H1: usize, const H2: usize, const IN: usize, W1: FirstLayer + std::fmt::Display>(
    bytes: &[u8],
    (scene, lengths): (Scene<'_>, [usize; 3]),
    envelope: bool,
    out: &mut String,
) {
    let mut q = Box::new(QActor::<H1, H2, IN, W1>::zeroed());
    q.decode_into(bytes).expect("a quantised model file");
    let env = envelope.then_some(Envelope::DEFAULT);
    let expected = acc_core::closed_loop::closed_loop_with(Reference, &q, env, scene, lengths, |_, o| o, |_, _| {})
        .expect("host loop");
    let _ = writeln!(
        out,
        "pub const ENVELOPE: Option<acc_core::envelope::Envelope> = {};",
        if envelope { "Some(acc_core::envelope::Envelope::DEFAULT)" } else { "None" }
    );
    let _ = writeln!(out, "pub const EXPECTED_HASH: u64 = 0x{:016x};", expected.hash.0);
    out.push_str(&acc_bake::policy_static(&q));
}

fn main() {
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    let model_path = env::var("ACC_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|_| manifest.join("../../tests/fixtures/golden-16x16-wide.q8.accp"));
    println!("cargo:rerun-if-env-changed=ACC_MODEL");
    println!("cargo:rerun-if-env-changed=ACC_BENCH_STEPS");
    println!("cargo:rerun-if-env-changed=ACC_ENVELOPE");
    println!("cargo:rerun-if-env-changed=ACC_LEAD");
    let envelope = match env::var("ACC_ENVELOPE").as_deref() {
        Ok("off") => false,
        Ok("on") | Err(_) => true,
        Ok(other) => panic!("ACC_ENVELOPE={other}: expected on or off"),
    };
    println!("cargo:rerun-if-changed={}", model_path.display());
    let bytes = fs::read(&model_path).unwrap_or_else(|e| panic!("{}: {e}", model_path.display()));
    let header = model::read_header(&bytes).expect("model header");
    let (shape, format) = (header.shape, header.number_format);
    // A scenario's scene is one segment; the test sequence is the paper's three levels.
    let (buf, lengths) = match env::var("ACC_LEAD") {
        Ok(path) => {
            println!("cargo:rerun-if-changed={path}");
            let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("ACC_LEAD={path}: {e}"));
            let buf = SceneBuf::parse_csv(&text).unwrap_or_else(|e| panic!("ACC_LEAD={path}: {e}"));
            let n = buf.lead.len();
            (buf, [n, 0, 0])
        }
        Err(_) => (
            SceneBuf { lead: TestSequence::generate(0).as_slice().to_vec(), ..SceneBuf::default() },
            [profile::PROFILE_LEN; 3],
        ),
    };
    let (scene, lead) = (buf.scene(), buf.lead.as_slice());

    let mut out = String::from("use acc_core::quant::{QActor, QDense, QMlp, Requant};\n");
    // One arm per shape of acc-core's one list.
    macro_rules! dispatch {
        ($($variant:ident => ($in:literal, $h1:literal, $h2:literal)),* $(,)?) => {
            match (shape.input, shape.hidden1, shape.hidden2) {
                $(($in, $h1, $h2) => emit::<$h1, $h2, $in>(&bytes, format, (scene, lengths), envelope, &mut out),)*
                _ => panic!("no firmware build for the shape {shape} (supported: {})", acc_core::shapes::SupportedList),
            }
        };
    }
    acc_core::for_supported_shapes!(dispatch);
    let bench: usize = env::var("ACC_BENCH_STEPS").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
    let _ = writeln!(
        out,
        "/// Control steps of the instruction-count build (0: the normal image).\npub const BENCH_STEPS: usize = {bench};"
    );
    let f = |v: f32| format!("f32::from_bits(0x{:08x})", v.to_bits());
    let bits: Vec<String> = lead.iter().map(|&v| f(v)).collect();
    let _ = writeln!(out, "pub static LEAD: [f32; {}] = [{}];", lead.len(), bits.join(","));
    let cuts: Vec<String> = scene
        .cuts
        .iter()
        .map(|c| {
            let gap = match c.gap {
                CutGap::At(g) => format!("At({})", f(g)),
                CutGap::Beyond(x) => format!("Beyond({})", f(x)),
            };
            format!("acc_core::cut::Cut {{ step: {}, gap: acc_core::cut::CutGap::{gap} }}", c.step)
        })
        .collect();
    let _ = writeln!(
        out,
        "/// The changes of the vehicle ahead.\npub static CUTS: [acc_core::cut::Cut; {}] = [{}];",
        cuts.len(),
        cuts.join(",")
    );
    let errors: Vec<String> = scene
        .errors
        .iter()
        .map(|e| {
            format!("acc_core::reading_noise::ReadingError {{ lead_speed: {}, gap: {} }}", f(e.lead_speed), f(e.gap))
        })
        .collect();
    let _ = writeln!(
        out,
        "/// The errors of each step's reading (none: exact readings).\npub static ERRORS: \
         [acc_core::reading_noise::ReadingError; {}] = [{}];",
        errors.len(),
        errors.join(",")
    );
    let _ = writeln!(
        out,
        "/// The segments of `LEAD` the metrics are kept for.\npub const LENGTHS: [usize; 3] = {lengths:?};"
    );
    // The minimal image's measurement frames: the first lead speeds in mm/s (no f32 decode).
    let mm: Vec<String> =
        lead.iter().take(64).map(|&v| acc_core::guard::to_milli(v).unwrap_or(0).to_string()).collect();
    let _ = writeln!(out, "pub static LEAD_MM: [i32; {}] = [{}];", mm.len(), mm.join(","));
    let out_dir = PathBuf::from(env::var("OUT_DIR").unwrap());
    fs::write(out_dir.join("generated.rs"), out).unwrap();

    let memory = if env::var_os("CARGO_FEATURE_M0").is_some() { "memory-m0.x" } else { "memory-m4.x" };
    fs::copy(manifest.join(memory), out_dir.join("memory.x")).unwrap();
    // cortex-m-rt's `device` feature includes a device.x (the interrupt handlers' weak names);
    // the images bring their own 32-entry table (src/vectors.rs) and name no handler.
    fs::write(out_dir.join("device.x"), "/* no device-specific interrupt handlers */\n").unwrap();
    println!("cargo:rustc-link-search={}", out_dir.display());
    println!("cargo:rerun-if-changed={memory}");
}
