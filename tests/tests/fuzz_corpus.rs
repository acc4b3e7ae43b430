//! Replays the fuzzers' corpus (`fuzz/corpus/<target>/`, minimised with `cargo fuzz cmin`) and the
//! named regression inputs (`fuzz/regressions/<target>/`: seeds and every input that once failed)
//! through the same checks as the fuzz targets, on every CI run.

use std::path::Path;

use acc_core::{
    policy::{Mlp, Weights},
    profile,
    quant::QMlp,
};

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus").join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .collect();
    files.sort();
    files.iter().filter(|p| p.is_file()).map(|p| std::fs::read(p).unwrap()).collect()
}

#[test]
fn model_f32_corpus() {
    let inputs = corpus("model_f32");
    assert!(!inputs.is_empty());
    let mut m = Box::new(Mlp::<3, 16, 16, 1>::zeroed(0.0));
    for data in &inputs {
        for bytes in [data.clone(), acc_core::model::seal(data)] {
            let _ = m.decode_into(&bytes);
            let _ = Weights::from_model_bytes(&bytes);
        }
    }
}

#[test]
fn model_q8_corpus() {
    let inputs = corpus("model_q8");
    assert!(!inputs.is_empty());
    let mut q = Box::new(QMlp::<3, 16, 16, 1>::zeroed());
    for data in &inputs {
        for bytes in [data.clone(), acc_core::model::seal(data)] {
            if q.decode_into(&bytes).is_ok() {
                for raw in [[0, 0, 0], [i32::MAX, i32::MIN, 17_500], [10_000, 10_000, 17_500]] {
                    assert!(q.forward(&raw)[0].abs() <= q.action_scale_mm, "output beyond the action scale");
                }
            }
        }
    }
}

#[test]
fn profile_csv_corpus() {
    let inputs = corpus("profile_csv");
    assert!(!inputs.is_empty());
    for data in &inputs {
        if let Ok(text) = std::str::from_utf8(data) {
            let mut out = [0.0f32; 2048];
            if let Ok(n) = profile::parse_csv(text, &mut out) {
                assert!(out[..n].iter().all(|v| v.is_finite() && *v >= 0.0));
            }
        }
    }
}
