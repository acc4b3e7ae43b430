//! Noise on what the radar reads (docs/SEMANTICS.md §13): the lead's speed and the gap each get
//! an independent Gaussian error per step; the plant moves with the true values.

use rand_chacha::ChaCha8Rng;

use crate::{
    dynamics::Observation,
    random::{self, Gaussian},
};

/// The errors of one step's reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadingError {
    /// Added to the lead's speed (m/s).
    pub lead_speed: f32,
    /// Added to the gap (m).
    pub gap: f32,
}

impl ReadingError {
    /// The reading of the true observation `obs` (`[v, v_lead, d]`): the errors added, the
    /// lead-speed reading clipped at 0 (a radar's absolute speed is the ego's plus its range
    /// rate, reported `≥ 0`). The ego's own speed is read without error.
    pub fn apply(self, obs: Observation) -> Observation {
        let [v, v_lead, d] = obs;
        [v, libm::fmaxf(0.0, v_lead + self.lead_speed), d + self.gap]
    }
}

/// A radar's reading noise: a seed and the two standard deviations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadingNoise {
    /// Seed of the noise stream.
    pub seed: u64,
    /// Standard deviation of the lead-speed reading (m/s).
    pub lead_speed_sd: f32,
    /// Standard deviation of the gap reading (m).
    pub gap_sd: f32,
}

impl ReadingNoise {
    /// The scenario suite's radar: 0.3 m/s on the lead speed, 0.2 m on the gap.
    pub const fn radar(seed: u64) -> Self {
        ReadingNoise { seed, lead_speed_sd: 0.3, gap_sd: 0.2 }
    }

    /// The per-step sampler of this noise.
    pub fn sampler(&self) -> NoiseSampler {
        NoiseSampler { noise: *self, gaussian: Gaussian::new(random::stream(self.seed, NOISE_STREAM)) }
    }
}

/// The stream of a scenario seed that reading noise draws from (generators draw from stream 0).
const NOISE_STREAM: u64 = 1;

/// Draws a [`ReadingNoise`]'s errors, two per step (lead speed, then gap).
#[derive(Debug, Clone)]
pub struct NoiseSampler {
    noise: ReadingNoise,
    gaussian: Gaussian<ChaCha8Rng>,
}

impl NoiseSampler {
    /// The next step's errors.
    pub fn next_error(&mut self) -> ReadingError {
        let lead_speed = self.noise.lead_speed_sd * self.gaussian.sample_f32();
        let gap = self.noise.gap_sd * self.gaussian.sample_f32();
        ReadingError { lead_speed, gap }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lead_speed_reading_is_clipped_at_zero_and_the_ego_speed_is_exact() {
        let e = ReadingError { lead_speed: -0.5, gap: 0.25 };
        assert_eq!(e.apply([3.0, 0.2, 10.0]), [3.0, 0.0, 10.25]);
    }

    #[test]
    fn a_seed_names_one_error_sequence() {
        let draw = |seed| {
            let mut s = ReadingNoise::radar(seed).sampler();
            (0..50).map(|_| s.next_error()).collect::<Vec<_>>()
        };
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(8));
    }

    #[test]
    fn the_radar_reads_the_lead_speed_at_its_deviation_and_leaves_the_ego_speed_alone() {
        let mut a = ReadingNoise::radar(3).sampler();
        let mut b = ReadingNoise::radar(3).sampler();
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..10_000 {
            let r = a.next_error().apply([10.0, 10.0, 20.0]);
            assert_eq!(r, b.next_error().apply([10.0, 10.0, 20.0]));
            assert_eq!(r[0], 10.0);
            let e = (r[1] - 10.0) as f64;
            (sum, sum2) = (sum + e, sum2 + e * e);
        }
        let sd = (sum2 / 1e4 - (sum / 1e4).powi(2)).sqrt();
        assert!((sd - 0.3).abs() < 0.01, "{sd}");
        // A standing lead reads no negative speed.
        assert!((0..100).all(|_| a.next_error().apply([0.0, 0.0, 5.0])[1] >= 0.0));
    }
}
