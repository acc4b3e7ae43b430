//! Lead families beyond the paper's three profile levels: seeded generators of lead-speed
//! episodes, each with its noise-free speed (what an oracle that knows the lead labels against,
//! docs/SEMANTICS.md §7b, §14). A [`Family`] is a distribution over episodes: its parameters are
//! [`Span`]s, drawn uniformly per episode, so a training distribution and a held-out one are two
//! families whose spans do not overlap.
//!
//! - [`Family::Sine`]: `mean + amplitude·sin(ω t + φ)` (the paper's kind, with its mean,
//!   amplitude, frequency and phase drawn), plus Gaussian noise.
//! - [`Family::Drive`]: accelerate, cruise, brake and stop: segments, each a target speed reached
//!   at a drawn acceleration (or braking) rate, then held for a drawn number of steps; with
//!   `stop`'s probability the target is a standstill. Braking never exceeds `brake.hi` per step,
//!   so a family with `brake.hi` ≤ 2 m/s² keeps the safety envelope's contract (§8) in its
//!   noise-free speed. Stop-and-go is a drive family of low speeds and frequent stops.
//!
//! Everything is `f64` arithmetic through `libm` from a ChaCha8 stream: the same episode on every
//! machine. No allocation: an episode is written into the caller's slices.
//!
//! ```
//! use acc_core::{lead_family::{Family, Span}, random};
//!
//! let stop_and_go = Family::Drive {
//!     speed: Span::new(2.0, 10.0),
//!     accel: Span::new(0.5, 1.5),
//!     brake: Span::new(0.5, 2.0),
//!     hold: (5, 20),
//!     stop: 0.4,
//!     noise: Span::fixed(0.0),
//! };
//! let (mut clean, mut noisy) = ([0.0f32; 100], [0.0f32; 100]);
//! stop_and_go.episode(&mut random::stream(7, 0), &mut clean, &mut noisy);
//! assert!(clean.windows(2).all(|w| w[0] - w[1] <= 2.0 + 1e-4)); // within the contract
//! assert_eq!(clean, noisy); // no noise
//! ```

use rand_chacha::ChaCha8Rng;

use crate::random::{self, Gaussian};

/// A closed interval a parameter is drawn from, uniformly per episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// The lower end.
    pub lo: f64,
    /// The upper end (at least `lo`).
    pub hi: f64,
}

impl Span {
    /// `[lo, hi]`.
    ///
    /// # Panics
    ///
    /// When `lo > hi` or either is not finite (a programmer's error: families are constants).
    pub const fn new(lo: f64, hi: f64) -> Self {
        assert!(lo.is_finite() && hi.is_finite() && lo <= hi, "a span needs finite lo <= hi");
        Span { lo, hi }
    }

    /// The one value `x`.
    pub const fn fixed(x: f64) -> Self {
        Span::new(x, x)
    }

    /// A uniform draw from `rng` (one number drawn even when the span is a point, so the draws
    /// after it do not depend on the spans' widths).
    pub fn draw(self, rng: &mut ChaCha8Rng) -> f64 {
        self.lo + (self.hi - self.lo) * random::unit_f64(rng)
    }
}

/// A family of lead behaviours: a distribution over episodes (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Family {
    /// `mean + amplitude·sin(ω t + φ)` m/s with `φ` uniform in `[0, 2π)`, clamped at 0, plus
    /// per-step Gaussian noise of standard deviation `noise` (m/s).
    Sine {
        /// The mean speed, m/s.
        mean: Span,
        /// The amplitude, m/s.
        amplitude: Span,
        /// The angular frequency `ω`, rad per step.
        omega: Span,
        /// The noise's standard deviation, m/s.
        noise: Span,
    },
    /// Accelerate, cruise, brake, stop (module docs), from a start speed drawn from `speed`.
    Drive {
        /// A segment's target speed, m/s.
        speed: Span,
        /// The acceleration towards a higher target, m/s per step.
        accel: Span,
        /// The braking towards a lower target, m/s per step.
        brake: Span,
        /// The steps a target is held once reached, `(least, most)` inclusive.
        hold: (u32, u32),
        /// The probability that a segment's target is a standstill.
        stop: f64,
        /// The noise's standard deviation, m/s.
        noise: Span,
    },
}

