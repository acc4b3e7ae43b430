//! The fuzz targets' checks, one function per target: `fuzz/fuzz_targets/*.rs` call them on
//! every generated input, and `tests/tests/fuzz_corpus.rs` on the committed corpus and regression
//! inputs, so the fuzzers and CI check exactly the same thing. Each panics on a violation.

use acc_core::{
    model,
    policy::{Actor, Weights},
    profile,
    quant::QActor,
};
use acc_train::config::TrainConfig;

/// The f32 model decoders, fixed-size and owned, on arbitrary bytes: never a panic. Each input
/// is decoded as given (container checks) and sealed in a valid container (the payload decoder).
pub fn model_f32(data: &[u8]) {
    let mut m = Box::new(Actor::<16, 16>::zeroed(0.0));
    for bytes in [data.to_vec(), model::seal(data)] {
        let _ = m.decode_into(&bytes);
        let _ = Weights::from_model_bytes(&bytes);
    }
}

/// The quantised model decoder on arbitrary bytes (as given and sealed), and a decoded policy on a
/// few inputs: its output never exceeds its own action scale (the controller then clamps to ±2 m/s²).
pub fn model_q8(data: &[u8]) {
    let mut q = Box::new(QActor::<16, 16>::zeroed());
    for bytes in [data.to_vec(), model::seal(data)] {
        if q.decode_into(&bytes).is_ok() {
            for raw in [[0, 0, 0], [i32::MAX, i32::MIN, 17_500], [10_000, 10_000, 17_500]] {
                assert!(q.forward(&raw)[0].abs() <= q.action_scale_mm, "output beyond the action scale");
            }
        }
    }
}

/// The profile CSV reader on arbitrary text: never a panic, and accepted values are valid speeds.
pub fn profile_csv(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let mut out = [0.0f32; 2048];
        if let Ok(n) = profile::parse_csv(text, &mut out) {
            assert!(out[..n].iter().all(|v| v.is_finite() && *v >= 0.0), "an accepted speed is not a valid speed");
        }
    }
}

/// The training config reader on arbitrary text: never a panic; a config that parses and
/// validates serialises and reads back to the same configuration.
pub fn config_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(cfg) = TrainConfig::from_toml(text) else { return };
    if cfg.validate().is_ok() {
        let again = TrainConfig::from_toml(&cfg.to_toml()).expect("a written config reads back");
        assert_eq!(again, cfg, "config changed in a round trip");
    }
}
