//! The firmware image: the quantised controller in closed loop with the f32 plant over the
//! whole test sequence (or through the scene baked with `ACC_LEAD`: a scenario's lead, cuts and
//! reading errors), on the target. It prints its trace hash and exits (semihosting) with
//! success exactly when the hash equals the host's, computed at build time, and the deployed
//! kernel passed its self-test. The instruction-count build (`ACC_BENCH_STEPS`) checks neither
//! and always exits with failure.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};

mod kernel;
mod stack;
mod vectors;

use kernel::Kernel;

mod generated {
    #![allow(dead_code, clippy::all, missing_docs)]
    include!(concat!(env!("OUT_DIR"), "/generated.rs"));
}
use generated::{BENCH_STEPS, CUTS, ENVELOPE, ERRORS, EXPECTED_HASH, H1, H2, IN, LEAD, LENGTHS, POLICY};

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
        // It checks nothing, so it never exits with success.
        let mut ctl = acc_core::controller::Controller::with_kernel(&POLICY, ENVELOPE, Kernel::default());
        let mut acc = 0i32;
        for k in 0..BENCH_STEPS {
            let v = LEAD[k % LEAD.len()];
            let (a, _) = ctl.step(&acc_core::guard::frame_of(&core::hint::black_box([v, v, 17.5])));
            acc = acc.wrapping_add(a);
        }
        core::hint::black_box(acc);
        hprintln!("instruction-count build (ACC_BENCH_STEPS={}): no self-test, no hash check", BENCH_STEPS);
        debug::exit(debug::EXIT_FAILURE);
    }
    #[cfg(not(feature = "reference-kernel"))]
    let kernel_ok = selftest::run();
    #[cfg(feature = "reference-kernel")]
    let kernel_ok = true;
    match acc_core::closed_loop::closed_loop_with(
        Kernel::default(),
        &POLICY,
        ENVELOPE,
        acc_core::scene::Scene { lead: &LEAD, cuts: &CUTS, errors: &ERRORS },
        LENGTHS,
        |_, o| o,
        |_, _| {},
    ) {
        Ok(s) => {
            let ok = s.hash.0 == EXPECTED_HASH && kernel_ok;
            hprintln!(
                "acc-firmware {}-{}-{}-1 (envelope {}): {} steps, {} cut(s), {} reading errors, trace hash {:016x}, host {:016x}: {}; stack high-water {} bytes",
                IN,
                H1,
                H2,
                if ENVELOPE.is_some() { "on" } else { "off" },
                s.steps,
                CUTS.len(),
                ERRORS.len(),
                s.hash.0,
                EXPECTED_HASH,
                if s.hash.0 == EXPECTED_HASH { "MATCH" } else { "MISMATCH" },
                stack::high_water()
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

/// The deployed kernel against the reference on seeded random layers, extreme values included.
#[cfg(not(feature = "reference-kernel"))]
mod selftest {
    use acc_core::quant::{DenseKernel, Reference};
    use cortex_m_semihosting::hprintln;

    use acc_kernels::serves;

    use super::{Kernel, POLICY};

    /// Weights word-aligned, as a decoded model's are.
    #[repr(C, align(4))]
    struct Aligned<const I: usize, const O: usize>([[i8; I]; O]);

    /// xorshift32: a fixed sequence, no dependency.
    struct Rng(u32);
    impl Rng {
        fn next(&mut self) -> u32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 17;
            self.0 ^= self.0 << 5;
            self.0
        }
        /// A weight in [-127, 127], the extremes one time in four.
        fn weight(&mut self) -> i8 {
            match self.next() % 8 {
                0 => 127,
                1 => -127,
                _ => ((self.next() % 255) as i32 - 127) as i8,
            }
        }
        /// An activation over the whole `i16` range, the extremes one time in four.
        fn activation(&mut self) -> i16 {
            match self.next() % 8 {
                0 => i16::MAX,
                1 => i16::MIN,
                _ => self.next() as i16,
            }
        }
    }

    /// One random layer through both kernels: the number of differing outputs, and whether the
    /// deployed kernel ran it with its word kernel.
    fn layer<const I: usize, const O: usize>(rng: &mut Rng) -> (usize, bool) {
        let mut w = Aligned([[0i8; I]; O]);
        w.0.iter_mut().flatten().for_each(|v| *v = rng.weight());
        let mut x = [0i16; I];
        x.iter_mut().for_each(|v| *v = rng.activation());
        let (mut a, mut b) = ([0i32; O], [0i32; O]);
        Reference.accumulate(&w.0, &x, &mut a);
        Kernel::default().accumulate(&w.0, &x, &mut b);
        (a.iter().zip(&b).filter(|(p, q)| p != q).count(), serves(&w.0))
    }

    /// Rounds of the shape list.
    const ROUNDS: usize = 500;
    /// Shapes in the list (the word kernel serves every one).
    const WORD_SHAPES: usize = 6;

    /// Runs the comparison; prints and returns whether every output agreed, every shape took the
    /// word kernel (a shape it refused would compare the reference with itself), and the
    /// policy's hidden and output layers are served by it (its first layer runs acc-core's own
    /// loop).
    pub fn run() -> bool {
        let mut rng = Rng(0x2545_f491);
        let (mut word, mut outputs, mut differ) = (0usize, 0usize, 0usize);
        for _ in 0..ROUNDS {
            for ((d, served), o) in [
                (layer::<4, 1>(&mut rng), 1),
                (layer::<8, 3>(&mut rng), 3),
                (layer::<16, 16>(&mut rng), 16),
                (layer::<64, 5>(&mut rng), 5),
                (layer::<252, 2>(&mut rng), 2),
                (layer::<256, 2>(&mut rng), 2),
            ] {
                word += usize::from(served);
                outputs += o;
                differ += d;
            }
        }
        let (l2, l3) = (serves(&POLICY.l2.weight), serves(&POLICY.l3.weight));
        hprintln!(
            "{} kernel vs reference: {} random layers through its word kernel, {} outputs, {} differ; policy layers 2/3 on it: {}/{}",
            core::any::type_name::<Kernel>().rsplit("::").next().unwrap_or("deployed"),
            word,
            outputs,
            differ,
            l2,
            l3
        );
        differ == 0 && word == WORD_SHAPES * ROUNDS && l2 && l3
    }
}
