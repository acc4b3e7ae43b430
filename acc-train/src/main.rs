//! `acc-train`: train SAC policies for adaptive cruise control, export and import weights, and
//! measure training speed. The whole protocol is `acc-reproduce`.

use std::process::ExitCode;

use acc_train::cli::{self, Cli};
use burn::tensor::Device;

fn main() -> ExitCode {
    // The training device, chosen once: burn's pure-Rust CPU backend with autodiff.
    let device = Device::flex().autodiff();
    acc_host::cli::main(|c: Cli| cli::run(c, &device).map(|()| 0))
}

/// burn's CPU backend allocates a fresh buffer for every tensor it makes; mimalloc reuses them
/// without the page faults of glibc's large-block `mmap`s (≈ 6 % more steps/s at 256×256).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
