//! The firmware image: the quantised controller in closed loop with the f32 plant over the
//! whole test sequence, on the target. It prints its trace hash and exits (semihosting) with
//! success exactly when the hash equals the host's, computed at build time.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};

mod generated {
    #![allow(clippy::all, missing_docs)]
    include!(concat!(env!("OUT_DIR"), "/generated.rs"));
}
use generated::{BENCH_STEPS, ENVELOPE, EXPECTED_HASH, H1, H2, LEAD, POLICY};

/// The deepest stack use so far, in bytes: cortex-m-rt paints the stack with 0xCCCCCCCC at boot
/// (`paint-stack`); the lowest overwritten word marks the high-water mark.
fn stack_high_water() -> usize {
    unsafe extern "C" {
        static _stack_start: u32;
        static _stack_end: u32;
    }
    let top = &raw const _stack_start as usize;
    let mut p = &raw const _stack_end as usize;
    while p < top {
        // SAFETY: `p` walks the stack region between the linker's `_stack_end` and
        // `_stack_start`, word-aligned (both are 4-byte aligned), which is mapped RAM.
        if unsafe { core::ptr::read_volatile(p as *const u32) } != 0xCCCC_CCCC {
            break;
        }
        p += 4;
    }
    top - p
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    hprintln!("panic");
    debug::exit(debug::EXIT_FAILURE);
    halt()
}

/// Where the image ends if the semihosting exit returns (it does not under QEMU).
fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

#[entry]
#[allow(
    clippy::absurd_extreme_comparisons,
    clippy::reversed_empty_ranges,
    reason = "BENCH_STEPS is a build-time constant, 0 in the normal image"
)]
fn main() -> ! {
    if BENCH_STEPS > 0 {
        // The instruction-count build: only the control step (guard + quantised forward), on
        // the first observations of the test sequence, so QEMU's instruction log measures it.
        let mut ctl = acc_core::controller::Controller::new(&POLICY, ENVELOPE);
        let mut acc = 0i32;
        for k in 0..BENCH_STEPS {
            let v = LEAD[k % LEAD.len()];
            let (a, _) = ctl.step(&acc_core::guard::frame_of(&core::hint::black_box([v, v, 17.5])));
            acc = acc.wrapping_add(a);
        }
        core::hint::black_box(acc);
        debug::exit(debug::EXIT_SUCCESS);
    }
    match acc_core::closed_loop::closed_loop(&POLICY, ENVELOPE, &LEAD, [1200; 3], |_, o| o, |_, _| {}) {
        Ok(s) => {
            let ok = s.hash.0 == EXPECTED_HASH;
            hprintln!(
                "acc-firmware 3-{}-{}-1 (envelope {}): {} steps, trace hash {:016x}, host {:016x}: {}; stack high-water {} bytes",
                H1,
                H2,
                if ENVELOPE.is_some() { "on" } else { "off" },
                s.steps,
                s.hash.0,
                EXPECTED_HASH,
                if ok { "MATCH" } else { "MISMATCH" },
                stack_high_water()
            );
            debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
        }
        Err(_) => {
            hprintln!("closed loop failed");
            debug::exit(debug::EXIT_FAILURE);
        }
    }
    halt()
}
