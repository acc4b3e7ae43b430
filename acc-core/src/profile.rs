//! Lead-vehicle speed profiles (docs/SEMANTICS.md §2) and how episodes are cut from them (§3).
//!
//! | level | formula |
//! |---|---|
//! | easy | `10 + 0.2·sin(0.01·t) + N(0, 0.1²)` |
//! | medium | `10 + 1.0·sin(0.05·t) + N(0, 0.5²)` |
//! | difficult | `10 + 3.0·sin(0.10·t) + N(0, 1.0²)` |
//!
//! The noise comes from ChaCha8 (`rand_chacha`, whose output is fixed by the algorithm) seeded
//! with the *profile seed*, one stream per level, and a Box–Muller sampler evaluated in `f64`
//! with `libm`. Each sample is computed in `f64`, rounded once to `f32` and floored at 0 (a speed
//! is never negative; at the default noise levels the floor has never been observed to act).
//! So one profile seed gives the same bits on every machine and every run.

use core::fmt;

use rand_chacha::ChaCha8Rng;

use crate::{
    CsvErrorKind, Error,
    random::{self, Gaussian},
};

/// The profile seeds a training run validates its snapshots on (docs/SEMANTICS.md §7a), and the
/// deploy gates check a policy on: disjoint from the test seed 0, the held-out seeds 1001–1005
/// and the training seeds the protocols use (0–999).
pub const VALIDATION_SEEDS: [u64; 3] = [2001, 2002, 2003];

/// Samples per level profile.
pub const PROFILE_LEN: usize = 1200;
/// Samples per training episode (one chunk of a profile).
pub const CHUNK: usize = 100;
/// Samples of the generated test sequence: easy ‖ medium ‖ difficult.
pub const TEST_LEN: usize = 3 * PROFILE_LEN;

/// A difficulty level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// `10 + 0.2·sin(0.01·t) + N(0, 0.1²)`
    Easy,
    /// `10 + 1.0·sin(0.05·t) + N(0, 0.5²)`
    Medium,
    /// `10 + 3.0·sin(0.10·t) + N(0, 1.0²)`
    Difficult,
}

impl Level {
    /// The three levels, easy to difficult (the order of the test sequence).
    pub const ALL: [Level; 3] = [Level::Easy, Level::Medium, Level::Difficult];

    /// `(amplitude, angular frequency per step, noise standard deviation)`.
    pub const fn parameters(self) -> (f64, f64, f64) {
        match self {
            Level::Easy => (0.2, 0.01, 0.1),
            Level::Medium => (1.0, 0.05, 0.5),
            Level::Difficult => (3.0, 0.10, 1.0),
        }
    }

    /// The lower-case name used in files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Level::Easy => "easy",
            Level::Medium => "medium",
            Level::Difficult => "difficult",
        }
    }

    /// Parses a lower-case level name.
    pub fn from_name(s: &str) -> Option<Level> {
        Level::ALL.into_iter().find(|l| l.name() == s)
    }

    /// The index of this level in [`Level::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The generator behind level `level` of profile seed `seed`: ChaCha8 seeded from `seed`, on
/// the stream numbered by the level.
pub fn level_rng(level: Level, seed: u64) -> ChaCha8Rng {
    random::stream(seed, level.index() as u64)
}

/// The noise-free lead speed of `level` at step `t` of its profile, `10 + A sin(ω t)` (m/s): what
/// every profile seed adds its noise to, and what the oracle reference knows.
pub fn noise_free(level: Level, t: usize) -> f64 {
    let (amp, omega, _) = level.parameters();
    10.0 + amp * libm::sin(omega * t as f64)
}

/// Fills `out` with the profile of `level` for profile seed `seed`, `out[t]` for `t = 0..out.len()`.
pub fn generate_into(level: Level, seed: u64, out: &mut [f32]) {
    let (_, _, sigma) = level.parameters();
    let mut noise = Gaussian::new(level_rng(level, seed));
    for (t, v) in out.iter_mut().enumerate() {
        let x = noise_free(level, t) + sigma * noise.sample();
        *v = libm::fmax(0.0, x) as f32;
    }
}

/// The noise-free speeds of the test sequence (easy ‖ medium ‖ difficult), one per sample.
pub fn noise_free_test_sequence() -> impl Iterator<Item = f32> {
    Level::ALL.into_iter().flat_map(|l| (0..PROFILE_LEN).map(move |t| noise_free(l, t) as f32))
}

/// The `PROFILE_LEN`-sample profile of `level` for profile seed `seed`.
pub fn generate(level: Level, seed: u64) -> [f32; PROFILE_LEN] {
    let mut out = [0.0; PROFILE_LEN];
    generate_into(level, seed, &mut out);
    out
}