impl Family {
    /// Fills `clean` with an episode's noise-free lead speeds (m/s, one per step) and `noisy`
    /// with the speeds the plant is given: `max(0, clean + σ·N(0, 1))`, `σ` drawn from the
    /// family's noise span. The parameters are drawn from `rng` first, then the noise.
    ///
    /// # Panics
    ///
    /// When the slices differ in length (a programmer's error).
    pub fn episode(&self, rng: &mut ChaCha8Rng, clean: &mut [f32], noisy: &mut [f32]) {
        assert_eq!(clean.len(), noisy.len(), "an episode's clean and noisy speeds have one length");
        let sigma = match *self {
            Family::Sine { mean, amplitude, omega, noise } => {
                let (m, a, w) = (mean.draw(rng), amplitude.draw(rng), omega.draw(rng));
                let phase = 2.0 * core::f64::consts::PI * random::unit_f64(rng);
                for (t, v) in clean.iter_mut().enumerate() {
                    *v = libm::fmax(0.0, m + a * libm::sin(w * t as f64 + phase)) as f32;
                }
                noise.draw(rng)
            }
            Family::Drive { speed, accel, brake, hold, stop, noise } => {
                let mut v = libm::fmax(0.0, speed.draw(rng));
                let mut t = 0;
                while t < clean.len() {
                    let target = if random::unit_f64(rng) < stop { 0.0 } else { libm::fmax(0.0, speed.draw(rng)) };
                    let rate = if target > v { accel.draw(rng) } else { brake.draw(rng) };
                    let held = hold.0 as usize + random::index(rng, (hold.1.saturating_sub(hold.0) + 1) as usize);
                    // Ramp to the target at `rate` per step, then hold it.
                    while t < clean.len() && v != target {
                        v = if target > v { libm::fmin(target, v + rate) } else { libm::fmax(target, v - rate) };
                        clean[t] = v as f32;
                        t += 1;
                    }
                    let end = clean.len().min(t + held);
                    clean[t..end].fill(v as f32);
                    t = end;
                }
                noise.draw(rng)
            }
        };
        let mut gauss = Gaussian::new(rng);
        for (n, &c) in noisy.iter_mut().zip(clean.iter()) {
            *n = libm::fmax(0.0, f64::from(c) + sigma * gauss.sample()) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SINES: Family = Family::Sine {
        mean: Span::new(8.0, 14.0),
        amplitude: Span::new(0.0, 4.0),
        omega: Span::new(0.01, 0.13),
        noise: Span::new(0.0, 1.0),
    };

    const DRIVE: Family = Family::Drive {
        speed: Span::new(0.0, 36.0),
        accel: Span::new(0.2, 1.5),
        brake: Span::new(0.5, 2.0),
        hold: (0, 50),
        stop: 0.2,
        noise: Span::new(0.0, 0.5),
    };

    fn episode(f: &Family, seed: u64) -> ([f32; 300], [f32; 300]) {
        let (mut clean, mut noisy) = ([0.0; 300], [0.0; 300]);
        f.episode(&mut random::stream(seed, 0), &mut clean, &mut noisy);
        (clean, noisy)
    }

    #[test]
    fn an_episode_is_its_seeds_and_its_speeds_are_speeds() {
        for f in [SINES, DRIVE] {
            assert_eq!(episode(&f, 3), episode(&f, 3));
            assert_ne!(episode(&f, 3).0, episode(&f, 4).0);
            for seed in 0..200 {
                let (clean, noisy) = episode(&f, seed);
                assert!(clean.iter().chain(&noisy).all(|v| v.is_finite() && *v >= 0.0), "{f:?} seed {seed}");
            }
        }
    }

    #[test]
    fn a_sine_episode_stays_within_its_spans() {
        for seed in 0..200 {
            let (clean, _) = episode(&SINES, seed);
            assert!(clean.iter().all(|&v| (4.0..=18.0).contains(&v)), "seed {seed}");
        }
        // A point span gives the paper's easy level's shape (10 + 1·sin(0.05 t)) up to its phase.
        let easy = Family::Sine {
            mean: Span::fixed(10.0),
            amplitude: Span::fixed(1.0),
            omega: Span::fixed(0.05),
            noise: Span::fixed(0.0),
        };
        let (clean, noisy) = episode(&easy, 1);
        assert_eq!(clean, noisy);
        let (lo, hi) = clean.iter().fold((f32::MAX, f32::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(lo >= 9.0 && hi <= 11.0 && hi - lo > 1.9, "{lo}..{hi}");
    }

    #[test]
    fn a_drive_episode_brakes_within_its_span_and_reaches_its_targets() {
        let (mut stops, mut fast) = (0, 0);
        for seed in 0..500 {
            let (clean, _) = episode(&DRIVE, seed);
            for w in clean.windows(2) {
                let (drop, rise) = (w[0] - w[1], w[1] - w[0]);
                assert!(drop <= 2.0 + 1e-5 && rise <= 1.5 + 1e-5, "seed {seed}: {} → {}", w[0], w[1]);
            }
            assert!(clean.iter().all(|&v| v <= 36.0));
            stops += usize::from(clean.contains(&0.0));
            fast += usize::from(clean.iter().any(|&v| v > 25.0));
        }
        // Both ends of the family are visited: standstills and highway speeds.
        assert!(stops > 100 && fast > 100, "{stops} episodes stop, {fast} exceed 25 m/s");
    }

    #[test]
    fn the_noise_is_drawn_after_the_shape() {
        // The same shape with and without noise: the parameters come from the stream first.
        let sine = |noise| Family::Sine {
            mean: Span::new(8.0, 14.0),
            amplitude: Span::new(0.0, 4.0),
            omega: Span::new(0.01, 0.13),
            noise: Span::fixed(noise),
        };
        let ((a, an), (b, bn)) = (episode(&sine(0.0), 9), episode(&sine(1.0), 9));
        assert_eq!(a, b);
        assert_eq!(a, an);
        assert_ne!(b, bn);
    }
}
