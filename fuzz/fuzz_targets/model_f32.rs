//! The f32 model decoder, fixed-size and owned, on arbitrary bytes: never a panic.
//! The check itself is `acc_tests::fuzz_checks::model_f32`, which CI replays on the corpus.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| acc_tests::fuzz_checks::model_f32(data));
