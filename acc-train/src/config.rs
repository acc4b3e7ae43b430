//! The configuration of a training run: what `config.toml` in a run directory holds, and the
//! command-line flags that override it.
//!
//! Each setting is written once, in a `settings!` block below: its rustdoc line (what it is,
//! its unit), its type, its default. The block derives the struct, its `Default`, its TOML form
//! and one `--flag` per setting whose help shows the doc line and the default. A run's settings
//! are the defaults, then a `--config` file over them, then the flags over both.
//!
//! This module has no burn dependency: a config reads, validates and round-trips without the
//! training engine (the `config_toml` fuzz target and `reproduce`'s up-front check use it so).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{Error, Result, schedule::Schedule};

/// A value a setting can hold: how a flag's text is read and how a default is shown.
pub trait SettingValue: Clone + Send + Sync + 'static {
    /// Reads a flag's value.
    fn parse_setting(text: &str) -> std::result::Result<Self, String>;
    /// The value as `--help` shows it.
    fn show_setting(&self) -> String;
}

macro_rules! plain_setting_values {
    ($($t:ty),*) => {$(
        impl SettingValue for $t {
            fn parse_setting(text: &str) -> std::result::Result<Self, String> {
                text.trim().parse().map_err(|e| format!("`{text}`: {e}"))
            }
            fn show_setting(&self) -> String {
                self.to_string()
            }
        }
    )*};
}

plain_setting_values!(u64, usize, f32, f64, bool, String);

