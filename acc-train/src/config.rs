//! The resolved configuration of a training run: what `config.toml` in a run directory holds.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{Error, Result, sac::SacConfig, schedule::Schedule};

/// Everything that determines a training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// :param schedule: `curriculum`, `anti`, `baseline`, `mixed` or a phase list
    /// (`easy:0.2,medium:0.3,difficult:0.5`).
    pub schedule: String,
    /// :param seed: seed of the run's generators (weights, exploration, minibatches, chunks).
    pub seed: u64,
    /// :param profile_seed: seed of the generated lead profiles (ignored with a profile directory).
    pub profile_seed: u64,
    /// :param steps: environment steps of the run.
    pub steps: u64,
    /// :param checkpoint_every: steps between checkpoints (taken at the next episode boundary).
    pub checkpoint_every: u64,
    /// :param profiles_dir: directory of profile CSVs used instead of generated profiles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profiles_dir: Option<String>,
    /// The SAC hyperparameters.
    pub sac: SacConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            schedule: "curriculum".into(),
            seed: 0,
            profile_seed: 0,
            steps: 100_000,
            checkpoint_every: 10_000,
            profiles_dir: None,
            sac: SacConfig::new(),
        }
    }
}

impl TrainConfig {
    /// Reads a TOML file; missing keys keep their defaults.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::ConfigFile { path: path.into(), message: e.to_string() })?;
        Self::from_toml(&text).map_err(|message| Error::ConfigFile { path: path.into(), message })
    }

    /// Parses TOML text over the defaults.
    pub fn from_toml(text: &str) -> std::result::Result<Self, String> {
        // Merge the file over the defaults so a partial file is enough.
        let mut base = toml::Value::try_from(TrainConfig::default()).map_err(|e| e.to_string())?;
        let over: toml::Value = toml::from_str(text).map_err(|e| e.to_string())?;
        merge(&mut base, over);
        base.try_into().map_err(|e: toml::de::Error| e.to_string())
    }

    /// The TOML text of this configuration.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a TrainConfig always serialises")
    }

    /// The parsed schedule.
    pub fn schedule(&self) -> Result<Schedule> {
        self.schedule.parse()
    }

    /// Checks every setting.
    pub fn validate(&self) -> Result<()> {
        self.schedule()?;
        if self.steps == 0 {
            return Err(Error::BadConfig("steps must be at least 1".into()));
        }
        if self.checkpoint_every == 0 {
            return Err(Error::BadConfig("checkpoint_every must be at least 1".into()));
        }
        self.sac.validate()
    }
}

fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_round_trip_and_partial_files() {
        let c = TrainConfig::default();
        assert_eq!(TrainConfig::from_toml(&c.to_toml()).unwrap(), c);
        let partial = TrainConfig::from_toml("seed = 3\n[sac]\nbatch_size = 64\n").unwrap();
        assert_eq!((partial.seed, partial.sac.batch_size, partial.sac.learning_rate), (3, 64, 3e-4));
        assert!(TrainConfig::from_toml("sedd = 3").unwrap_err().contains("sedd"));
        assert!(TrainConfig::from_toml("seed = \"x\"").is_err());
    }

    proptest::proptest! {
        #[test]
        fn config_reader_never_panics(text in ".{0,400}", key in "[a-z_]{1,12}", value in "[-0-9a-z.\"]{0,12}") {
            let _ = TrainConfig::from_toml(&text);
            let _ = TrainConfig::from_toml(&format!("{key} = {value}\n[sac]\n{key} = {value}\n"));
        }
    }

    #[test]
    fn non_finite_settings_are_rejected() {
        for line in ["target_entropy = nan", "init_log_ent_coef = inf", "adam_epsilon = -1e-8", "log_std_min = -inf"] {
            let cfg = TrainConfig::from_toml(&format!("[sac]\n{line}\n")).unwrap();
            assert!(cfg.validate().is_err(), "{line} accepted");
        }
    }

    #[test]
    fn defaults_are_the_papers() {
        let s = SacConfig::new();
        assert_eq!((s.actor_hidden1, s.actor_hidden2, s.critic_hidden1, s.critic_hidden2), (256, 256, 256, 256));
        assert_eq!((s.learning_rate, s.batch_size, s.buffer_size, s.tau, s.gamma), (3e-4, 256, 200_000, 0.005, 0.99));
        assert_eq!((s.learning_starts, s.init_log_ent_coef, s.target_entropy), (100, 0.0, -1.0));
        assert_eq!((s.log_std_min, s.log_std_max, s.action_scale), (-20.0, 2.0, 2.0));
    }
}
