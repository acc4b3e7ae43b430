//! The three level profiles of an experiment: generated from a profile seed, or read from a
//! directory holding `profile_easy.csv`, `profile_medium.csv` and `profile_difficult.csv`.

use std::path::Path;

use acc_core::profile::{self, Level};

use crate::{Error, Result, files};

/// The three level profiles of one experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelProfiles {
    /// Indexed by [`Level::index`].
    pub levels: [Vec<f32>; 3],
    /// Where they came from, for reports: `seed N` or the directory.
    pub source: String,
    /// Whether they were generated (so their noise-free speeds are the formula's).
    pub generated: bool,
}

/// The held-out profile seeds (SPEC §12): no default run trains on them; every policy is also
/// evaluated on each of their test sequences.
pub const HELD_OUT_SEEDS: [u64; 5] = [1001, 1002, 1003, 1004, 1005];

pub use acc_core::profile::VALIDATION_SEEDS;

/// The development profile seeds: where settings of a configuration are compared before its
/// answer is measured on the held-out seeds (`cargo run --release -p acc-reproduce --example
/// development`; docs/results/deploy/README.md). Disjoint from the test seed 0, the training seeds
/// the protocols use (0–999), the held-out and the validation seeds; no run trains, validates or
/// is reported on them.
pub const DEVELOPMENT_SEEDS: std::ops::RangeInclusive<u64> = 3001..=3050;

/// The file name of a level's profile CSV (the paper's names).
pub fn file_name(level: Level) -> String {
    format!("profile_{}.csv", level.name())
}

impl LevelProfiles {
    /// The profiles of profile seed `seed` (docs/SEMANTICS.md §2).
    pub fn generate(seed: u64) -> Self {
        LevelProfiles {
            levels: Level::ALL.map(|l| profile::generate(l, seed).to_vec()),
            source: format!("seed {seed}"),
            generated: true,
        }
    }

    /// Reads the three CSVs of `dir`. Errors name the file and the line.
    pub fn load_dir(dir: &Path) -> Result<Self> {
        let mut levels: [Vec<f32>; 3] = Default::default();
        for level in Level::ALL {
            let path = dir.join(file_name(level));
            let text = files::read_text(&path)?;
            let lines = text.lines().count();
            let mut buf = vec![0.0f32; lines];
            let n =
                profile::parse_csv(&text, &mut buf).map_err(|error| Error::Profile { path: path.clone(), error })?;
            buf.truncate(n);
            levels[level.index()] = buf;
        }
        Ok(LevelProfiles { levels, source: dir.display().to_string(), generated: false })
    }

    /// Generated from `seed`, or read from `dir` when given.
    pub fn from_args(dir: Option<&Path>, seed: u64) -> Result<Self> {
        match dir {
            Some(d) => Self::load_dir(d),
            None => Ok(Self::generate(seed)),
        }
    }

    /// The profile of one level.
    pub fn level(&self, level: Level) -> &[f32] {
        &self.levels[level.index()]
    }

    /// The noise-free lead speeds of the test sequence, one per sample (generated profiles only:
    /// of profiles read from files they are unknown).
    pub fn noise_free_test_sequence(&self) -> Option<Vec<f32>> {
        let full = self.generated && self.levels.iter().all(|l| l.len() == profile::PROFILE_LEN);
        full.then(|| profile::noise_free_test_sequence().collect())
    }

    /// The test sequence: easy ‖ medium ‖ difficult.
    pub fn test_sequence(&self) -> Vec<f32> {
        self.levels.concat()
    }

    /// The lengths of the three segments of the test sequence.
    pub fn lengths(&self) -> [usize; 3] {
        [self.levels[0].len(), self.levels[1].len(), self.levels[2].len()]
    }

    /// Writes the three CSVs into `dir` (atomically each).
    pub fn write_dir(&self, dir: &Path) -> Result<()> {
        files::create_dir(dir)?;
        for level in Level::ALL {
            let mut text = String::new();
            profile::write_csv(&mut text, self.level(level)).expect("writing to a String cannot fail");
            files::write_atomic(&dir.join(file_name(level)), text.as_bytes())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_seed_sets_are_disjoint() {
        let training = 0..1000;
        for seed in DEVELOPMENT_SEEDS {
            assert!(!training.contains(&seed) && !HELD_OUT_SEEDS.contains(&seed) && !VALIDATION_SEEDS.contains(&seed));
        }
        for seed in HELD_OUT_SEEDS.iter().chain(&VALIDATION_SEEDS) {
            assert!(!training.contains(seed));
        }
        assert!(HELD_OUT_SEEDS.iter().all(|s| !VALIDATION_SEEDS.contains(s)));
    }

    #[test]
    fn dir_round_trip_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = LevelProfiles::generate(4);
        p.write_dir(dir.path()).unwrap();
        let back = LevelProfiles::load_dir(dir.path()).unwrap();
        assert_eq!(back.levels, p.levels);
        std::fs::write(dir.path().join("profile_medium.csv"), "speed\n1\nabc\n").unwrap();
        let msg = LevelProfiles::load_dir(dir.path()).unwrap_err().to_string();
        assert!(msg.contains("profile_medium.csv") && msg.contains("line 3"), "{msg}");
        std::fs::write(dir.path().join("profile_medium.csv"), b"speed\n\xff\n").unwrap();
        let msg = LevelProfiles::load_dir(dir.path()).unwrap_err().to_string();
        assert!(msg.contains("profile_medium.csv") && msg.contains("not UTF-8"), "{msg}");
        std::fs::remove_file(dir.path().join("profile_easy.csv")).unwrap();
        let msg = LevelProfiles::load_dir(dir.path()).unwrap_err().to_string();
        assert!(msg.contains("profile_easy.csv"), "{msg}");
    }
}