/// The number of training chunks in a profile of `len` samples (a shorter last chunk counts).
pub const fn chunk_count(len: usize) -> usize {
    len.div_ceil(CHUNK)
}

/// Chunk `i` of `profile`: samples `[i·CHUNK, min((i+1)·CHUNK, len))`, or `None` past the end.
pub fn chunk(profile: &[f32], i: usize) -> Option<&[f32]> {
    profile.chunks(CHUNK).nth(i)
}

/// The generated test sequence: the three level profiles of one seed, easy ‖ medium ‖ difficult.
#[derive(Debug, Clone)]
pub struct TestSequence {
    samples: [f32; TEST_LEN],
}

impl TestSequence {
    /// The test sequence of profile seed `seed`.
    pub fn generate(seed: u64) -> Self {
        let mut samples = [0.0; TEST_LEN];
        for (level, out) in Level::ALL.into_iter().zip(samples.chunks_exact_mut(PROFILE_LEN)) {
            generate_into(level, seed, out);
        }
        TestSequence { samples }
    }

    /// All 3600 samples.
    pub fn as_slice(&self) -> &[f32] {
        &self.samples
    }

    /// The profile of one level within the sequence.
    pub fn level(&self, level: Level) -> &[f32] {
        let start = level.index() * PROFILE_LEN;
        self.samples.get(start..start + PROFILE_LEN).unwrap_or(&[])
    }
}

/// The header line of a profile CSV.
pub const CSV_HEADER: &str = "speed";

/// Parses a profile CSV (the single header `speed`, then one speed per line) into `out`,
/// returning the number of samples. Blank lines and a trailing `\r` are ignored.
///
/// Errors name the 1-based line: a missing header, a value that is not a number, non-finite or
/// negative, more samples than `out` holds, or fewer than one chunk.
pub fn parse_csv(text: &str, out: &mut [f32]) -> Result<usize, Error> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let csv = |line, kind| Error::Csv { line, kind };
    match lines.next() {
        Some((_, CSV_HEADER)) => {}
        _ => return Err(csv(1, CsvErrorKind::MissingHeader)),
    }
    let mut n = 0;
    let mut last_line = 1;
    for (line, field) in lines {
        last_line = line;
        if field.is_empty() {
            continue;
        }
        let value: f32 = field.parse().map_err(|_| csv(line, CsvErrorKind::NotANumber))?;
        if !value.is_finite() {
            return Err(csv(line, CsvErrorKind::NonFinite));
        }
        if value < 0.0 {
            return Err(csv(line, CsvErrorKind::Negative));
        }
        let capacity = out.len();
        let slot = out.get_mut(n).ok_or(csv(line, CsvErrorKind::TooLong { capacity }))?;
        *slot = value;
        n += 1;
    }
    if n < CHUNK {
        return Err(csv(last_line, CsvErrorKind::TooShort { found: n, needed: CHUNK }));
    }
    Ok(n)
}

