//! Every random draw of the project, from named ChaCha8 streams of a seed: the stream builder,
//! the uniform and index formulas, and the standard-normal sampler. Each formula is fixed bit
//! for bit (the same stream gives the same values on every platform), so a seed names one
//! training run, one set of profiles, one fault campaign, one bootstrap.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

/// The generator of stream `stream` of seed `seed`: ChaCha8 seeded with `seed_from_u64(seed)`,
/// on that stream. Every consumer names its stream, so adding one never shifts another.
pub fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// A uniform `f32` in `[0, 1)` from the top 24 bits of one 32-bit word (the trainer's weight
/// initialisation).
pub fn unit_f32<R: Rng>(rng: &mut R) -> f32 {
    (rng.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// A uniform `f32` in `[0, 1)` from the top 24 bits of one 64-bit word (the trainer's random
/// exploration actions). It differs from [`unit_f32`] only in the word it consumes; both are
/// kept so that existing seeds give the same runs.
pub fn unit_f32_of_u64<R: Rng>(rng: &mut R) -> f32 {
    (rng.next_u64() >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// A uniform `f64` in `[0, 1)` with 53 bits of resolution.
pub fn unit_f64<R: Rng>(rng: &mut R) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform `f64` in `(0, 1]` with 53 bits of resolution (Box–Muller's logarithm needs `> 0`).
fn unit_f64_open<R: Rng>(rng: &mut R) -> f64 {
    ((rng.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform index in `0..n` (Lemire's multiply-shift, without rejection: the bias is below
/// `n / 2^64`). Returns 0 for `n = 0`.
pub fn index<R: Rng>(rng: &mut R, n: usize) -> usize {
    ((rng.next_u64() as u128 * n as u128) >> 64) as usize
}

/// A standard-normal sampler that gives the same bits on every platform: Box–Muller in `f64`
/// with `libm`, fed by 53-bit uniforms in `(0, 1]`.
#[derive(Debug, Clone)]
pub struct Gaussian<R> {
    rng: R,
    spare: Option<f64>,
}

impl<R: Rng> Gaussian<R> {
    /// Wraps a generator.
    pub fn new(rng: R) -> Self {
        Gaussian { rng, spare: None }
    }

    /// Rebuilds a sampler from [`Gaussian::into_parts`].
    pub fn from_parts(rng: R, spare: Option<f64>) -> Self {
        Gaussian { rng, spare }
    }

    /// The generator and the cached second Box–Muller sample, for checkpoints.
    pub fn into_parts(self) -> (R, Option<f64>) {
        (self.rng, self.spare)
    }

    /// The underlying generator.
    pub fn rng(&mut self) -> &mut R {
        &mut self.rng
    }

    /// The next standard-normal sample.
    pub fn sample(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = unit_f64_open(&mut self.rng);
        let u2 = unit_f64_open(&mut self.rng);
        let r = libm::sqrt(-2.0 * libm::log(u1));
        let theta = 2.0 * core::f64::consts::PI * u2;
        self.spare = Some(r * libm::sin(theta));
        r * libm::cos(theta)
    }

    /// The next standard-normal sample, rounded to `f32` (the trainer's noise).
    pub fn sample_f32(&mut self) -> f32 {
        self.sample() as f32
    }
}
