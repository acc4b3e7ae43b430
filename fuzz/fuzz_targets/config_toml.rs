//! The training config reader on arbitrary text: never a panic; a file that parses and validates
//! serialises and reads back to the same configuration.
//! The check itself is `acc_tests::fuzz_checks::config_toml`, which CI replays on the corpus.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| acc_tests::fuzz_checks::config_toml(data));
