//! Replays the fuzzers' corpus (`fuzz/corpus/<target>/`, minimised with `cargo fuzz cmin`) and the
//! named regression inputs (`fuzz/regressions/<target>/`: seeds and every input that once failed)
//! through the same checks as the fuzz targets (`acc_tests::fuzz_checks`), on every CI run.

use std::path::{Path, PathBuf};

use acc_tests::fuzz_checks;

/// The minimised corpus (required) and the named regression inputs (if any) of one fuzz target,
/// in a fixed order.
fn corpus(target: &str) -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let list = |dir: &Path| -> Vec<PathBuf> {
        let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        entries.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect()
    };
    let mut files = list(&root.join("corpus").join(target));
    let regressions = root.join("regressions").join(target);
    if regressions.exists() {
        files.extend(list(&regressions));
    }
    files.sort();
    files.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

#[test]
fn model_f32_corpus() {
    let inputs = corpus("model_f32");
    assert!(!inputs.is_empty());
    inputs.iter().for_each(|data| fuzz_checks::model_f32(data));
}

#[test]
fn model_q8_corpus() {
    let inputs = corpus("model_q8");
    assert!(!inputs.is_empty());
    inputs.iter().for_each(|data| fuzz_checks::model_q8(data));
}

#[test]
fn profile_csv_corpus() {
    let inputs = corpus("profile_csv");
    assert!(!inputs.is_empty());
    inputs.iter().for_each(|data| fuzz_checks::profile_csv(data));
}

#[test]
fn config_toml_corpus() {
    let inputs = corpus("config_toml");
    assert!(!inputs.is_empty());
    inputs.iter().for_each(|data| fuzz_checks::config_toml(data));
}
