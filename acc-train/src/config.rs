//! The configuration of a training run: what `config.toml` in a run directory holds, and the
//! command-line flags that override it.
//!
//! Each setting is written once, in a `settings!` block below: its rustdoc line (what it is,
//! its unit), its type, its default. The block derives the struct, its `Default`, its TOML form
//! and one `--flag` per setting whose help shows the doc line and the default. A run's settings
//! are the defaults (or a preset's), then a `--config` file over them, then the flags over all.
//!
//! Every enumerated setting is an enum ([`Engine`], [`Select`], [`Learner`], the [`Schedule`],
//! the observation [`Layout`]), parsed once where the text is read, the error naming the key and
//! the allowed values. The settings group by who reads them: [`TrainConfig`] (the run),
//! [`NetworkConfig`] (the networks both learners train), [`SacConfig`] (only SAC) and
//! [`DaggerConfig`] (only the `dagger` learner). The TOML text is what runs have always written (it
//! is embedded in every model file): the network's keys and SAC's share the `[sac]` table, the
//! DAgger settings are top-level `dagger_*` keys (`file`, below, maps one layout to the other).
//!
//! This module has no burn dependency: a config reads, validates and round-trips without the
//! training engine (the `config_toml` fuzz target and `reproduce`'s up-front check use it so).

use std::path::Path;

use serde::{Deserialize, Serialize};

use acc_core::observation::Layout;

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

impl SettingValue for Schedule {
    fn parse_setting(text: &str) -> std::result::Result<Self, String> {
        text.parse().map_err(|e: Error| e.to_string())
    }
    fn show_setting(&self) -> String {
        self.to_string()
    }
}

impl Serialize for Schedule {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Schedule {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        String::deserialize(d)?.parse().map_err(serde::de::Error::custom)
    }
}

impl SettingValue for Layout {
    fn parse_setting(text: &str) -> std::result::Result<Self, String> {
        layout_name::parse(text)
    }
    fn show_setting(&self) -> String {
        self.to_string()
    }
}

/// The observation layout in TOML: its name (`lead4+prev`).
mod layout_name {
    use super::*;

    pub(super) fn parse(text: &str) -> std::result::Result<Layout, String> {
        Layout::from_name(text).map_err(|e| format!("bad configuration: observation `{text}`: {e}"))
    }

    pub(super) fn serialize<S: serde::Serializer>(l: &Layout, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(l)
    }

