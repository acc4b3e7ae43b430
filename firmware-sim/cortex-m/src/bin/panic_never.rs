//! Proof that the firmware control path cannot panic, on inputs the optimiser cannot see
//! (`black_box`): the f32 sensor decode (`guard::frame_of`: readings in SI units to a sensor
//! frame), the control step on that frame and on an integer frame (sensor guard, quantised
//! forward pass on the target's deployed kernel, saturation, the safety envelope as the image is
//! built), and the run-time model decode the C library does (`model::read_header`, the shape
//! check, `QActor::decode_into`). The panic handler calls a function that exists nowhere, so if
//! any panic path survives optimisation the link fails (the `panic-never` technique). Built in
//! CI for thumbv7em-none-eabihf and thumbv6m-none-eabi; it is never run.
#![no_std]
#![no_main]

use core::hint::black_box;

use acc_core::{
    controller::Controller,
    guard::{SensorFrame, frame_of},
    model,
    quant::QActor,
};

#[path = "../kernel.rs"]
mod kernel;
#[path = "../vectors.rs"]
mod vectors;

use kernel::Kernel;

mod generated {
    #![allow(dead_code, clippy::all, missing_docs)]
    include!(concat!(env!("OUT_DIR"), "/generated.rs"));
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    unsafe extern "C" {
        // Deliberately undefined: referencing it makes any reachable panic a link error.
        fn acc_firmware_control_step_can_panic() -> !;
    }
    // SAFETY: never called when the control step is panic-free, which a successful link proves.
    #[cfg(not(feature = "find-panics"))]
    unsafe {
        acc_firmware_control_step_can_panic()
    }
    #[cfg(feature = "find-panics")]
    loop {}
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let mut ctl = Controller::with_kernel(&generated::POLICY, generated::ENVELOPE, Kernel::default());
    let mut decoded = QActor::<{ generated::H1 }, { generated::H2 }, { generated::IN }>::zeroed();
    loop {
        let frame: SensorFrame = black_box(SensorFrame::default());
        black_box(ctl.step(&frame));
        let readings: [f32; 3] = black_box([0.0; 3]);
        black_box(ctl.step(&frame_of(&readings)));
        let bytes: &[u8] = black_box(&[]);
        let shape_ok = model::read_header(bytes)
            .is_ok_and(|h| h.shape == QActor::<{ generated::H1 }, { generated::H2 }, { generated::IN }>::SHAPE);
        black_box(shape_ok && decoded.decode_into(bytes).is_ok());
        black_box(&decoded);
    }
}
