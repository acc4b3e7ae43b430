//! The lead families beyond the paper's profiles that training draws from and evaluation holds
//! out (docs/SEMANTICS.md §14): the broad training distribution, as the schedules' three levels,
//! and the held-out families, whose parameter ranges training never draws.
//!
//! Seeds: a training episode's seed comes from the run's `ENV` stream; validation draws from
//! [`VALIDATION_SEEDS`](crate::profiles::VALIDATION_SEEDS) and held-out evaluation from
//! [`HELD_OUT_SEEDS`](crate::profiles::HELD_OUT_SEEDS), each family on the stream of its index,
//! so no two of them share an episode.

use acc_core::{
    lead_family::{Family, Span},
    profile::Level,
    random,
};

/// A family with its name in reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NamedFamily {
    /// Its name (`sines`, `drive`, ...).
    pub name: &'static str,
    /// The family.
    pub family: Family,
}

/// The broad training distribution, indexed by [`Level::index`] (so the schedules order it):
/// `easy` sines with randomised mean (5–15 m/s), amplitude (≤ 4 m/s), frequency (0.02–0.1
/// rad/step) and noise (σ ≤ 1 m/s); `medium` drives over 0–36 m/s (accelerating at ≤ 1.5 m/s²,
/// braking at ≤ 2 m/s², the envelope's contract, holding a speed up to 40 s, a stop in one
/// segment of ten); `difficult` stop-and-go (0–10 m/s, a stop in two segments of five, short
/// holds, noise σ ≤ 1 m/s).
pub const BROAD: [NamedFamily; 3] = [
    NamedFamily {
        name: "sines",
        family: Family::Sine {
            mean: Span::new(5.0, 15.0),
            amplitude: Span::new(0.0, 4.0),
            omega: Span::new(0.02, 0.1),
            noise: Span::new(0.0, 1.0),
        },
    },
    NamedFamily {
        name: "drive",
        family: Family::Drive {
            speed: Span::new(0.0, 36.0),
            accel: Span::new(0.2, 1.5),
            brake: Span::new(0.3, 2.0),
            hold: (0, 40),
            stop: 0.1,
            noise: Span::new(0.0, 0.5),
        },
    },
    NamedFamily {
        name: "stop-and-go",
        family: Family::Drive {
            speed: Span::new(0.0, 10.0),
            accel: Span::new(0.5, 2.0),
            brake: Span::new(0.5, 2.0),
            hold: (0, 15),
            stop: 0.4,
            noise: Span::new(0.0, 1.0),
        },
    },
];

/// The held-out families: sines faster than any trained mean (15–30 m/s) at frequencies above
/// the trained band (0.1–0.15 rad/step); highway drives (20–36 m/s, gentler rates, holds of
/// 40–150 s, no stops); and stop-and-go with standstills held longer (up to 60 s) and harder
/// starts (2–3 m/s²).
pub const HELD_OUT: [NamedFamily; 3] = [
    NamedFamily {
        name: "fast-sines",
        family: Family::Sine {
            mean: Span::new(15.0, 30.0),
            amplitude: Span::new(0.0, 4.0),
            omega: Span::new(0.1, 0.15),
            noise: Span::new(0.0, 1.0),
        },
    },
    NamedFamily {
        name: "highway",
        family: Family::Drive {
            speed: Span::new(20.0, 36.0),
            accel: Span::new(0.05, 0.2),
            brake: Span::new(0.1, 0.3),
            hold: (40, 150),
            stop: 0.0,
            noise: Span::new(0.0, 0.5),
        },
    },
    NamedFamily {
        name: "long-stops",
        family: Family::Drive {
            speed: Span::new(3.0, 12.0),
            accel: Span::new(2.0, 3.0),
            brake: Span::new(1.0, 2.0),
            hold: (20, 60),
            stop: 0.5,
            noise: Span::new(0.0, 0.5),
        },
    },
];

/// The broad distribution's family for a level.
pub const fn broad(level: Level) -> &'static NamedFamily {
    &BROAD[level.index()]
}

/// One episode of `family` for `seed` on the family's stream `stream`: its noise-free speeds and
/// the speeds the plant is given, `len` each.
pub fn episode(family: &Family, seed: u64, stream: u64, len: usize) -> (Vec<f32>, Vec<f32>) {
    let (mut clean, mut noisy) = (vec![0.0; len], vec![0.0; len]);
    family.episode(&mut random::stream(seed, stream), &mut clean, &mut noisy);
    (clean, noisy)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether two spans share more than a point.
    fn overlap(a: Span, b: Span) -> bool {
        a.lo < b.hi && b.lo < a.hi
    }

    #[test]
    fn the_held_out_families_draw_what_training_never_does() {
        // Each held-out family shares no range of a parameter with any training family of its
        // kind: the sines neither their means nor their frequencies, the drives not their rates
        // of acceleration.
        for held in HELD_OUT {
            for trained in BROAD {
                let disjoint = match (held.family, trained.family) {
                    (Family::Sine { mean: a, omega: w, .. }, Family::Sine { mean: b, omega: v, .. }) => {
                        !overlap(a, b) && !overlap(w, v)
                    }
                    (Family::Drive { accel: a, .. }, Family::Drive { accel: b, .. }) => !overlap(a, b),
                    _ => true,
                };
                assert!(disjoint, "{} shares its ranges with {}", held.name, trained.name);
            }
        }
    }

    #[test]
    fn the_training_drives_keep_the_envelopes_contract_without_noise() {
        for f in [BROAD[1], BROAD[2], HELD_OUT[1], HELD_OUT[2]] {
            for seed in 0..50 {
                let (clean, _) = episode(&f.family, seed, 0, 600);
                assert!(clean.windows(2).all(|w| w[0] - w[1] <= 2.0 + 1e-4), "{} seed {seed}", f.name);
            }
        }
    }
}
