//! The quantised model decoder on arbitrary bytes, and the decoded policy on a few inputs.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut q = Box::new(acc_core::quant::QMlp::<3, 16, 16, 1>::zeroed());
    if q.decode_into(data).is_ok() {
        for raw in [[0, 0, 0], [i32::MAX, i32::MIN, 17_500], [10_000, 10_000, 17_500]] {
            assert!(q.forward(&raw)[0].abs() <= 2000);
        }
    }
});