    pub(super) fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Layout, D::Error> {
        parse(&String::deserialize(d)?).map_err(serde::de::Error::custom)
    }
}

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

        impl Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                String::deserialize(d)?.parse().map_err(serde::de::Error::custom)
            }
        }

        impl SettingValue for $name {
            fn parse_setting(text: &str) -> std::result::Result<Self, String> {
                text.parse().map_err(|e: Error| e.to_string())
            }
            fn show_setting(&self) -> String {
                self.name().to_string()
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

/// One flag of a setting: `--key-name` (or the name given), its help the doc text and default.
fn flag<T: SettingValue>(key: &'static str, name: Option<&'static str>, doc: &str, default: &T) -> clap::Arg {
    let help = doc.split('\n').map(str::trim).collect::<Vec<_>>().join(" ");
    clap::Arg::new(key)
        .long(name.map_or_else(|| key.replace('_', "-"), str::to_string))
        .value_name("VALUE")
        .help(format!("{} [default: {}]", help.trim(), default.show_setting()))
        .value_parser(|s: &str| T::parse_setting(s))
}

/// Defines a settings struct: each field with its doc lines, an optional `#[key = "name"]` (its
/// TOML key and flag when not the field's name), an optional `#[flag = "name"]`, an optional
/// `#[serde(..)]`, its type and its default; then any `#[flatten]` settings structs (their
/// keys in this struct's table) and any `#[nested]` ones (each a table of its own).
macro_rules! settings {
    (
        $(#[doc = $sdoc:literal])+
        $(#[serde($($sserde:tt)*)])?
        pub struct $name:ident {
            $(
                $(#[doc = $doc:literal])+
                $(#[key = $key:literal])?
                $(#[flag = $flag:literal])?
                $(#[serde($($serde:tt)*)])?
                pub $field:ident : $ty:ty = $default:expr,
            )*
            $(
                #[flatten]
                $(#[doc = $fdoc:literal])+
                pub $ffield:ident : $fty:ty,
            )*
            $(
                #[nested]
                $(#[doc = $ndoc:literal])+
                pub $nfield:ident : $nty:ty,
            )*
        }
    ) => {
        $(#[doc = $sdoc])+
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        $(#[serde($($sserde)*)])?
        pub struct $name {
            $(
                $(#[doc = $doc])+
                $(#[serde(rename = $key)])?
                $(#[serde($($serde)*)])?
                pub $field: $ty,
            )*
            $(
                $(#[doc = $fdoc])+
                #[serde(flatten)]
                pub $ffield: $fty,
            )*
            $(
                $(#[doc = $ndoc])+
                pub $nfield: $nty,
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $($field: $default,)* $($ffield: <$fty>::default(),)* $($nfield: <$nty>::default(),)* }
            }
        }

        impl $name {
            /// Adds one flag per setting (flattened and nested settings included) to `cmd`.
            pub fn flags(cmd: clap::Command) -> clap::Command {
                let d = Self::default();
                let cmd = cmd $(.arg(flag([$($key,)? stringify!($field)][0], None $(.or(Some($flag)))?, concat!($($doc, "\n"),+), &d.$field)))*;
                $(let cmd = <$fty>::flags(cmd);)*
                $(let cmd = <$nty>::flags(cmd);)*
                cmd
            }

            /// Sets every setting whose flag is present in `m` (which [`Self::flags`] defined).
            pub fn apply_flags(&mut self, m: &clap::ArgMatches) {
                $(
                    if let Ok(Some(v)) = m.try_get_one::<$ty>([$($key,)? stringify!($field)][0]) {
                        self.$field = v.clone();
                    }
                )*
                $(self.$ffield.apply_flags(m);)*
                $(self.$nfield.apply_flags(m);)*
            }

            /// `(key, doc)` of every setting: flattened ones as their own keys, nested ones as
            /// `table.key`.
            pub fn keys() -> Vec<(String, &'static str)> {
                #[allow(unused_mut)]
                let mut v = vec![$(([$($key,)? stringify!($field)][0].to_string(), concat!($($doc, "\n"),+))),*];
                $(v.extend(<$fty>::keys());)*
                $(v.extend(<$nty>::keys().into_iter().map(|(k, d)| (format!("{}.{k}", stringify!($nfield)), d)));)*
                v
            }

            /// The keys of this struct's own settings (not its flattened or nested ones) whose
            /// values differ from their defaults.
            pub fn changed_keys(&self) -> Vec<&'static str> {
                let d = Self::default();
                #[allow(unused_mut)]
                let mut v = Vec::new();
                $(
                    if self.$field != d.$field {
                        v.push([$($key,)? stringify!($field)][0]);
                    }
                )*
                v
            }
        }
    };
}

settings! {
    /// The networks both learners train: the actor (the deployed network), SAC's critics, what
    /// they see and the action's scale. In a run's TOML these keys are in the `[sac]` table (its
    /// text is embedded in every model file): the widths first, the rest after SAC's own keys.
    #[serde(deny_unknown_fields)]
    pub struct NetworkConfig {
        /// Width of the actor's first hidden layer (the deployed network), units.
        pub actor_hidden1: usize = 256,
        /// Width of the actor's second hidden layer, units.
        pub actor_hidden2: usize = 256,
        /// Width of each critic's first hidden layer, units.
        pub critic_hidden1: usize = 256,
        /// Width of each critic's second hidden layer, units.
        pub critic_hidden2: usize = 256,
        /// Scale of the environment action `action_scale · tanh(u)`, m/s².
        pub action_scale: f32 = 2.0,
        /// What the actor and the critics see: `paper` (`[v, v_lead, d]`), or `+`-joined in this
        /// order `leadK` (the last K lead speeds, K ≤ 8), `filters` (three exponential filters of
        /// the lead speed, memories of 2, 4 and 8 steps) and `prev` (the previous command), such
        /// as `lead4+prev` or `filters+prev` (at most 11 inputs).
        #[serde(with = "layout_name", default, skip_serializing_if = "is_paper")]
        pub observation: Layout = Layout::PAPER,
        /// Whether the networks see their inputs scaled to about unit range while training
        /// (speeds `(x − 10)/3`, gap `(d − 17.5)/10`, command `a/2`); the export folds the scaling
        /// into the first layer, so the model file takes raw readings either way.
        #[serde(default, skip_serializing_if = "is_false")]
        pub normalise_inputs: bool = false,
        /// Whether the networks see the lead's speeds and filters as differences from the ego
        /// speed (m/s) and the gap as its error from the oracle's spacing `7.5 m + 1 s · v` (m),
        /// in place of the absolute readings; the export folds the change of coordinates into
        /// the first layer, as it does the scaling.
        #[serde(default, skip_serializing_if = "is_false")]
        pub relative_inputs: bool = false,
    }
}

settings! {
    /// The hyperparameters of SAC (the `[sac]` table's other keys; a `dagger` run refuses any of
    /// them away from its default). The defaults are stable-baselines3's, which the paper used.
    #[serde(deny_unknown_fields)]
    pub struct SacConfig {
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
    }
}

fn is_paper(layout: &Layout) -> bool {
    *layout == Layout::PAPER
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// The paper's learner, what a configuration without the key runs.
impl Default for Learner {
    fn default() -> Self {
        Learner::Sac
    }
}

fn is_sac(l: &Learner) -> bool {
    *l == Learner::Sac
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

fn dagger_batch_size() -> usize {
    256
}

fn is_dagger_batch_size(n: &usize) -> bool {
    *n == dagger_batch_size()
}

fn dagger_adam_epsilon() -> f32 {
    1e-8
}

fn is_dagger_adam_epsilon(x: &f32) -> bool {
    *x == dagger_adam_epsilon()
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
        /// The best linear law over the inputs, by search on the reward (the linear anchor).
        Linear => "linear",
    }
}

/// The last snapshot, what a configuration without the key deploys.
impl Default for Select {
    fn default() -> Self {
        Select::Final
    }
}

fn is_final(s: &Select) -> bool {
    *s == Select::Final
}

named_setting! {
    /// Where a run's lead speeds come from (the `leads` setting).
    pub enum Leads = "leads" {
        /// The paper's three profile levels (generated from the profile seed, or a profile directory).
        Paper => "paper",
        /// The broad distribution of lead families (`acc_host::families::BROAD`, the levels
        /// sines, drives and stop-and-go), each episode generated from the run's stream.
        Broad => "broad",
        /// Both: each episode's source drawn between the level's profile and its family
        /// (`paper_share`, a fair coin by default).
        PaperAndBroad => "paper+broad",
    }
}

/// The paper's profiles, what a configuration without the key trains on.
impl Default for Leads {
    fn default() -> Self {
        Leads::Paper
    }
}

fn is_paper_leads(l: &Leads) -> bool {
    *l == Leads::Paper
}

fn paper_share() -> f64 {
    0.5
}

fn is_paper_share(p: &f64) -> bool {
    *p == paper_share()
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
        pub schedule: Schedule = Schedule::Curriculum,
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
        pub engine: Engine = Engine::Fused,
        /// The adaptive schedule's smoothing `α` of each level's learning progress, in (0, 1].
        pub teacher_alpha: f64 = 0.1,
        /// The adaptive schedule's exploration probability `ε` (a uniformly drawn level), in [0, 1].
        pub teacher_epsilon: f64 = 0.1,
        /// A directory of profile_easy.csv, profile_medium.csv, profile_difficult.csv used instead
        /// of generated profiles.
        #[flag = "profiles"]
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub profiles_dir: Option<String> = None,
        /// Where the lead speeds come from: `paper` (the three profile levels), `broad` (the
        /// lead families of docs/SEMANTICS.md §14 as the levels: sines, drives, stop-and-go; the
        /// schedule orders them, and validation runs on the same families' validation seeds) or
        /// `paper+broad` (each episode's source drawn between the two, `paper_share`; validation
        /// on both).
        #[serde(default, skip_serializing_if = "is_paper_leads")]
        pub leads: Leads = Leads::Paper,
        /// With `leads = paper+broad`, the probability that an episode is drawn from the paper's
        /// profiles rather than the level's broad family, in (0, 1) (0.5: a fair coin).
        #[serde(default = "paper_share", skip_serializing_if = "is_paper_share")]
        pub paper_share: f64 = paper_share(),
        /// Environment steps between validations of the deterministic policy on the validation
        /// profiles (seeds 2001–2003; taken at the next episode boundary, and at the end); 0:
        /// never. A run that validates writes policy-final.accp, policy-best.accp and
        /// validation.csv.
        #[serde(default, skip_serializing_if = "is_zero")]
        pub validate_every: u64 = 0,
        /// Whether validation drives each snapshot behind the deployed safety envelope
        /// (docs/SEMANTICS.md §8), as the deployed controller runs, so that its collisions and
        /// reward are the deployed system's; without it, the bare policy (a snapshot that falls
        /// far behind then never collides, and `select = best` ranks that first).
        #[serde(default, skip_serializing_if = "is_false")]
        pub validate_envelope: bool = false,
        /// With `validate_envelope`: over how many steps validation's envelope measures the lead's
        /// braking (`Envelope::lead_brake_window`, docs/SEMANTICS.md §8): 0, its certificate
        /// alone; 1, as deployed; 2. The run's own setting, not the deployed default, so that a
        /// configuration selects the same snapshot whatever the default.
        #[serde(default, skip_serializing_if = "is_zero")]
        pub validate_lead_brake_window: u64 = 0,
        /// Which snapshot policy.accp holds: `final` (the last) or `best` (the best validated:
        /// no collision, then the highest reward; needs validate_every > 0).
        #[serde(default, skip_serializing_if = "is_final")]
        pub select: Select = Select::Final,
        /// What trains the actor: `sac` (soft actor-critic on the reward), `dagger` (imitation:
        /// the actor regressed on the oracle's commands at the states it visits, docs/SEMANTICS.md
        /// §7b; generated profiles only, the fused or portable engine) or `linear` (a linear law
        /// over the inputs, searched on the reward by the cross-entropy method, §7c).
        #[serde(default, skip_serializing_if = "is_sac")]
        pub learner: Learner = Learner::Sac,
        #[flatten]
        /// The settings only the `dagger` learner reads (top-level `dagger_*` keys; another
        /// learner's run refuses any of them away from its default).
        pub dagger: DaggerConfig,
        #[flatten]
        /// The settings only the `linear` learner reads (top-level `linear_*` keys; another
        /// learner's run refuses any of them away from its default).
        pub linear: LinearConfig,
        #[nested]
        /// The networks both learners train (in the TOML's `[sac]` table).
        pub network: NetworkConfig,
        #[nested]
        /// SAC's hyperparameters (the `[sac]` table).
        pub sac: SacConfig,
    }
}

settings! {
    /// The settings of the `dagger` learner (docs/SEMANTICS.md §7b), the `dagger_*` keys of a
    /// run's TOML.
    pub struct DaggerConfig {
        /// DAgger's rounds: each collects `steps / rounds` environment steps (the oracle drives in
        /// the first, the actor after), then refits the actor on everything collected.
        #[key = "dagger_rounds"]
        #[serde(default = "dagger_rounds", skip_serializing_if = "is_dagger_rounds")]
        pub rounds: usize = dagger_rounds(),
        /// DAgger's passes over the collected states after each round, epochs (minibatches of
        /// `dagger_batch_size`).
        #[key = "dagger_epochs"]
        #[serde(default = "dagger_epochs", skip_serializing_if = "is_dagger_epochs")]
        pub epochs: usize = dagger_epochs(),
        /// DAgger's Adam learning rate, per minibatch.
        #[key = "dagger_learning_rate"]
        #[serde(default = "dagger_learning_rate", skip_serializing_if = "is_dagger_learning_rate")]
        pub learning_rate: f64 = dagger_learning_rate(),
        /// DAgger's weight `μ` of the change of command in the fit: the actor minimises
        /// `(a − a*)² + μ (a − a_prev)²` against the oracle's command `a*` (0: plain imitation;
        /// a larger `μ` trades tracking for a smoother ride, as the reward's jerk term does).
        #[key = "dagger_jerk_weight"]
        #[serde(default, skip_serializing_if = "is_zero_f64")]
        pub jerk_weight: f64 = 0.0,
        /// DAgger's spread of the collection episodes' initial gap, m: each starts at a gap drawn
        /// uniformly from `17.5 ± spread` instead of the reset's 17.5 m (0: every episode at 17.5 m;
        /// less than 17.5). Validation, evaluation and deployment are unchanged.
        #[key = "dagger_gap_spread"]
        #[serde(default, skip_serializing_if = "is_zero_f64")]
        pub gap_spread: f64 = 0.0,
        /// DAgger's safe-zone barrier gain, m/s² per m: the fit's target adds `gain·(d − (30 −
        /// margin))` to the oracle's command above `30 − margin` and subtracts `gain·((5 + margin) −
        /// d)` below `5 + margin` (0: the oracle's command alone).
        #[key = "dagger_barrier_gain"]
        #[serde(default, skip_serializing_if = "is_zero_f64")]
        pub barrier_gain: f64 = 0.0,
        /// DAgger's safe-zone barrier margin, m: how far inside the safe zone's edges (5 m, 30 m)
        /// the barrier starts to pull; less than 12.5.
        #[key = "dagger_barrier_margin"]
        #[serde(default = "dagger_barrier_margin", skip_serializing_if = "is_dagger_barrier_margin")]
        pub barrier_margin: f64 = dagger_barrier_margin(),
        /// How much further inside the safe zone the barrier's lower band reaches than its upper
        /// one, m: the pull below starts at `5 + margin + this` (0: the same margin at both
        /// edges); the two bands may not meet.
        #[key = "dagger_barrier_low_extra"]
        #[serde(default, skip_serializing_if = "is_zero_f64")]
        pub barrier_low_extra: f64 = 0.0,
        /// Whether DAgger's collection drives behind the deployed envelope (docs/SEMANTICS.md
        /// §8, `Envelope::DEFAULT`): each driven command, the oracle's or the actor's, passes
        /// the envelope before the plant, so the states after its interventions are visited and
        /// labelled; the labels stay the oracle's commands.
        #[key = "dagger_envelope"]
        #[serde(default, skip_serializing_if = "is_false")]
        pub envelope: bool = false,
        /// DAgger's minibatch size of the refit, states.
        #[key = "dagger_batch_size"]
        #[serde(default = "dagger_batch_size", skip_serializing_if = "is_dagger_batch_size")]
        pub batch_size: usize = dagger_batch_size(),
        /// DAgger's Adam epsilon.
        #[key = "dagger_adam_epsilon"]
        #[serde(default = "dagger_adam_epsilon", skip_serializing_if = "is_dagger_adam_epsilon")]
        pub adam_epsilon: f32 = dagger_adam_epsilon(),
        /// The oracle's gap gain `k1` (1/s²) in `a = k1 (d − s0 − h v) + k2 (v̄_lead − v)`, `v̄_lead`
        /// the noise-free lead speed (default: the law tuned on profile seed 1, docs/SEMANTICS.md
        /// §11a).
        #[key = "dagger_oracle_gap_gain"]
        #[serde(default = "oracle_gap_gain", skip_serializing_if = "is_oracle_gap_gain")]
        pub oracle_gap_gain: f32 = oracle_gap_gain(),
        /// The oracle's speed gain `k2`, 1/s.
        #[key = "dagger_oracle_speed_gain"]
        #[serde(default = "oracle_speed_gain", skip_serializing_if = "is_oracle_speed_gain")]
        pub oracle_speed_gain: f32 = oracle_speed_gain(),
        /// The oracle's standstill gap `s0`, m.
        #[key = "dagger_oracle_standstill_gap"]
        #[serde(default = "oracle_standstill_gap", skip_serializing_if = "is_oracle_standstill_gap")]
        pub oracle_standstill_gap: f32 = oracle_standstill_gap(),
        /// The oracle's time headway `h`, s.
        #[key = "dagger_oracle_time_headway"]
        #[serde(default = "oracle_time_headway", skip_serializing_if = "is_oracle_time_headway")]
        pub oracle_time_headway: f32 = oracle_time_headway(),
    }
}

settings! {
    /// The settings of the `linear` learner (docs/SEMANTICS.md §7c), the `linear_*` keys of a
    /// run's TOML.
    pub struct LinearConfig {
        /// The laws drawn in each generation of the search.
        #[key = "linear_population"]
        #[serde(default = "linear_population", skip_serializing_if = "is_linear_population")]
        pub population: usize = linear_population(),
        /// The best laws of a generation that the next one is drawn around (at least 2, fewer
        /// than the population).
        #[key = "linear_elite"]
        #[serde(default = "linear_elite", skip_serializing_if = "is_linear_elite")]
        pub elite: usize = linear_elite(),
        /// The episodes every law of a generation drives (the same ones for all; drawn as the
        /// other learners draw theirs).
        #[key = "linear_episodes"]
        #[serde(default = "linear_episodes", skip_serializing_if = "is_linear_episodes")]
        pub episodes: usize = linear_episodes(),
        /// The first generation's spread of every coefficient, in the networks' input units
        /// (the search starts at the zero law).
        #[key = "linear_spread"]
        #[serde(default = "linear_spread", skip_serializing_if = "is_linear_spread")]
        pub spread: f64 = linear_spread(),
    }
}

fn oracle_law() -> acc_core::classical::Cth {
    acc_core::classical::OracleCth::default().cth
}

fn oracle_gap_gain() -> f32 {
    oracle_law().k_gap
}

fn is_oracle_gap_gain(x: &f32) -> bool {
    *x == oracle_gap_gain()
}

fn oracle_speed_gain() -> f32 {
    oracle_law().k_speed
}

fn is_oracle_speed_gain(x: &f32) -> bool {
    *x == oracle_speed_gain()
}

fn oracle_standstill_gap() -> f32 {
    oracle_law().standstill_gap
}

fn is_oracle_standstill_gap(x: &f32) -> bool {
    *x == oracle_standstill_gap()
}

fn oracle_time_headway() -> f32 {
    oracle_law().time_headway
}

fn is_oracle_time_headway(x: &f32) -> bool {
    *x == oracle_time_headway()
}

impl DaggerConfig {
    /// The oracle these settings give.
    pub fn oracle(&self) -> acc_core::classical::OracleCth {
        acc_core::classical::OracleCth {
            cth: acc_core::classical::Cth {
                k_gap: self.oracle_gap_gain,
                k_speed: self.oracle_speed_gain,
                standstill_gap: self.oracle_standstill_gap,
                time_headway: self.oracle_time_headway,
            },
        }
    }
}

fn linear_population() -> usize {
    64
}

fn is_linear_population(n: &usize) -> bool {
    *n == linear_population()
}

fn linear_elite() -> usize {
    8
}

fn is_linear_elite(n: &usize) -> bool {
    *n == linear_elite()
}

fn linear_episodes() -> usize {
    8
}

fn is_linear_episodes(n: &usize) -> bool {
    *n == linear_episodes()
}

fn linear_spread() -> f64 {
    0.5
}

fn is_linear_spread(x: &f64) -> bool {
    *x == linear_spread()
}

impl NetworkConfig {
    /// Checks that the networks can be trained and the actor deployed.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::BadConfig(m.to_string()));
        if [self.actor_hidden1, self.actor_hidden2, self.critic_hidden1, self.critic_hidden2].contains(&0) {
            return bad("hidden layer widths must be at least 1");
        }
        let layout = self.observation;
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
        if self.action_scale.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !self.action_scale.is_finite() {
            return bad("action_scale must be positive");
        }
        Ok(())
    }

    /// The networks' input width: the observation layout's.
    pub fn obs_dim(&self) -> usize {
        self.observation.width()
    }

    /// The same networks with every hidden layer of the actor and the critics `width` wide.
    pub fn with_hidden(self, width: usize) -> Self {
        NetworkConfig {
            actor_hidden1: width,
            actor_hidden2: width,
            critic_hidden1: width,
            critic_hidden2: width,
            ..self
        }
    }
}

impl SacConfig {
    /// Checks the settings SAC cannot work with.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(Error::BadConfig(m.to_string()));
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
        if self.log_std_min.partial_cmp(&self.log_std_max) != Some(std::cmp::Ordering::Less) {
            return bad("log_std_min must be below log_std_max");
        }
        Ok(())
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
            cfg.engine = Engine::Burn;
        }
        Ok(cfg)
    }

    /// [`TrainConfig::from_run_toml`] of a file.
    pub fn from_run_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::ConfigFile { path: path.into(), message: e.to_string() })?;
        Self::from_run_toml(&text).map_err(|message| Error::ConfigFile { path: path.into(), message })
    }

    /// Reads a TOML file; missing keys keep their defaults.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        Self::from_toml_file_over(path, &TrainConfig::default())
    }

    /// Reads a TOML file over `base`: missing keys keep `base`'s values.
    pub fn from_toml_file_over(path: &Path, base: &TrainConfig) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::ConfigFile { path: path.into(), message: e.to_string() })?;
        Self::from_toml_over(&text, base).map_err(|message| Error::ConfigFile { path: path.into(), message })
    }

    /// Parses TOML text over the defaults.
    pub fn from_toml(text: &str) -> std::result::Result<Self, String> {
        Self::from_toml_over(text, &TrainConfig::default())
    }

    /// Parses TOML text over `base` (the defaults, or a preset): a key the text leaves out keeps
    /// `base`'s value; a key no setting has is refused by name.
    pub fn from_toml_over(text: &str, base: &TrainConfig) -> std::result::Result<Self, String> {
        let over: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        check_keys(&over)?;
        let mut merged = toml::Value::try_from(base).map_err(|e| e.to_string())?;
        merge(&mut merged, toml::Value::Table(file::to_types(over.clone())));
        merged.try_into().map_err(|e: toml::de::Error| {
            // Serde's message for a flattened setting does not name its key: find the setting.
            let alone = |(key, value): (&String, &toml::Value)| {
                let table = toml::Table::from_iter([(key.clone(), value.clone())]);
                // toml names the key of a one-key table's bad value.
                Some(toml::Value::Table(table).try_into::<DaggerConfig>().err()?.to_string())
            };
            let alone_linear = |(key, value): (&String, &toml::Value)| {
                let table = toml::Table::from_iter([(key.clone(), value.clone())]);
                Some(toml::Value::Table(table).try_into::<LinearConfig>().err()?.to_string())
            };
            over.iter()
                .filter(|(k, _)| k.starts_with("dagger_"))
                .find_map(alone)
                .or_else(|| over.iter().filter(|(k, _)| k.starts_with("linear_")).find_map(alone_linear))
                .unwrap_or_else(|| e.to_string())
        })
    }

    /// The TOML text of this configuration: what runs have always written ([`file`]).
    pub fn to_toml(&self) -> String {
        // Through text, not `toml::Value::try_from`: a value holds an `f32` setting as the `f64`
        // nearest it (0.004999999888241291), its text as the shortest decimal (0.005).
        let text = toml::to_string(self).expect("a TrainConfig always serialises");
        let types: toml::Table = toml::from_str(&text).expect("its own TOML parses");
        toml::to_string(&file::from_types(types)).expect("a TOML table always serialises")
    }

    /// Checks every setting.
    pub fn validate(&self) -> Result<()> {
        if self.learner == Learner::Dagger {
            let bad = |m: &str| Err(Error::BadConfig(format!("learner = dagger: {m}")));
            if self.profiles_dir.is_some() {
                return bad("needs generated profiles (the oracle it imitates knows their noise-free lead speed)");
            }
            if self.engine == Engine::Burn {
                return bad("runs on the fused or portable engine");
            }
            if self.dagger.rounds == 0 || self.dagger.epochs == 0 || self.steps < self.dagger.rounds as u64 {
                return bad("dagger_rounds and dagger_epochs must be at least 1, and steps at least dagger_rounds");
            }
            if !(self.dagger.learning_rate > 0.0 && self.dagger.learning_rate.is_finite()) {
                return bad("dagger_learning_rate must be positive");
            }
            if !(self.dagger.jerk_weight >= 0.0 && self.dagger.jerk_weight.is_finite()) {
                return bad("dagger_jerk_weight must be at least 0");
            }
            if !(self.dagger.barrier_gain >= 0.0 && self.dagger.barrier_gain.is_finite()) {
                return bad("dagger_barrier_gain must be at least 0");
            }
            if !(0.0..12.5).contains(&self.dagger.barrier_margin) {
                return bad(
                    "dagger_barrier_margin must lie in [0, 12.5) m (the band inside the safe zone cannot be empty)",
                );
            }
            let (margin, extra) = (self.dagger.barrier_margin, self.dagger.barrier_low_extra);
            if !(extra >= 0.0 && 2.0 * margin + extra < 25.0) {
                return bad(
                    "dagger_barrier_low_extra must be at least 0 and leave the lower band below the upper one \
                     (2·dagger_barrier_margin + dagger_barrier_low_extra < 25 m)",
                );
            }
            if !(0.0..17.5).contains(&self.dagger.gap_spread) {
                return bad("dagger_gap_spread must lie in [0, 17.5) m (an episode starts at a positive gap)");
            }
            if self.dagger.batch_size == 0 {
                return bad("dagger_batch_size must be at least 1");
            }
            if !(self.dagger.adam_epsilon >= 0.0 && self.dagger.adam_epsilon.is_finite()) {
                return bad("dagger_adam_epsilon must be finite and at least 0");
            }
            let law = self.dagger.oracle().cth;
            if ![law.k_gap, law.k_speed, law.standstill_gap, law.time_headway]
                .iter()
                .all(|x| x.is_finite() && *x >= 0.0)
            {
                return bad(
                    "dagger_oracle_gap_gain, _speed_gain, _standstill_gap and _time_headway must be finite and at least 0",
                );
            }
        }
        if self.learner == Learner::Linear {
            let l = &self.linear;
            if l.elite < 2 || l.elite >= l.population || l.episodes == 0 {
                return Err(Error::BadConfig(
                    "learner = linear: linear_elite must lie in [2, linear_population) and linear_episodes be at least 1"
                        .into(),
                ));
            }
            if !(l.spread > 0.0 && l.spread.is_finite()) {
                return Err(Error::BadConfig("learner = linear: linear_spread must be positive".into()));
            }
            if self.network.actor_hidden1 < 2 || self.network.actor_hidden2 < 2 {
                return Err(Error::BadConfig(
                    "learner = linear: the actor that carries the law needs two units in each hidden layer".into(),
                ));
            }
        }
        // Each learner's own settings: a run of another learner refuses them changed, by name.
        let own = [
            (Learner::Sac, self.sac.changed_keys()),
            (Learner::Dagger, self.dagger.changed_keys()),
            (Learner::Linear, self.linear.changed_keys()),
        ];
        for (owner, keys) in own {
            if owner != self.learner && !keys.is_empty() {
                let hint = if (owner, self.learner) == (Learner::Sac, Learner::Dagger) {
                    " (its minibatch and Adam epsilon are dagger_batch_size and dagger_adam_epsilon)"
                } else {
                    ""
                };
                return Err(Error::BadConfig(format!(
                    "{} set, but only learner = {owner} reads them, and this run's learner is {}{hint}",
                    keys.join(", "),
                    self.learner
                )));
            }
        }
        if self.leads == Leads::Broad && self.profiles_dir.is_some() {
            return Err(Error::BadConfig(
                "leads = broad generates its episodes: a profile directory is for leads = paper".into(),
            ));
        }
        if !is_paper_share(&self.paper_share) && self.leads != Leads::PaperAndBroad {
            return Err(Error::BadConfig(format!(
                "paper_share = {} set, but only leads = paper+broad draws between two sources, and this run's leads are {}",
                self.paper_share, self.leads
            )));
        }
        if !(self.paper_share > 0.0 && self.paper_share < 1.0) {
            return Err(Error::BadConfig(format!(
                "paper_share must lie in (0, 1), not {} (leads = paper or broad draw from one source)",
                self.paper_share
            )));
        }
        if self.validate_lead_brake_window != 0 && !self.validate_envelope {
            return Err(Error::BadConfig(format!(
                "validate_lead_brake_window = {} set, but validate_envelope is false (validation drives bare)",
                self.validate_lead_brake_window
            )));
        }
        if self.validate_lead_brake_window > 2 {
            return Err(Error::BadConfig(format!(
                "validate_lead_brake_window must be 0, 1 or 2 steps, not {}",
                self.validate_lead_brake_window
            )));
        }
        if self.select == Select::Best && self.validate_every == 0 {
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
        self.network.validate()?;
        self.sac.validate()
    }
}

/// The TOML file's layout beside the types': the network's keys live in the file's `[sac]`
/// table (the widths first, then SAC's own keys, then the action scale, the observation and the
/// input scaling), as every run has written them; the types keep them in a `network` table.
mod file {
    use super::*;

    /// The network's keys that come before SAC's own in the file's `[sac]` table.
    const WIDTHS: usize = 4;

    fn network_keys() -> Vec<String> {
        NetworkConfig::keys().into_iter().map(|(k, _)| k).collect()
    }

    /// A file's table in the types' layout: the network's keys moved from `[sac]` into `[network]`.
    pub(super) fn to_types(mut table: toml::Table) -> toml::Table {
        let Some(toml::Value::Table(sac)) = table.get_mut("sac") else { return table };
        let network: toml::Table = network_keys().into_iter().filter_map(|k| sac.remove(&k).map(|v| (k, v))).collect();
        if !network.is_empty() {
            table.insert("network".into(), toml::Value::Table(network));
        }
        table
    }

    /// The types' table in the file's layout, its `[sac]` table in the file's order.
    pub(super) fn from_types(mut table: toml::Table) -> toml::Table {
        let take = |t: &mut toml::Table, k: &str| match t.remove(k) {
            Some(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        let (mut network, sac) = (take(&mut table, "network"), take(&mut table, "sac"));
        let keys = network_keys();
        let (widths, rest) = keys.split_at(WIDTHS);
        let mut out = toml::Table::new();
        out.extend(widths.iter().filter_map(|k| network.remove(k).map(|v| (k.clone(), v))));
        out.extend(sac);
        out.extend(rest.iter().filter_map(|k| network.remove(k).map(|v| (k.clone(), v))));
        table.insert("sac".into(), toml::Value::Table(out));
        table
    }

    /// Every key a file may hold, as `key` or `sac.key`.
    pub(super) fn keys() -> Vec<String> {
        TrainConfig::keys().into_iter().map(|(k, _)| k.replace("network.", "sac.")).collect()
    }
}

/// Refuses a key of `table` (a configuration file's) that no setting has, naming it and the keys
/// of its table. (Serde's own refusal of unknown keys does not work beside the flattened DAgger
/// settings.)
fn check_keys(table: &toml::Table) -> std::result::Result<(), String> {
    let keys = file::keys();
    let known = |key: &str| keys.iter().any(|k| k == key);
    let listed = |prefix: &str| {
        let names: Vec<String> = keys
            .iter()
            .filter_map(|k| match prefix {
                "" => (!k.contains('.')).then(|| format!("`{k}`")),
                p => k.strip_prefix(p).map(|k| format!("`{k}`")),
            })
            .collect();
        names.join(", ")
    };
    for (key, value) in table {
        match value.as_table() {
            Some(sub) if key == "sac" => {
                if let Some(k) = sub.keys().find(|k| !known(&format!("sac.{k}"))) {
                    return Err(format!("unknown key `{k}` in [sac]: expected one of {}", listed("sac.")));
                }
            }
            _ if key == "sac" => return Err("`sac` must be a table ([sac])".into()),
            _ if !known(key) => {
                return Err(format!("unknown key `{key}`: expected one of {}, or a [sac] table", listed("")));
            }
            _ => {}
        }
    }
    Ok(())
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
        let flattened = TrainConfig::from_toml("dagger_rounds = \"x\"").unwrap_err();
        assert!(flattened.contains("in `dagger_rounds`"), "{flattened}");
        let in_sac = TrainConfig::from_toml("[sac]\nbogus = 1").unwrap_err();
        assert!(in_sac.starts_with("unknown key `bogus` in [sac]: expected one of `actor_hidden1`"), "{in_sac}");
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
        for key in [
            "observation",
            "normalise_inputs",
            "relative_inputs",
            "validate_every",
            "validate_envelope",
            "validate_lead_brake_window",
            "select",
            "linear_",
            "paper_share",
            "dagger_envelope",
        ] {
            assert!(!text.contains(key), "{key} in\n{text}");
        }
        let mut rich = TrainConfig { validate_every: 5_000, select: Select::Best, ..TrainConfig::default() };
        rich.network.observation = acc_core::observation::Layout::from_name("lead4+prev").unwrap();
        rich.network.normalise_inputs = true;
        rich.network = rich.network.with_hidden(64);
        rich.validate().unwrap();
        assert_eq!(TrainConfig::from_toml(&rich.to_toml()).unwrap(), rich);
        assert_eq!(rich.network.obs_dim(), 7);
        let bad = |c: TrainConfig| c.validate().unwrap_err().to_string();
        assert!(
            bad(TrainConfig { validate_every: 0, ..rich.clone() }).contains("select = best needs validate_every > 0")
        );
        let last = TrainConfig::from_toml("select = \"last\"\n").unwrap_err();
        assert!(last.contains("select `last`: expected one of `final`, `best`"), "{last}");
        let lead9 = TrainConfig::from_toml("[sac]\nobservation = \"lead9\"\n").unwrap_err();
        assert!(lead9.contains("observation `lead9`: bad observation layout"), "{lead9}");
        let mut c = rich;
        c.network = c.network.with_hidden(128);
        assert!(bad(c).contains("an actor 7→128→128→1 cannot be evaluated or deployed"));
    }

    #[test]
    fn every_setting_has_a_flag_with_its_doc_and_default() {
        let cmd = TrainConfig::flags(clap::Command::new("t").allow_negative_numbers(true));
        let keys = TrainConfig::keys();
        assert_eq!(keys.len(), 33 + 8 + 14);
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

    #[test]
    fn the_linear_settings_are_top_level_keys_that_only_the_linear_learner_takes() {
        let c = TrainConfig::from_toml("learner = \"linear\"\nlinear_population = 16\nlinear_elite = 4\n").unwrap();
        assert_eq!((c.learner, c.linear.population, c.linear.elite), (Learner::Linear, 16, 4));
        c.validate().unwrap();
        assert!(
            c.to_toml().contains("learner = \"linear\"\nlinear_population = 16\nlinear_elite = 4\n"),
            "{}",
            c.to_toml()
        );
        assert_eq!(TrainConfig::from_toml(&c.to_toml()).unwrap(), c);
        let bad = TrainConfig::from_toml("linear_elite = \"many\"\n").unwrap_err();
        assert!(bad.contains("linear_elite"), "{bad}");
        let dagger = TrainConfig { learner: Learner::Dagger, ..c.clone() };
        let e = dagger.validate().unwrap_err().to_string();
        assert!(e.contains("linear_population, linear_elite set, but only learner = linear reads them"), "{e}");
        let mut sac_keys = c;
        sac_keys.sac.tau = 0.01;
        let e = sac_keys.validate().unwrap_err().to_string();
        assert!(e.contains("tau set, but only learner = sac reads them, and this run's learner is linear"), "{e}");
    }

    proptest::proptest! {
        #[test]
        fn config_reader_never_panics(text in ".{0,400}", key in "[a-z_]{1,12}", value in "[-0-9a-z.\"]{0,12}") {
            let _ = TrainConfig::from_toml(&text);
            let _ = TrainConfig::from_toml(&format!("{key} = {value}\n[sac]\n{key} = {value}\n"));
        }
    }

    #[test]
    fn the_validation_lead_brake_window_is_for_validation_behind_the_envelope_and_at_most_2() {
        let on = TrainConfig { validate_every: 1_000, validate_envelope: true, ..TrainConfig::default() };
        let two = TrainConfig { validate_lead_brake_window: 2, ..on.clone() };
        two.validate().unwrap();
        assert!(two.to_toml().contains("validate_lead_brake_window = 2\n"), "{}", two.to_toml());
        assert_eq!(TrainConfig::from_toml(&two.to_toml()).unwrap(), two);
        let bad = |c: TrainConfig| c.validate().unwrap_err().to_string();
        let e = bad(TrainConfig { validate_envelope: false, ..two.clone() });
        assert!(e.contains("validate_lead_brake_window = 2 set, but validate_envelope is false"), "{e}");
        let e = bad(TrainConfig { validate_lead_brake_window: 3, ..two });
        assert!(e.contains("validate_lead_brake_window must be 0, 1 or 2 steps, not 3"), "{e}");
    }

    #[test]
    fn the_paper_share_is_for_paper_and_broad_leads_and_lies_strictly_between_0_and_1() {
        let both = TrainConfig { leads: Leads::PaperAndBroad, paper_share: 0.75, ..TrainConfig::default() };
        both.validate().unwrap();
        assert!(both.to_toml().contains("paper_share = 0.75\n"), "{}", both.to_toml());
        assert_eq!(TrainConfig::from_toml(&both.to_toml()).unwrap(), both);
        let bad = |c: TrainConfig| c.validate().unwrap_err().to_string();
        let e = bad(TrainConfig { leads: Leads::Broad, ..both.clone() });
        assert!(e.contains("paper_share = 0.75 set, but only leads = paper+broad"), "{e}");
        for p in [0.0, 1.0, -0.5, f64::NAN] {
            let e = bad(TrainConfig { paper_share: p, ..both.clone() });
            assert!(e.contains("paper_share must lie in (0, 1)"), "{p}: {e}");
        }
    }

    #[test]
    fn a_run_without_an_engine_key_was_trained_by_burn() -> Result<()> {
        assert_eq!(TrainConfig::from_run_toml("seed = 1\n").unwrap().engine, Engine::Burn);
        assert_eq!(TrainConfig::from_toml("seed = 1\n").unwrap().engine, Engine::Fused);
        let fused = TrainConfig::default();
        assert_eq!(TrainConfig::from_run_toml(&fused.to_toml()).unwrap(), fused);
        let bad = TrainConfig::from_toml("engine = \"tch\"\n").unwrap_err();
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
        let (n, s) = (NetworkConfig::default(), SacConfig::default());
        assert_eq!((n.actor_hidden1, n.actor_hidden2, n.critic_hidden1, n.critic_hidden2), (256, 256, 256, 256));
        assert_eq!((s.learning_rate, s.batch_size, s.buffer_size, s.tau, s.gamma), (3e-4, 256, 200_000, 0.005, 0.99));
        assert_eq!((s.learning_starts, s.init_log_ent_coef, s.target_entropy), (100, 0.0, -1.0));
        assert_eq!((s.log_std_min, s.log_std_max, n.action_scale), (-20.0, 2.0, 2.0));
    }
}
