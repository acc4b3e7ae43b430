//! The policy shape the library is built for: `ACC_HIDDEN=H` (both hidden layers, default 16)
//! and `ACC_INPUTS=N` (the observation layout's width, default 3: the paper's), the weights given
//! to `acc_controller_init` at run time. Or `ACC_MODEL=path.q8.accp`: the model is baked into
//! the library as a `static` (flash), its shape is the library's, and `acc_controller_init` takes
//! no model (cfg `acc_builtin_model`). A model to bake must not collide, without the envelope, on
//! the test sequence of profile seed 0 or of a validation seed (2001–2003): the build refuses it,
//! naming the profiles, unless `ACC_DEPLOY_COLLIDING=1`.

use std::{env, fs, path::PathBuf};

use acc_core::{
    closed_loop::closed_loop,
    model,
    profile::{TestSequence, VALIDATION_SEEDS},
    quant::QActor,
};

fn baked<const H1: usize, const H2: usize, const IN: usize>(bytes: &[u8]) -> String {
    let mut q = Box::new(QActor::<H1, H2, IN>::zeroed());
    q.decode_into(bytes).unwrap_or_else(|e| panic!("ACC_MODEL: not a quantised model file: {e}"));
    refuse_if_colliding(&q);
    format!("use acc_core::quant::{{QActor, QDense, QMlp, Requant}};\n{}", acc_bake::policy_static(&q))
}

/// The deploy gate of a baked model: the integer controller alone (no envelope) on the test
/// sequence of profile seed 0 and of each validation seed.
fn refuse_if_colliding<const H1: usize, const H2: usize, const IN: usize>(q: &QActor<H1, H2, IN>) {
    if env::var("ACC_DEPLOY_COLLIDING").as_deref() == Ok("1") {
        return;
    }
    let collisions: Vec<String> = std::iter::once(0)
        .chain(VALIDATION_SEEDS)
        .filter_map(|seed| {
            let lead = TestSequence::generate(seed);
            let run = closed_loop(q, None, lead.as_slice(), [1200; 3], |_, o| o, |_, _| {}).expect("a test sequence");
            let n = run.metrics.overall().finish().collisions;
            (n > 0).then(|| format!("{n} colliding step(s) on profile seed {seed}"))
        })
        .collect();
    if !collisions.is_empty() {
        panic!(
            "ACC_MODEL: the policy collides ({}): not deployed; ACC_DEPLOY_COLLIDING=1 builds it anyway",
            collisions.join(", ")
        );
    }
}

fn main() {
    println!("cargo:rerun-if-env-changed=ACC_HIDDEN");
    println!("cargo:rerun-if-env-changed=ACC_INPUTS");
    println!("cargo:rerun-if-env-changed=ACC_MODEL");
    println!("cargo:rerun-if-env-changed=ACC_DEPLOY_COLLIDING");
    println!("cargo::rustc-check-cfg=cfg(acc_builtin_model)");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap());
    let source = if let Ok(path) = env::var("ACC_MODEL") {
        println!("cargo:rerun-if-changed={path}");
        println!("cargo:rustc-cfg=acc_builtin_model");
        let bytes = fs::read(&path).unwrap_or_else(|e| panic!("ACC_MODEL={path}: {e}"));
        let shape = model::read_header(&bytes).unwrap_or_else(|e| panic!("ACC_MODEL={path}: {e}")).shape;
        // One arm per shape of acc-core's one list.
        macro_rules! dispatch {
            ($($variant:ident => ($in:literal, $h1:literal, $h2:literal)),* $(,)?) => {
                match (shape.input, shape.hidden1, shape.hidden2) {
                    $(($in, $h1, $h2) => baked::<$h1, $h2, $in>(&bytes),)*
                    _ => panic!(
                        "ACC_MODEL={path}: no library build for the shape {shape} (supported: {})",
                        acc_core::shapes::SupportedList
                    ),
                }
            };
        }
        acc_core::for_supported_shapes!(dispatch)
    } else {
        let h: usize = match env::var("ACC_HIDDEN") {
            Err(_) => 16,
            Ok(v) => v.parse().unwrap_or_else(|_| panic!("ACC_HIDDEN={v}: expected a width such as 16, 64 or 256")),
        };
        let n: usize = match env::var("ACC_INPUTS") {
            Err(_) => 3,
            Ok(v) => v.parse().unwrap_or_else(|_| panic!("ACC_INPUTS={v}: expected an input width such as 3 or 7")),
        };
        if !acc_core::shapes::is_supported(n, h, h) {
            panic!(
                "ACC_INPUTS={n} ACC_HIDDEN={h}: not a supported shape (supported: {})",
                acc_core::shapes::SupportedList
            );
        }
        format!(
            "/// Hidden widths this build serves.\npub const H1: usize = {h};\n/// Second hidden width.\npub const H2: usize = {h};\n\
             /// Input width this build serves.\npub const IN: usize = {n};\n"
        )
    };
    fs::write(out.join("shape.rs"), source).unwrap();
}
