//! The quantised model decoder on arbitrary bytes, and the decoded policy on a few inputs: its
//! output never exceeds its own action scale (the controller then clamps to ±2 m/s²).
//! The check itself is `acc_tests::fuzz_checks::model_q8`, which CI replays on the corpus.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| acc_tests::fuzz_checks::model_q8(data));
