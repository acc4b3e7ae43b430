//! Shared helpers of the integration tests. The cross-crate tests live in `tests/tests/`; the
//! command-line tests live beside each binary (`acc-train/tests`, `acc-eval/tests`,
//! `firmware-sim/tests`, `acc-reproduce/tests`), where Cargo builds the binary for them (`CARGO_BIN_EXE_*`).

pub mod fuzz_checks;
pub mod mutants;

use std::{
    path::{Path, PathBuf},
    process::{Command, Output},
};

/// Runs an executable with arguments.
pub fn run(exe: &str, args: &[&str]) -> Output {
    Command::new(exe).args(args).output().expect("spawn")
}

/// A committed test fixture (`tests/fixtures/NAME`).
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(name)
}

/// A file committed anywhere in the repository, by its path from the repository's root (e.g.
/// `docs/results/policy-64x64/policy.accp`).
pub fn repo_file(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

/// stdout and stderr of an output as text.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Asserts a bad-input failure: exit status 2, a message containing `needle`, no panic text.
pub fn assert_bad(o: &Output, needle: &str) {
    let t = text(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2 for bad input, got {:?}: {t}", o.status);
    assert!(t.contains(needle), "message should mention `{needle}`: {t}");
    assert!(!t.contains("panicked"), "panic text: {t}");
}

/// Metrics recomputed from a `trajectory.csv` with acc-core's accumulators.
pub fn recompute(trajectory: &Path) -> acc_host::eval_files::EvalMetrics {
    let rollout = acc_host::eval_files::read_trajectory(trajectory).expect("a trajectory.csv");
    acc_host::eval_files::EvalMetrics::from_rollout(&rollout)
}
