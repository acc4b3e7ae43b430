//! The profile CSV reader on arbitrary text: never a panic, and accepted values are valid speeds.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let mut out = [0.0f32; 2048];
        if let Ok(n) = acc_core::profile::parse_csv(text, &mut out) {
            assert!(out[..n].iter().all(|v| v.is_finite() && *v >= 0.0));
        }
    }
});
