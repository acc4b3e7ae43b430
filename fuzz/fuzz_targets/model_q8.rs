//! The quantised model decoder on arbitrary bytes, and the decoded policy on a few inputs: its
//! output never exceeds its own action scale (the controller then clamps to ±2 m/s²).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut q = Box::new(acc_core::quant::QMlp::<3, 16, 16, 1>::zeroed());
    // As given (container checks), and sealed in a valid container (the payload decoder).
    for bytes in [data.to_vec(), acc_core::model::seal(data)] {
        if q.decode_into(&bytes).is_ok() {
            for raw in [[0, 0, 0], [i32::MAX, i32::MIN, 17_500], [10_000, 10_000, 17_500]] {
                assert!(q.forward(&raw)[0].abs() <= q.action_scale_mm, "output beyond the action scale");
            }
        }
    }
});
