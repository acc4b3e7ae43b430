//! Named configurations: `acc-train train --preset NAME` starts from one instead of the defaults
//! (a `--config` file and the flags still override it, setting by setting). Each is a TOML file
//! in `acc-train/presets/`, compiled in, and readable as a `--config` file too.

use crate::{Error, Result, config::TrainConfig};

/// A named configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// The paper's: the built-in defaults (SAC, the paper's inputs, 256 × 256, 100,000 steps).
    Paper,
    /// The deployable controller: DAgger, `filters+prev` scaled, 64 × 64, 36,000 steps, the best
    /// validated round (docs/results/deploy/README.md).
    Deploy,
}

impl Preset {
    /// Every preset.
    pub const ALL: &[Preset] = &[Preset::Paper, Preset::Deploy];

    /// Its name on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Deploy => "deploy",
        }
    }

    /// Its file's text (`acc-train/presets/NAME.toml`).
    pub const fn toml(self) -> &'static str {
        match self {
            Preset::Paper => include_str!("../presets/paper.toml"),
            Preset::Deploy => include_str!("../presets/deploy.toml"),
        }
    }

    /// The configuration it names: its file over the defaults.
    pub fn config(self) -> TrainConfig {
        TrainConfig::from_toml(self.toml()).expect("a committed preset parses (a test reads each)")
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Preset {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Preset::ALL.iter().copied().find(|p| p.name() == s).ok_or_else(|| {
            let names: Vec<String> = Preset::ALL.iter().map(|p| format!("`{p}`")).collect();
            Error::Usage(format!("preset `{s}`: expected one of {}", names.join(", ")))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_and_validates_and_the_paper_is_the_defaults() {
        for p in Preset::ALL {
            p.config().validate().unwrap_or_else(|e| panic!("preset {p}: {e}"));
            assert_eq!(p.to_string().parse::<Preset>().unwrap(), *p);
        }
        assert_eq!(Preset::Paper.config(), TrainConfig::default());
        assert!("fast".parse::<Preset>().unwrap_err().to_string().contains("expected one of `paper`, `deploy`"));
    }

    #[test]
    fn the_deploy_preset_is_the_committed_deployable_runs_configuration() {
        // docs/results/deploy/dagger-64x64/mixed-s0: trained with seed 0 and profile seed 0.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results/deploy/dagger-64x64/mixed-s0/config.toml");
        let committed = TrainConfig::from_run_toml_file(std::path::Path::new(path)).unwrap();
        assert_eq!(Preset::Deploy.config(), committed);
        assert_eq!(Preset::Deploy.config().to_toml(), std::fs::read_to_string(path).unwrap());
    }
}
