//! The minimal deployable image: the controller (sensor guard, quantised policy on the target's
//! kernel, saturation, safety envelope as built) and the model in flash, and nothing else: no
//! test data, no metrics, no formatting. It reads a sensor frame from RAM (where a driver would
//! put it), steps, and writes the command back, forever. `measure.sh` takes its flash and
//! static RAM from this build.
//!
//! It keeps the controller's parts (envelope, guard, input window) as locals of their own, as
//! the C library keeps them in its caller's storage, rather than in one
//! [`Controller`](acc_core::controller::Controller), and steps them with
//! [`controller::step_with_layout`], the baked policy's input layout given as the constant it is
//! and the policy reached through a reference the compiler does not see through
//! ([`core::hint::black_box`]). The layout folds, so the code of the layouts the policy does not
//! have is left out; the policy's address does not, so its arrays are reached from one base
//! register instead of constant addresses rebuilt at every use (which costs more instructions
//! per step than it saves flash). With the `one-controller` feature it holds one `Controller`
//! instead, for MEASUREMENTS.md to say what that costs.
//!
//! With the `measure` feature it instead runs `ACC_BENCH_STEPS` steps (at least one) on integer
//! frames from the test sequence (its lead speeds in mm/s as both speeds, a 17.5 m gap: the
//! harness image's bench frames, without their f32 decode), then reports through semihosting the painted
//! stack's high-water mark (digits written by hand, so no `core::fmt`) and exits: the
//! instruction count of a step comes from QEMU's log of two such builds, and the stack of the
//! deployed loop from this one.
#![no_std]
#![no_main]

#[cfg_attr(feature = "one-controller", allow(unused_imports))]
use acc_core::{
    controller,
    envelope::Watch,
    guard::{Guard, GuardReport, SensorFrame},
    observation::Window,
};

#[path = "../kernel.rs"]
mod kernel;
#[cfg(feature = "measure")]
#[path = "../stack.rs"]
mod stack;
#[path = "../vectors.rs"]
mod vectors;

mod generated {
    #![allow(dead_code, clippy::all, missing_docs)]
    include!(concat!(env!("OUT_DIR"), "/generated.rs"));
}

/// Where a sensor driver would leave the latest readings (mm/s, mm/s, mm and their validity).
static mut SENSORS: SensorFrame = SensorFrame { v: 0, v_lead: 0, d: 0, valid: [false; 3] };
/// Where an actuator driver would pick up the command (mm/s²).
static mut COMMAND: i32 = 0;
/// What the guard and the envelope did in the last step (for diagnostics).
static mut VERDICT: GuardReport =
    GuardReport { held: 0, saturated: 0, implausible: 0, safe_action: false, envelope: false };

/// Publishes one step's output (two stores: a `(i32, GuardReport)` tuple would carry padding,
/// which a volatile write copies with `memcpy`).
fn publish((a, report): (i32, GuardReport)) {
    // SAFETY: single-threaded, no interrupt handler touches these; raw pointers, no
    // references to the `static mut`s are formed.
    unsafe {
        core::ptr::write_volatile(&raw mut COMMAND, a);
        core::ptr::write_volatile(&raw mut VERDICT, report);
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // Unreachable: panic_never proves the step panic-free.
    loop {
        cortex_m::asm::wfi();
    }
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let kernel = kernel::Kernel::default();
    #[cfg(not(feature = "one-controller"))]
    let mut watch = generated::ENVELOPE.map(Watch::new);
    #[cfg(not(feature = "one-controller"))]
    let mut guard = Guard::new();
    #[cfg(not(feature = "one-controller"))]
    let mut window = Window::new(generated::POLICY.observation);
    // A closure over references: the parts stay apart (a `move` closure would gather them). The
    // policy's layout is a constant; its address the compiler is not let see (see the module
    // docs).
    #[cfg(not(feature = "one-controller"))]
    let mut step = |f: &SensorFrame| {
        let policy = core::hint::black_box(&generated::POLICY);
        let layout = generated::POLICY.observation;
        controller::step_with_layout(layout, &kernel, policy, watch.as_mut(), &mut guard, &mut window, f)
    };
    #[cfg(feature = "one-controller")]
    let mut ctl = controller::Controller::with_kernel(&generated::POLICY, generated::ENVELOPE, kernel);
    #[cfg(feature = "one-controller")]
    let mut step = |f: &SensorFrame| ctl.step(f);
    #[cfg(feature = "measure")]
    measure::run(&mut step);
    #[allow(unreachable_code, reason = "the measurement build exits in measure::run")]
    loop {
        // SAFETY: as in `publish`.
        let f = unsafe { core::ptr::read_volatile(&raw const SENSORS) };
        publish(step(&f));
    }
}

#[cfg(feature = "measure")]
mod measure {
    use acc_core::guard::{GuardReport, SensorFrame};
    use cortex_m_semihosting::{debug, hio};

    use super::{generated, publish};

    /// Runs the steps, writes `stack N` and exits.
    pub fn run(step: &mut impl FnMut(&SensorFrame) -> (i32, GuardReport)) -> ! {
        #[allow(clippy::unnecessary_min_or_max, reason = "BENCH_STEPS is a build-time constant")]
        for k in 0..generated::BENCH_STEPS.max(1) {
            let v = generated::LEAD_MM[k % generated::LEAD_MM.len()];
            let f = core::hint::black_box(SensorFrame { v, v_lead: v, d: 17_500, valid: [true; 3] });
            publish(step(&f));
        }
        let mut line = *b"stack 0000000000\n";
        let mut n = crate::stack::high_water();
        for d in line[6..16].iter_mut().rev() {
            *d = b'0' + (n % 10) as u8;
            n /= 10;
        }
        if let Ok(mut out) = hio::hstdout() {
            let _ = out.write_all(&line);
        }
        debug::exit(debug::EXIT_SUCCESS);
        loop {
            cortex_m::asm::wfi();
        }
    }
}