/// An enum setting whose variants are named by text: each name written once, beside its variant;
/// it derives `name`, `ALL`, `Display` and a `FromStr` whose error names the setting and lists
/// the names.
macro_rules! named_setting {
    (
        $(#[doc = $doc:literal])+
        pub enum $name:ident = $setting:literal {
            $($(#[doc = $vdoc:literal])+ $variant:ident => $text:literal,)+
        }
    ) => {
        $(#[doc = $doc])+
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum $name {
            $($(#[doc = $vdoc])+ $variant,)+
        }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: &[$name] = &[$($name::$variant),+];

            /// The variant's name in configs and on the command line.
            pub const fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $name {
            type Err = Error;
            fn from_str(s: &str) -> Result<Self> {
                $name::ALL.iter().copied().find(|v| v.name() == s).ok_or_else(|| {
                    let names: Vec<String> = $name::ALL.iter().map(|v| format!("`{v}`")).collect();
                    Error::BadConfig(format!("{} `{s}`: expected one of {}", $setting, names.join(", ")))
                })
            }
        }
    };
}

impl SettingValue for Option<String> {
    fn parse_setting(text: &str) -> std::result::Result<Self, String> {
        Ok(Some(text.to_string()))
    }
    fn show_setting(&self) -> String {
        self.clone().unwrap_or_else(|| "none".into())
    }
}

/// One flag of a setting: `--field-name` (or the name given), its help the doc text and default.
fn flag<T: SettingValue>(field: &'static str, name: Option<&'static str>, doc: &str, default: &T) -> clap::Arg {
    let help = doc.split('\n').map(str::trim).collect::<Vec<_>>().join(" ");
    clap::Arg::new(field)
        .long(name.map_or_else(|| field.replace('_', "-"), str::to_string))
        .value_name("VALUE")
        .help(format!("{} [default: {}]", help.trim(), default.show_setting()))
        .value_parser(|s: &str| T::parse_setting(s))
}

/// Defines a settings struct: each field with its doc lines, an optional `#[flag = "name"]`, an
/// optional `#[serde(..)]`, its type and its default; at most one trailing `#[nested]` settings
/// struct (a TOML table of its own).
macro_rules! settings {
    (
        $(#[doc = $sdoc:literal])+
        pub struct $name:ident {
            $(
                $(#[doc = $doc:literal])+
                $(#[flag = $flag:literal])?
                $(#[serde($($serde:tt)*)])?
                pub $field:ident : $ty:ty = $default:expr,
            )*
            $(
                #[nested]
                $(#[doc = $ndoc:literal])+
                pub $nfield:ident : $nty:ty,
            )?
        }
    ) => {
        $(#[doc = $sdoc])+
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $(
                $(#[doc = $doc])+
                $(#[serde($($serde)*)])?
                pub $field: $ty,
            )*
            $(
                $(#[doc = $ndoc])+
                pub $nfield: $nty,
            )?
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $($field: $default,)* $($nfield: <$nty>::default(),)? }
            }
        }

        impl $name {
            /// Adds one flag per setting (nested settings included) to `cmd`.
            pub fn flags(cmd: clap::Command) -> clap::Command {
                let d = Self::default();
                let cmd = cmd $(.arg(flag(stringify!($field), None $(.or(Some($flag)))?, concat!($($doc, "\n"),+), &d.$field)))*;
                $(let cmd = <$nty>::flags(cmd);)?
                cmd
            }

            /// Sets every setting whose flag is present in `m` (which [`Self::flags`] defined).
            pub fn apply_flags(&mut self, m: &clap::ArgMatches) {
                $(
                    if let Ok(Some(v)) = m.try_get_one::<$ty>(stringify!($field)) {
                        self.$field = v.clone();
                    }
                )*
                $(self.$nfield.apply_flags(m);)?
            }

            /// `(key, doc)` of every setting, nested ones as `table.key`.
            pub fn keys() -> Vec<(String, &'static str)> {
                #[allow(unused_mut)]
                let mut v = vec![$((stringify!($field).to_string(), concat!($($doc, "\n"),+))),*];
                $(v.extend(<$nty>::keys().into_iter().map(|(k, d)| (format!("{}.{k}", stringify!($nfield)), d)));)?
                v
            }
        }
    };
}

settings! {
    /// Hyperparameters of SAC. The defaults are stable-baselines3's, which the paper used.
    pub struct SacConfig {
        /// Width of the actor's first hidden layer (the deployed network), units.
        pub actor_hidden1: usize = 256,
        /// Width of the actor's second hidden layer, units.
        pub actor_hidden2: usize = 256,
        /// Width of each critic's first hidden layer, units.
        pub critic_hidden1: usize = 256,
        /// Width of each critic's second hidden layer, units.
        pub critic_hidden2: usize = 256,
        /// Adam learning rate of the actor, the critics and the entropy coefficient, per update.
        pub learning_rate: f64 = 3e-4,
        /// Adam's epsilon (PyTorch's default, which stable-baselines3 uses).
        pub adam_epsilon: f32 = 1e-8,
        /// Minibatch size of each gradient step, transitions.
        pub batch_size: usize = 256,
        /// Replay buffer capacity, transitions; the oldest are overwritten.
        pub buffer_size: usize = 200_000,
        /// Polyak coefficient of the target critics, `θ' ← τ θ + (1 − τ) θ'`, per update.
        pub tau: f32 = 0.005,
        /// Discount factor per step.
        pub gamma: f32 = 0.99,
        /// Environment steps of uniformly random actions before the first update.
        pub learning_starts: u64 = 100,
        /// Gradient steps per environment step.
        pub gradient_steps: usize = 1,
        /// Initial `log α` of the automatically tuned entropy coefficient.
        pub init_log_ent_coef: f32 = 0.0,
        /// Entropy target of the `α` update, nats (`−dim(action)`).
        pub target_entropy: f32 = -1.0,
        /// Lower clamp of the actor's log standard deviation.
        pub log_std_min: f32 = -20.0,
        /// Upper clamp of the actor's log standard deviation.
        pub log_std_max: f32 = 2.0,
        /// Scale of the environment action `action_scale · tanh(u)`, m/s².
        pub action_scale: f32 = 2.0,
        /// What the actor and the critics see: `paper` (`[v, v_lead, d]`), or `+`-joined in this
        /// order `leadK` (the last K lead speeds, K ≤ 8), `filters` (three exponential filters of
        /// the lead speed, memories of 2, 4 and 8 steps) and `prev` (the previous command), such
        /// as `lead4+prev` or `filters+prev` (at most 11 inputs).
        #[serde(default = "paper", skip_serializing_if = "is_paper")]
        pub observation: String = paper(),
        /// Whether the networks see their inputs scaled to about unit range while training
        /// (speeds `(x − 10)/3`, gap `(d − 17.5)/10`, command `a/2`); the export folds the scaling
        /// into the first layer, so the model file takes raw readings either way.
        #[serde(default, skip_serializing_if = "is_false")]
        pub normalise_inputs: bool = false,
    }
}

fn paper() -> String {
    acc_core::observation::Layout::PAPER.to_string()
}

fn is_paper(name: &str) -> bool {
    name == paper()
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

fn sac_learner() -> String {
    Learner::Sac.to_string()
}

fn is_sac(s: &str) -> bool {
    s == sac_learner()
}

fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
}

fn dagger_rounds() -> usize {
    10
}

fn is_dagger_rounds(n: &usize) -> bool {
    *n == dagger_rounds()
}

fn dagger_epochs() -> usize {
    20
}

fn is_dagger_epochs(n: &usize) -> bool {
    *n == dagger_epochs()
}

fn dagger_learning_rate() -> f64 {
    1e-3
}

fn is_dagger_learning_rate(x: &f64) -> bool {
    *x == dagger_learning_rate()
}

fn dagger_barrier_margin() -> f64 {
    3.0
}

fn is_dagger_barrier_margin(x: &f64) -> bool {
    *x == dagger_barrier_margin()
}

named_setting! {
    /// What trains the actor (the `learner` setting).
    pub enum Learner = "learner" {
        /// Soft actor-critic on the reward (the paper's).
        Sac => "sac",
        /// DAgger: regression of the actor on the oracle's commands at the states it visits.
        Dagger => "dagger",
    }
}

fn final_select() -> String {
    Select::Final.to_string()
}

fn is_final(s: &str) -> bool {
    s == final_select()
}

named_setting! {
    /// Which snapshot a run deploys as policy.accp (the `select` setting).
    pub enum Select = "select" {
        /// The last snapshot.
        Final => "final",
        /// The best validated snapshot.
        Best => "best",
    }
}

settings! {
    /// Everything that determines a training run.
    pub struct TrainConfig {
        /// The schedule: `curriculum`, `anti`, `baseline`, `mixed`, `adaptive` or a phase list
        /// such as `easy:0.2,medium:0.3,difficult:0.5`.
        pub schedule: String = "curriculum".into(),
        /// Seed of the run's generators (weights, exploration, minibatches, chunk draws).
        pub seed: u64 = 0,
        /// Seed of the generated lead profiles (ignored with a profile directory).
        pub profile_seed: u64 = 0,
        /// Environment steps of the run.
        pub steps: u64 = 100_000,
        /// Environment steps between checkpoints (taken at the next episode boundary).
        pub checkpoint_every: u64 = 10_000,
        /// The engine of the gradient step: `fused` (the update written out by hand on
        /// preallocated buffers, checked against burn), `portable` (the same with plain-loop
        /// matrix products: the same bits on every machine, slower) or `burn` (burn's autodiff,
        /// the reference). A run's config.toml without this key was trained by burn.
        pub engine: String = Engine::Fused.to_string(),
        /// The adaptive schedule's smoothing `α` of each level's learning progress, in (0, 1].
        pub teacher_alpha: f64 = 0.1,
        /// The adaptive schedule's exploration probability `ε` (a uniformly drawn level), in [0, 1].
        pub teacher_epsilon: f64 = 0.1,
        /// A directory of profile_easy.csv, profile_medium.csv, profile_difficult.csv used instead
        /// of generated profiles.
        #[flag = "profiles"]
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub profiles_dir: Option<String> = None,
        /// Environment steps between validations of the deterministic policy on the validation
        /// profiles (seeds 2001–2003; taken at the next episode boundary, and at the end); 0:
        /// never. A run that validates writes policy-final.accp, policy-best.accp and
        /// validation.csv.
        #[serde(default, skip_serializing_if = "is_zero")]
        pub validate_every: u64 = 0,
        /// Which snapshot policy.accp holds: `final` (the last) or `best` (the best validated:
        /// no collision, then the highest reward; needs validate_every > 0).
        #[serde(default = "final_select", skip_serializing_if = "is_final")]
        pub select: String = final_select(),
        /// What trains the actor: `sac` (soft actor-critic on the reward) or `dagger` (imitation:
        /// the actor regressed on the oracle's commands at the states it visits, docs/SEMANTICS.md
        /// §7b; generated profiles only, the fused or portable engine).
        #[serde(default = "sac_learner", skip_serializing_if = "is_sac")]
        pub learner: String = sac_learner(),
        /// DAgger's rounds: each collects `steps / rounds` environment steps (the oracle drives in
        /// the first, the actor after), then refits the actor on everything collected.
        #[serde(default = "dagger_rounds", skip_serializing_if = "is_dagger_rounds")]
        pub dagger_rounds: usize = dagger_rounds(),
        /// DAgger's passes over the collected states after each round, epochs (minibatches of
        /// `sac.batch_size`).
        #[serde(default = "dagger_epochs", skip_serializing_if = "is_dagger_epochs")]
        pub dagger_epochs: usize = dagger_epochs(),
        /// DAgger's Adam learning rate, per minibatch.
        #[serde(default = "dagger_learning_rate", skip_serializing_if = "is_dagger_learning_rate")]
        pub dagger_learning_rate: f64 = dagger_learning_rate(),
        /// DAgger's weight `μ` of the change of command in the fit: the actor minimises
        /// `(a − a*)² + μ (a − a_prev)²` against the oracle's command `a*` (0: plain imitation;
        /// a larger `μ` trades tracking for a smoother ride, as the reward's jerk term does).
        #[serde(default, skip_serializing_if = "is_zero_f64")]
        pub dagger_jerk_weight: f64 = 0.0,
        /// DAgger's spread of the collection episodes' initial gap, m: each starts at a gap drawn
        /// uniformly from `17.5 ± spread` instead of the reset's 17.5 m (0: every episode at 17.5 m;
        /// less than 17.5). Validation, evaluation and deployment are unchanged.
        #[serde(default, skip_serializing_if = "is_zero_f64")]
        pub dagger_gap_spread: f64 = 0.0,
        /// DAgger's safe-zone barrier gain, m/s² per m: the fit's target adds `gain·(d − (30 −
        /// margin))` to the oracle's command above `30 − margin` and subtracts `gain·((5 + margin) −
        /// d)` below `5 + margin` (0: the oracle's command alone).
        #[serde(default, skip_serializing_if = "is_zero_f64")]
        pub dagger_barrier_gain: f64 = 0.0,
        /// DAgger's safe-zone barrier margin, m: how far inside the safe zone's edges (5 m, 30 m)
        /// the barrier starts to pull; less than 12.5.
        #[serde(default = "dagger_barrier_margin", skip_serializing_if = "is_dagger_barrier_margin")]
        pub dagger_barrier_margin: f64 = dagger_barrier_margin(),
        #[nested]
        /// The SAC hyperparameters (DAgger uses the actor's widths, the observation, the input
        /// scaling, the action scale, the batch size and Adam's epsilon).
        pub sac: SacConfig,
    }
}

impl SacConfig {
    /// Checks the settings a run cannot work with.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::BadConfig(m.to_string()));
        if [self.actor_hidden1, self.actor_hidden2, self.critic_hidden1, self.critic_hidden2].contains(&0) {
            return bad("hidden layer widths must be at least 1");
        }
        let layout = acc_core::observation::Layout::from_name(&self.observation)
            .map_err(|e| Error::BadConfig(format!("observation `{}`: {e}", self.observation)))?;
        if !acc_core::shapes::is_supported(layout.width(), self.actor_hidden1, self.actor_hidden2) {
            return Err(Error::BadConfig(format!(
                "an actor {}→{}→{}→{} cannot be evaluated or deployed (supported: {})",
                layout.width(),
                self.actor_hidden1,
                self.actor_hidden2,
                acc_core::ACT_DIM,
                acc_core::shapes::SupportedList
            )));
        }
        if self.batch_size == 0 || self.buffer_size < self.batch_size {
            return bad("batch_size must be at least 1 and at most buffer_size");
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return bad("learning_rate must be positive");
        }
        if !(0.0..=1.0).contains(&self.tau) || !(0.0..=1.0).contains(&self.gamma) {
            return bad("tau and gamma must lie in [0, 1]");
        }
        let finite =
            [self.adam_epsilon, self.init_log_ent_coef, self.target_entropy, self.log_std_min, self.log_std_max];
        if !finite.iter().all(|v| v.is_finite()) || self.adam_epsilon < 0.0 {
            return bad(
                "adam_epsilon, init_log_ent_coef, target_entropy and the log-std bounds must be finite (adam_epsilon >= 0)",
            );
        }
        let ordered = self.log_std_min.partial_cmp(&self.log_std_max) == Some(std::cmp::Ordering::Less);
        if !ordered || self.action_scale.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return bad("log_std_min must be below log_std_max and action_scale positive");
        }
        Ok(())
    }

    /// The observation layout (the paper's if the name does not parse: [`SacConfig::validate`]
    /// refuses such a configuration first).
    pub fn layout(&self) -> acc_core::observation::Layout {
        acc_core::observation::Layout::from_name(&self.observation).unwrap_or_default()
    }

    /// The networks' input width: the observation layout's.
    pub fn obs_dim(&self) -> usize {
        self.layout().width()
    }

    /// The same settings with every hidden layer of the actor and the critics `width` wide.
    pub fn with_hidden(self, width: usize) -> Self {
        SacConfig { actor_hidden1: width, actor_hidden2: width, critic_hidden1: width, critic_hidden2: width, ..self }
    }
}

named_setting! {
    /// The engine of the gradient step (the `engine` setting).
    pub enum Engine = "engine" {
        /// burn's autodiff update (`crate::engines::burn`): the reference.
        Burn => "burn",
        /// The hand-written update on preallocated buffers (`crate::engines::fused`), checked against burn.
        Fused => "fused",
        /// The fused update with plain-loop matrix products in a fixed order: the same bits on
        /// every IEEE-754 machine (the others depend on the CPU's kernels and caches), slower.
        Portable => "portable",
    }
}

impl TrainConfig {
    /// Reads a run directory's config.toml (or a checkpoint's copy of it): as
    /// [`TrainConfig::from_toml`], except that a file without the `engine` key is a run that
    /// burn trained (the key came with the fused engine; every earlier run used burn).
    pub fn from_run_toml(text: &str) -> std::result::Result<Self, String> {
        let mut cfg = Self::from_toml(text)?;
        let table: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        if !table.contains_key("engine") {
            cfg.engine = Engine::Burn.to_string();
        }
        Ok(cfg)
    }

    /// [`TrainConfig::from_run_toml`] of a file.
    pub fn from_run_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::ConfigFile { path: path.into(), message: e.to_string() })?;
        Self::from_run_toml(&text).map_err(|message| Error::ConfigFile { path: path.into(), message })
    }

    /// The engine setting, parsed.
    pub fn engine(&self) -> Result<Engine> {
        self.engine.parse()
    }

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

    /// The select setting, parsed.
    pub fn select(&self) -> Result<Select> {
        self.select.parse()
    }

    /// The learner setting, parsed.
    pub fn learner(&self) -> Result<Learner> {
        self.learner.parse()
    }

    /// The DAgger settings (`dagger_*`) that differ from their defaults, by name: the ones the
    /// run's TOML writes (each is left out at its default).
    fn dagger_settings_changed(&self) -> Vec<String> {
        let table: toml::Table = toml::from_str(&self.to_toml()).expect("a TrainConfig's TOML parses");
        table.into_iter().map(|(key, _)| key).filter(|key| key.starts_with("dagger_")).collect()
    }

    /// Checks every setting.
    pub fn validate(&self) -> Result<()> {
        self.schedule()?;
        let engine = self.engine()?;
        if self.learner()? == Learner::Dagger {
            let bad = |m: &str| Err(Error::BadConfig(format!("learner = dagger: {m}")));
            if self.profiles_dir.is_some() {
                return bad("needs generated profiles (the oracle it imitates knows their noise-free lead speed)");
            }
            if engine == Engine::Burn {
                return bad("runs on the fused or portable engine");
            }
            if self.dagger_rounds == 0 || self.dagger_epochs == 0 || self.steps < self.dagger_rounds as u64 {
                return bad("dagger_rounds and dagger_epochs must be at least 1, and steps at least dagger_rounds");
            }
            if !(self.dagger_learning_rate > 0.0 && self.dagger_learning_rate.is_finite()) {
                return bad("dagger_learning_rate must be positive");
            }
            if !(self.dagger_jerk_weight >= 0.0 && self.dagger_jerk_weight.is_finite()) {
                return bad("dagger_jerk_weight must be at least 0");
            }
            if !(self.dagger_barrier_gain >= 0.0 && self.dagger_barrier_gain.is_finite()) {
                return bad("dagger_barrier_gain must be at least 0");
            }
            if !(0.0..12.5).contains(&self.dagger_barrier_margin) {
                return bad(
                    "dagger_barrier_margin must lie in [0, 12.5) m (the band inside the safe zone cannot be empty)",
                );
            }
            if !(0.0..17.5).contains(&self.dagger_gap_spread) {
                return bad("dagger_gap_spread must lie in [0, 17.5) m (an episode starts at a positive gap)");
            }
        } else {
            let dagger = self.dagger_settings_changed();
            if !dagger.is_empty() {
                return Err(Error::BadConfig(format!(
                    "{} set, but only learner = dagger reads them, and this run's learner is {}",
                    dagger.join(", "),
                    self.learner
                )));
            }
        }
        if self.select()? == Select::Best && self.validate_every == 0 {
            return Err(Error::BadConfig(
                "select = best needs validate_every > 0 (the snapshots to choose from)".into(),
            ));
        }
        let teacher_ok =
            self.teacher_alpha > 0.0 && self.teacher_alpha <= 1.0 && (0.0..=1.0).contains(&self.teacher_epsilon);
        if !teacher_ok {
            return Err(Error::BadConfig("teacher_alpha must lie in (0, 1] and teacher_epsilon in [0, 1]".into()));
        }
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

    #[test]
    fn the_toml_text_is_what_runs_have_always_written() {
        // The model file's metadata embeds this text: a change would change every policy.accp.
        let expected = "schedule = \"curriculum\"\nseed = 0\nprofile_seed = 0\nsteps = 100000\ncheckpoint_every = 10000\nengine = \"fused\"\n\
            teacher_alpha = 0.1\nteacher_epsilon = 0.1\n\n\
            [sac]\nactor_hidden1 = 256\nactor_hidden2 = 256\ncritic_hidden1 = 256\ncritic_hidden2 = 256\n\
            learning_rate = 0.0003\nadam_epsilon = 0.00000001\nbatch_size = 256\nbuffer_size = 200000\ntau = 0.005\n\
            gamma = 0.99\nlearning_starts = 100\ngradient_steps = 1\ninit_log_ent_coef = 0.0\ntarget_entropy = -1.0\n\
            log_std_min = -20.0\nlog_std_max = 2.0\naction_scale = 2.0\n";
        assert_eq!(TrainConfig::default().to_toml(), expected);
    }

    #[test]
    fn the_settings_added_after_the_paper_leave_its_configuration_text_as_it_was() {
        // A paper-preset config.toml (embedded in every policy file) has none of the later keys,
        // so its policy bytes are those of the builds before them.
        let text = TrainConfig::default().to_toml();
        for key in ["observation", "normalise_inputs", "validate_every", "select"] {
            assert!(!text.contains(key), "{key} in\n{text}");
        }
        let mut rich = TrainConfig { validate_every: 5_000, select: "best".into(), ..TrainConfig::default() };
        rich.sac.observation = "lead4+prev".into();
        rich.sac.normalise_inputs = true;
        rich.sac = rich.sac.with_hidden(64);
        rich.validate().unwrap();
        assert_eq!(TrainConfig::from_toml(&rich.to_toml()).unwrap(), rich);
        assert_eq!(rich.sac.obs_dim(), 7);
        let bad = |c: TrainConfig| c.validate().unwrap_err().to_string();
        assert!(
            bad(TrainConfig { validate_every: 0, ..rich.clone() }).contains("select = best needs validate_every > 0")
        );
        assert!(
            bad(TrainConfig { select: "last".into(), ..rich.clone() })
                .contains("select `last`: expected one of `final`, `best`")
        );
        let mut c = rich.clone();
        c.sac.observation = "lead9".into();
        assert!(bad(c).contains("observation `lead9`: bad observation layout"));
        let mut c = rich;
        c.sac = c.sac.with_hidden(128);
        assert!(bad(c).contains("an actor 7→128→128→1 cannot be evaluated or deployed"));
    }

    #[test]
    fn every_setting_has_a_flag_with_its_doc_and_default() {
        let cmd = TrainConfig::flags(clap::Command::new("t").allow_negative_numbers(true));
        let keys = TrainConfig::keys();
        assert_eq!(keys.len(), 19 + 19);
        let m = cmd
            .clone()
            .try_get_matches_from(["t", "--tau", "0.01", "--seed", "7", "--target-entropy", "-2", "--profiles", "p"])
            .unwrap();
        let mut c = TrainConfig::default();
        c.apply_flags(&m);
        assert_eq!((c.sac.tau, c.seed, c.sac.target_entropy), (0.01, 7, -2.0));
        assert_eq!(c.profiles_dir.as_deref(), Some("p"));
        let help = cmd.clone().render_help().to_string();
        assert!(help.contains("--learning-rate") && help.contains("[default: 0.0003]"), "{help}");
        assert!(help.contains("Polyak coefficient"), "{help}");
        let bad = cmd.try_get_matches_from(["t", "--batch-size", "many"]).unwrap_err().to_string();
        assert!(bad.contains("many"), "{bad}");
    }

    proptest::proptest! {
        #[test]
        fn config_reader_never_panics(text in ".{0,400}", key in "[a-z_]{1,12}", value in "[-0-9a-z.\"]{0,12}") {
            let _ = TrainConfig::from_toml(&text);
            let _ = TrainConfig::from_toml(&format!("{key} = {value}\n[sac]\n{key} = {value}\n"));
        }
    }

    #[test]
    fn a_run_without_an_engine_key_was_trained_by_burn() -> Result<()> {
        assert_eq!(TrainConfig::from_run_toml("seed = 1\n").unwrap().engine()?, Engine::Burn);
        assert_eq!(TrainConfig::from_toml("seed = 1\n").unwrap().engine()?, Engine::Fused);
        let fused = TrainConfig::default();
        assert_eq!(TrainConfig::from_run_toml(&fused.to_toml()).unwrap(), fused);
        let bad = TrainConfig::from_toml("engine = \"tch\"\n").unwrap().validate().unwrap_err().to_string();
        assert!(bad.contains("engine `tch`"), "{bad}");
        Ok(())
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
        let s = SacConfig::default();
        assert_eq!((s.actor_hidden1, s.actor_hidden2, s.critic_hidden1, s.critic_hidden2), (256, 256, 256, 256));
        assert_eq!((s.learning_rate, s.batch_size, s.buffer_size, s.tau, s.gamma), (3e-4, 256, 200_000, 0.005, 0.99));
        assert_eq!((s.learning_starts, s.init_log_ent_coef, s.target_entropy), (100, 0.0, -1.0));
        assert_eq!((s.log_std_min, s.log_std_max, s.action_scale), (-20.0, 2.0, 2.0));
    }
}
