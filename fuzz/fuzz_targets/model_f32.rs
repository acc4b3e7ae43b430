//! The f32 model decoder, fixed-size and owned, on arbitrary bytes: never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut m = Box::new(acc_core::policy::Mlp::<3, 16, 16, 1>::zeroed(0.0));
    // As given (container checks), and sealed in a valid container (the payload decoder).
    for bytes in [data.to_vec(), acc_core::model::seal(data)] {
        let _ = m.decode_into(&bytes);
        let _ = acc_core::policy::Weights::from_model_bytes(&bytes);
    }
});