/// Writes `profile` as a profile CSV. `f32`'s `Display` is the shortest text that parses back to
/// the same bits, so [`parse_csv`] reads exactly what was written.
pub fn write_csv<W: fmt::Write>(w: &mut W, profile: &[f32]) -> fmt::Result {
    writeln!(w, "{CSV_HEADER}")?;
    for v in profile {
        writeln!(w, "{v}")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(x: &[f32]) -> (f64, f64) {
        let n = x.len() as f64;
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = x.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
        (mean, var.sqrt())
    }

    #[test]
    fn same_seed_same_bits_other_seed_other_bits() {
        for level in Level::ALL {
            let a = generate(level, 7);
            let b = generate(level, 7);
            assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
            let c = generate(level, 8);
            assert!(a.iter().zip(&c).any(|(x, y)| x != y));
        }
        // the levels use different streams
        assert_ne!(generate(Level::Easy, 0)[0] - 10.0, generate(Level::Medium, 0)[0] - 10.0);
    }

    #[test]
    fn level_statistics_within_bounds() {
        // The deterministic part: mean of 10 + A·sin over 1200 samples, plus noise of s.d. σ.
        // Bounds: the sample mean is within 4 standard errors of the expected mean, the
        // residual s.d. (sample minus the sine) within 10 % of σ.
        for seed in 0..5 {
            for level in Level::ALL {
                let p = generate(level, seed);
                let (amp, omega, sigma) = level.parameters();
                let sine: [f32; PROFILE_LEN] =
                    core::array::from_fn(|t| (10.0 + amp * libm::sin(omega * t as f64)) as f32);
                let (expected_mean, _) = stats(&sine);
                let (mean, _) = stats(&p);
                let se = sigma / (PROFILE_LEN as f64).sqrt();
                assert!((mean - expected_mean).abs() < 4.0 * se, "{level} seed {seed}: mean {mean} vs {expected_mean}");
                let residual: [f32; PROFILE_LEN] = core::array::from_fn(|t| p[t] - sine[t]);
                let (rmean, rsd) = stats(&residual);
                assert!(rmean.abs() < 4.0 * se, "{level}: residual mean {rmean}");
                assert!((rsd / sigma - 1.0).abs() < 0.1, "{level} seed {seed}: residual sd {rsd} vs {sigma}");
            }
        }
    }

    #[test]
    fn gaussian_moments() {
        let mut g = Gaussian::new(level_rng(Level::Easy, 123));
        let n = 200_000;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = g.sample();
            s1 += z;
            s2 += z * z;
            s4 += z * z * z * z;
        }
        let n = n as f64;
        assert!((s1 / n).abs() < 0.01);
        assert!((s2 / n - 1.0).abs() < 0.01);
        assert!((s4 / n - 3.0).abs() < 0.06);
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let p = generate(Level::Difficult, 3);
        let mut text = String::new();
        write_csv(&mut text, &p).unwrap();
        assert!(text.starts_with("speed\n"));
        let mut back = [0.0f32; PROFILE_LEN];
        assert_eq!(parse_csv(&text, &mut back), Ok(PROFILE_LEN));
        assert!(p.iter().zip(&back).all(|(a, b)| a.to_bits() == b.to_bits()));
        // CRLF, a byte-order mark and blank lines are tolerated
        let crlf = format!("\u{feff}{}", text.replace('\n', "\r\n\r\n"));
        assert_eq!(parse_csv(&crlf, &mut back), Ok(PROFILE_LEN));
    }

    #[test]
    fn csv_errors_name_the_line() {
        let mut buf = [0.0f32; 200];
        let body: String = (0..150).map(|i| format!("{}\n", 10.0 + i as f32 * 0.01)).collect();
        let err = |text: &str, buf: &mut [f32]| parse_csv(text, buf).unwrap_err();
        assert_eq!(err(&body, &mut buf), Error::Csv { line: 1, kind: CsvErrorKind::MissingHeader });
        assert_eq!(err("", &mut buf), Error::Csv { line: 1, kind: CsvErrorKind::MissingHeader });
        assert_eq!(err(&format!("time\n{body}"), &mut buf), Error::Csv { line: 1, kind: CsvErrorKind::MissingHeader });
        let mut bad = format!("speed\n{body}");
        bad = bad.replacen("10.03", "ten", 1);
        assert_eq!(err(&bad, &mut buf), Error::Csv { line: 5, kind: CsvErrorKind::NotANumber });
        let nan = format!("speed\n10\nNaN\n{body}");
        assert_eq!(err(&nan, &mut buf), Error::Csv { line: 3, kind: CsvErrorKind::NonFinite });
        let inf = format!("speed\n10\n11\ninf\n{body}");
        assert_eq!(err(&inf, &mut buf), Error::Csv { line: 4, kind: CsvErrorKind::NonFinite });
        let neg = format!("speed\n{body}-0.5\n");
        assert_eq!(err(&neg, &mut buf), Error::Csv { line: 152, kind: CsvErrorKind::Negative });
        let short = "speed\n1\n2\n3\n";
        assert_eq!(
            err(short, &mut buf),
            Error::Csv { line: 4, kind: CsvErrorKind::TooShort { found: 3, needed: CHUNK } }
        );
        let mut tiny = [0.0f32; 120];
        assert_eq!(
            err(&format!("speed\n{body}"), &mut tiny),
            Error::Csv { line: 122, kind: CsvErrorKind::TooLong { capacity: 120 } }
        );
        let two_cols = format!("speed\n10,11\n{body}");
        assert_eq!(err(&two_cols, &mut buf), Error::Csv { line: 2, kind: CsvErrorKind::NotANumber });
    }

    #[test]
    fn chunks_cover_the_profile() {
        assert_eq!(chunk_count(1200), 12);
        assert_eq!(chunk_count(1250), 13);
        assert_eq!(chunk_count(100), 1);
        let p: [f32; 250] = core::array::from_fn(|i| i as f32);
        assert_eq!(chunk(&p, 0).unwrap().len(), 100);
        assert_eq!(chunk(&p, 2).unwrap(), &p[200..]);
        assert_eq!(chunk(&p, 3), None);
    }

    #[test]
    fn test_sequence_is_easy_medium_difficult() {
        let t = TestSequence::generate(5);
        assert_eq!(t.as_slice().len(), TEST_LEN);
        for level in Level::ALL {
            assert_eq!(t.level(level), &generate(level, 5)[..]);
        }
    }
}
