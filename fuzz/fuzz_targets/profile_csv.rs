//! The profile CSV reader on arbitrary text: never a panic, and accepted values are valid speeds.
//! The check itself is `acc_tests::fuzz_checks::profile_csv`, which CI replays on the corpus.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| acc_tests::fuzz_checks::profile_csv(data));
