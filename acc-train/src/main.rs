//! `acc-train`: train SAC policies for adaptive cruise control, export and import weights, and
//! measure training speed. The whole protocol is `acc-reproduce`.

use std::process::ExitCode;

fn main() -> ExitCode {
    acc_train::cli::main(std::env::args_os())
}

/// burn's CPU backend allocates a fresh buffer for every tensor it makes; mimalloc reuses them
/// without the page faults of glibc's large-block `mmap`s (≈ 6 % more steps/s at 256×256).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;
