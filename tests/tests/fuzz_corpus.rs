//! Replays the fuzzers' corpus (`fuzz/corpus/<target>/`, minimised with `cargo fuzz cmin`) and the
//! named regression inputs (`fuzz/regressions/<target>/`: seeds and every input that once failed)
//! through the same checks as the fuzz targets, on every CI run.

use std::path::Path;

use acc_core::{
    policy::{Mlp, Weights},
    profile,
    quant::QMlp,
};
use acc_train::config::TrainConfig;

/// The minimised corpus and the named regression inputs of one fuzz target, in a fixed order.
fn corpus(target: &str) -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let mut files = Vec::new();
    for dir in [root.join("corpus").join(target), root.join("regressions").join(target)] {
        match std::fs::read_dir(&dir) {
            Ok(entries) => files.extend(entries.flatten().map(|e| e.path()).filter(|p| p.is_file())),
            Err(e)
                if e.kind() == std::io::ErrorKind::NotFound && dir.ends_with(Path::new("regressions").join(target)) => {
            }
            Err(e) => panic!("{}: {e}", dir.display()),
        }
    }
    files.sort();
    files.iter().map(|p| std::fs::read(p).unwrap()).collect()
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

#[test]
fn config_toml_corpus() {
    let inputs = corpus("config_toml");
    assert!(!inputs.is_empty());
    for data in &inputs {
        let Ok(text) = std::str::from_utf8(data) else { continue };
        let Ok(cfg) = TrainConfig::from_toml(text) else { continue };
        if cfg.validate().is_ok() {
            let again = TrainConfig::from_toml(&cfg.to_toml()).expect("a written config reads back");
            assert_eq!(again, cfg, "config changed in a round trip");
        }
    }
}
