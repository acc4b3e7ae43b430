//! The `dagger` learner (docs/SEMANTICS.md §7b): the actor imitates the oracle by DAgger (Ross,
//! Gordon & Bagnell, "A Reduction of Imitation Learning and Structured Prediction to No-Regret
//! Online Learning", AISTATS 2011).
//!
//! The oracle ([`acc_core::classical::OracleCth`], the law of the `dagger_oracle_*` settings)
//! knows the noise-free lead speed of the coming step, which no deployed controller does; the
//! actor sees only its observation layout's inputs. The run goes in
//! `dagger_rounds` rounds of `steps / rounds` environment steps each, drawn as SAC's episodes are
//! (the schedule's level, a uniformly drawn chunk of it):
//!
//! 1. **collect**: at every visited state record the actor's input and the oracle's command
//!    there (clamped to the action bound). The oracle drives the first round; the actor drives
//!    every later one, so the states are the ones the actor's own mistakes lead to. With
//!    `dagger_gap_spread > 0` each episode starts at a gap drawn around 17.5 m, so the rare
//!    states far from the set gap (a gap opening towards 30 m) are visited and labelled too.
//!    With `dagger_barrier_gain > 0` the target near the safe zone's edges adds a pull back
//!    inside it (docs/SEMANTICS.md §7b);
//! 2. **fit**: `dagger_epochs` passes over everything collected so far, in minibatches of
//!    `dagger_batch_size` in a fresh random order, each an Adam step on the mean squared error
//!    between the deployed command `action_scale · tanh(mean)` and the oracle's (m²/s⁴);
//! 3. **validate** (when `validate_every > 0` and at least that many steps passed since the
//!    last validation, and after the last round), exactly as a SAC run validates.
//!
//! The actor is [`SacState`]'s (the same initialisation and parameter layout; the log-std head
//! and the critics stay as initialised, unused), so export, validation, selection and the
//! deployed file are the SAC runs' own. The matrix products are the fused engine's kernels.
//! DAgger keeps no checkpoints: a run trains in seconds to minutes, and `--resume` trains it
//! again from step 0, which gives the same bits on the same machine.

use std::path::Path;

use acc_core::{
    dynamics::INITIAL_GAP,
    envelope::{Envelope, Watch},
    random,
    reward::{SAFE_MAX, SAFE_MIN},
};
use acc_host::training_log::{FitRow, LogRow};
use rand_chacha::ChaCha8Rng;

use crate::{
    Result,
    adam::Adam,
    config::{Engine, TrainConfig},
    engines::fused::{
        actor::{ActorPass, Heads},
        dense::Kernel,
    },
    episodes::EpisodeSource,
    layout::ActorLayout,
    progress::Observer,
    run::{self, Mode, Outcome, stream},
    state::{Layouts, SacState},
    validation::{Validation, ValidationProfiles},
};

/// The visited states' inputs and the oracle's commands at them.
#[derive(Debug, Default)]
struct Dataset {
    /// Row-major, `width` values per state (scaled when the run trains on scaled inputs).
    inputs: Vec<f32>,
    /// The target at each state, m/s²: the oracle's command blended with the previous one
    /// (module docs).
    labels: Vec<f32>,
}

/// The actor's regression on the collected states: its forward and backward passes
/// ([`ActorPass`], the fused engine's) on one minibatch at a time, on preallocated buffers.
#[derive(Debug)]
struct Regression {
    kernel: Kernel,
    layout: ActorLayout,
    action_scale: f32,
    /// The minibatch's inputs, column-major `[n × width]`.
    x: Vec<f32>,
    pass: ActorPass,
    dz: Vec<f32>,
    dh2: Vec<f32>,
    dh1: Vec<f32>,
    grad: Vec<f32>,
}

impl Regression {
    fn new(cfg: &TrainConfig, kernel: Kernel) -> Self {
        let layouts = Layouts::of(&cfg.network);
        Regression {
            kernel,
            layout: layouts.actor,
            action_scale: cfg.network.action_scale,
            x: Vec::new(),
            pass: ActorPass::default(),
            dz: Vec::new(),
            dh2: Vec::new(),
            dh1: Vec::new(),
            // Zero everywhere the fit never writes: the log-std head gets no gradient.
            grad: vec![0.0; layouts.actor_net.len()],
        }
    }

    /// Gathers the samples `rows` of `data` into `x` (column-major) and runs the actor's
    /// deterministic path up to the mean head (`pass.mean`).
    fn forward(&mut self, actor: &[f32], data: &Dataset, rows: &[usize]) {
        let (n, l) = (rows.len(), self.layout);
        let width = l.l1.d_in;
        self.x.resize(n * width, 0.0);
        for (k, &r) in rows.iter().enumerate() {
            for (i, &v) in data.inputs[r * width..(r + 1) * width].iter().enumerate() {
                self.x[i * n + k] = v;
            }
        }
        self.pass.resize(n, &l);
        self.pass.forward(self.kernel, actor, &l, &self.x, n, Heads::Mean);
    }

    /// The deterministic command for one input, m/s² (the deployed policy's, before the plant's
    /// clamp).
    fn command(&mut self, actor: &[f32], x: &[f32]) -> f32 {
        let one = Dataset { inputs: x.to_vec(), labels: Vec::new() };
        self.forward(actor, &one, &[0]);
        self.action_scale * libm::tanhf(self.pass.mean[0])
    }

    /// One Adam step on the minibatch `rows`; returns its mean squared error (m²/s⁴).
    fn step(&mut self, actor: &mut [f32], adam: &mut Adam, data: &Dataset, rows: &[usize], lr: f64, eps: f32) -> f64 {
        self.forward(actor, data, rows);
        let (n, l, k) = (rows.len(), self.layout, self.kernel);
        // L = mean (s·tanh z − y)²; ∂L/∂z = 2 (s·tanh z − y) · s (1 − tanh² z) / n.
        self.dz.resize(n, 0.0);
        let mut loss = 0.0f64;
        for ((dz, &z), &r) in self.dz.iter_mut().zip(&self.pass.mean).zip(rows) {
            let t = libm::tanhf(z);
            let err = self.action_scale * t - data.labels[r];
            loss += f64::from(err * err);
            *dz = 2.0 * err * self.action_scale * (1.0 - t * t) / n as f32;
        }
        self.dh2.resize(n * l.l2.d_out, 0.0);
        self.dh1.resize(n * l.l1.d_out.max(l.l2.d_out), 0.0);
        let scratch = (self.dh2.as_mut_slice(), self.dh1.as_mut_slice());
        self.pass.backward(k, actor, &l, &self.x, n, (&self.dz, None), scratch, &mut self.grad);
        adam.step(actor, &self.grad, lr, eps);
        loss / n as f64
    }
}

/// `0..n` in a uniformly random order (Fisher–Yates).
fn shuffled(n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, random::index(rng, i + 1));
    }
    order
}

/// Who drives a collection episode.
enum Driver<'a> {
    /// The oracle (the first round).
    Oracle,
    /// The actor `actor`, through the fit's forward pass.
    Actor(&'a mut Regression, &'a [f32]),
}

/// What collection keeps between episodes: where they come from (SAC's [`EpisodeSource`]) and
/// the `ENV` stream they are drawn from.
struct Collection<'a> {
    cfg: &'a TrainConfig,
    source: EpisodeSource,
    env_rng: ChaCha8Rng,
}

impl<'a> Collection<'a> {
    fn new(cfg: &'a TrainConfig) -> Result<Self> {
        Ok(Collection { cfg, source: EpisodeSource::new(cfg, &[])?, env_rng: random::stream(cfg.seed, stream::ENV) })
    }

    /// One episode (a chunk of the schedule's level, until its end or `round_end`), `driver`
    /// driving: every visited state goes into `data` with the target of the
    /// [module docs](self). Returns the episode's log row (no fit error yet).
    fn episode(
        &mut self,
        step: &mut u64,
        round_end: u64,
        mut driver: Driver<'_>,
        data: &mut Dataset,
        obs: &mut dyn Observer,
    ) -> Result<FitRow> {
        let cfg = self.cfg;
        let level = self.source.draw(&mut self.env_rng, *step, cfg.steps, obs);
        let gap = initial_gap(cfg.dagger.gap_spread, &mut self.env_rng);
        let (mut env, mut window) = self.source.reset(cfg, gap)?;
        let (oracle, mu) = (cfg.dagger.oracle(), cfg.dagger.jerk_weight as f32);
        let barrier = Barrier::of(cfg);
        let mut watch = cfg.dagger.envelope.then(|| Watch::new(Envelope::DEFAULT));
        let (mut ret, mut n, mut a_prev) = (0.0f64, 0u64, 0.0f32);
        loop {
            let x = self.source.inputs(&window);
            // The oracle's command for the step about to be taken, against the episode's
            // noise-free lead speed at that step (acc_core::dynamics::Env).
            let reading = window.reading();
            let label = oracle.accel(reading, self.source.noise_free(env.steps()));
            let label = barrier.pull(label, reading[2]);
            let label = label.clamp(-cfg.network.action_scale, cfg.network.action_scale);
            // (a − a*)² + μ (a − a_prev)² is (1 + μ)(a − target)² plus a constant, for the blend
            // below: the fit regresses on it (Adam does not see the constant factor).
            data.inputs.extend_from_slice(&x);
            data.labels.push((label + mu * a_prev) / (1.0 + mu));
            let a = match &mut driver {
                Driver::Oracle => label,
                Driver::Actor(fit, actor) => fit.command(actor, &x),
            };
            let a = watch.as_mut().map_or(a, |w| w.apply_si(a, &reading));
            let st = env.step(a)?;
            window.push(st.observation, st.record.a);
            a_prev = st.record.a;
            *step += 1;
            ret += f64::from(st.reward);
            n += 1;
            obs.on_step(*step);
            if st.truncated || *step >= round_end {
                break;
            }
        }
        self.source.observe(level, ret / n as f64);
        Ok(FitRow { step: *step, episode: 0, level, episode_return: ret, mean_reward: ret / n as f64, fit_error: None })
    }
}

/// The safe-zone barrier of the fit's targets: beside the oracle's command, a pull of
/// `dagger_barrier_gain` (m/s² per m) towards the safe zone's inside once the gap is within
/// `dagger_barrier_margin` of either edge (5 m, 30 m), the lower band reaching
/// `dagger_barrier_low_extra` further. The oracle's linear law weighs the gap
/// the same everywhere; the reward charges a steep price past either edge, and the actor, which
/// does not know the noise-free lead speed, lags the oracle there.
#[derive(Debug, Clone, Copy)]
struct Barrier {
    /// The gain, m/s² per m of gap past the band.
    gain: f32,
    /// The band's lower edge, m.
    low: f32,
    /// The band's upper edge, m.
    high: f32,
}

impl Barrier {
    /// The barrier of the run `cfg`.
    fn of(cfg: &TrainConfig) -> Self {
        let margin = cfg.dagger.barrier_margin as f32;
        let low = SAFE_MIN + margin + cfg.dagger.barrier_low_extra as f32;
        Barrier { gain: cfg.dagger.barrier_gain as f32, low, high: SAFE_MAX - margin }
    }

    /// `command` (m/s²) with the pull at gap `d` (m) added: `gain·(d − high)` above the band,
    /// `−gain·(low − d)` below it; `command` itself (the same bits) inside it or with no gain.
    fn pull(&self, command: f32, d: f32) -> f32 {
        if self.gain == 0.0 {
            command
        } else if d > self.high {
            command + self.gain * (d - self.high)
        } else if d < self.low {
            command - self.gain * (self.low - d)
        } else {
            command
        }
    }
}

/// A collection episode's initial gap (m): 17.5 m ± `spread`, uniform, drawn from `rng` (the
/// `ENV` stream, after the episode's chunk); exactly 17.5 m with no draw when `spread` is 0, so
/// a run without a spread draws the chunks it always drew.
fn initial_gap(spread: f64, rng: &mut ChaCha8Rng) -> f32 {
    if spread == 0.0 {
        return INITIAL_GAP;
    }
    (f64::from(INITIAL_GAP) + spread * (2.0 * random::unit_f64(rng) - 1.0)) as f32
}

/// `dagger_epochs` passes over `data` in minibatches of `dagger_batch_size`, each pass in a fresh
/// order from `rng`; returns the mean minibatch error (m²/s⁴).
fn refit(
    cfg: &TrainConfig,
    fit: &mut Regression,
    actor: &mut [f32],
    adam: &mut Adam,
    data: &Dataset,
    rng: &mut ChaCha8Rng,
) -> f64 {
    let (mut loss, mut batches) = (0.0f64, 0u64);
    for _ in 0..cfg.dagger.epochs {
        let order = shuffled(data.labels.len(), rng);
        for rows in order.chunks(cfg.dagger.batch_size) {
            loss += fit.step(actor, adam, data, rows, cfg.dagger.learning_rate, cfg.dagger.adam_epsilon);
            batches += 1;
        }
    }
    loss / batches.max(1) as f64
}

/// Trains the run `cfg` (whose learner is `dagger`, its directory prepared by [`run::prepare`]) in
/// `dir`: rounds of collection and refit, validation, export (see the [module docs](self)).
pub fn train(dir: &Path, cfg: &TrainConfig, mode: Mode, obs: &mut dyn Observer) -> Result<Outcome> {
    if mode == Mode::Resume {
        obs.message("a DAgger run keeps no checkpoints: training it again from step 0");
    }
    run::record_machine(dir, cfg, 0)?;
    let kernel = if cfg.engine == Engine::Portable { Kernel::Portable } else { Kernel::Gemm };
    let mut actor = SacState::init_actor(&cfg.network, &mut random::stream(cfg.seed, stream::INIT));
    let mut adam = Adam::new(actor.len());
    let mut update_rng = random::stream(cfg.seed, stream::UPDATE);
    let mut collection = Collection::new(cfg)?;
    let validation_profiles = (cfg.validate_every > 0).then(|| ValidationProfiles::of_run(cfg));
    let mut validation = Validation::default();
    let mut fit = Regression::new(cfg, kernel);
    let mut data = Dataset::default();
    let mut log: Vec<FitRow> = Vec::new();
    let (mut step, mut last_validation) = (0u64, 0u64);
    let rounds = cfg.dagger.rounds as u64;

    for round in 0..rounds {
        let round_end = cfg.steps * (round + 1) / rounds;
        while step < round_end {
            let driver = if round == 0 { Driver::Oracle } else { Driver::Actor(&mut fit, &actor) };
            let row = collection.episode(&mut step, round_end, driver, &mut data, obs)?;
            let row = FitRow { episode: log.len() as u64, ..row };
            obs.on_episode(&LogRow::from(&row));
            log.push(row);
        }
        let error = refit(cfg, &mut fit, &mut actor, &mut adam, &data, &mut update_rng);
        // The round's fit error goes in its last episode's row.
        if let Some(last) = log.last_mut() {
            last.fit_error = Some(error);
        }
        obs.message(&format!(
            "round {}/{rounds}: {} states, fit error {error:.5} (m/s²)²",
            round + 1,
            data.labels.len()
        ));
        if let Some(profiles) = &validation_profiles
            && (round + 1 == rounds || step - last_validation >= cfg.validate_every)
        {
            run::validate(dir, cfg, (step, &actor), &mut validation, profiles, obs)?;
            last_validation = step;
        }
    }
    let policy = run::write_policy(dir, cfg, (step, &actor), &validation, &log)?;
    Ok(Outcome { dir: dir.into(), policy, log: log.iter().map(LogRow::from).collect(), resumed_from: 0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use acc_core::observation::Layout;

    use crate::{
        config::{DaggerConfig, Learner, Select},
        progress::Silent,
        schedule::Schedule,
        train,
    };

    /// `c` with its DAgger settings changed by `f`.
    fn with(c: &TrainConfig, f: impl FnOnce(&mut DaggerConfig)) -> TrainConfig {
        let mut c = c.clone();
        f(&mut c.dagger);
        c
    }

    fn small(steps: u64) -> TrainConfig {
        let mut c = TrainConfig {
            learner: Learner::Dagger,
            schedule: Schedule::Mixed,
            steps,
            dagger: DaggerConfig { rounds: 3, epochs: 4, ..DaggerConfig::default() },
            validate_every: 1,
            select: Select::Best,
            engine: Engine::Portable,
            ..TrainConfig::default()
        };
        c.network = c.network.with_hidden(16);
        c.network.observation = Layout::from_name("filters+prev").unwrap();
        c.network.normalise_inputs = true;
        c.dagger.batch_size = 64;
        c
    }

    #[test]
    fn the_fit_follows_the_gradient_of_the_squared_error() {
        let cfg = small(300);
        let mut fit = Regression::new(&cfg, Kernel::Portable);
        let mut actor = SacState::init_actor(&cfg.network, &mut random::stream(3, 0));
        let width = cfg.network.observation.width();
        let mut rng = random::stream(4, 0);
        let data = Dataset {
            inputs: (0..32 * width).map(|_| random::unit_f32_of_u64(&mut rng) * 2.0 - 1.0).collect(),
            labels: (0..32).map(|i| (i as f32 / 16.0) - 1.0).collect(),
        };
        let rows: Vec<usize> = (0..32).collect();
        let loss = |fit: &mut Regression, actor: &[f32]| {
            fit.forward(actor, &data, &rows);
            let s = fit.action_scale;
            fit.pass
                .mean
                .iter()
                .zip(&data.labels)
                .map(|(&z, &y)| f64::from((s * libm::tanhf(z) - y).powi(2)))
                .sum::<f64>()
                / 32.0
        };
        // The analytic gradient of one weight of each layer against a central difference.
        let mut adam = Adam::new(actor.len());
        let before = actor.clone();
        fit.step(&mut actor, &mut adam, &data, &rows, 0.0, 1e-8);
        assert_eq!(actor, before, "a zero learning rate moves nothing");
        let l = fit.layout;
        for p in [l.l1.w + 3, l.l2.w + 17, l.mean.w + 5, l.mean.b] {
            let h = 1e-2;
            let mut up = actor.clone();
            up[p] += h;
            let mut down = actor.clone();
            down[p] -= h;
            let numeric = (loss(&mut fit, &up) - loss(&mut fit, &down)) / (2.0 * f64::from(h));
            let analytic = f64::from(fit.grad[p]);
            // f32 passes and a finite step: agreement to 1 % (and 1e-4 near zero).
            assert!((numeric - analytic).abs() < 1e-2 * analytic.abs() + 1e-4, "param {p}: {numeric} vs {analytic}");
        }
        assert!(fit.grad[l.log_std.weight()].iter().all(|&g| g == 0.0));
        // And Adam steps lower the loss.
        let start = loss(&mut fit, &actor);
        for _ in 0..200 {
            fit.step(&mut actor, &mut adam, &data, &rows, 1e-2, 1e-8);
        }
        assert!(loss(&mut fit, &actor) < 0.5 * start, "{start}");
    }

    #[test]
    fn a_short_run_imitates_validates_and_deploys_the_best_round() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = small(300);
        let out = train::train(dir.path(), &cfg, Mode::New, &mut Silent).unwrap();
        // Three rounds of 100 steps: one chunk each, a validation after each.
        assert_eq!(out.log.len(), 3);
        assert_eq!(out.log.iter().map(|r| r.step).collect::<Vec<_>>(), [100, 200, 300]);
        let log = acc_host::training_log::read_fit(&acc_host::run_dir::RunDir::new(dir.path()).training_log()).unwrap();
        assert!(log.iter().all(|r| r.fit_error.is_some_and(f64::is_finite)), "{log:?}");
        assert!(out.log.iter().all(|r| r.actor_loss.is_none() && r.critic_loss.is_none()));
        let rows = acc_host::validation_log::read(&acc_host::run_dir::RunDir::new(dir.path()).validation()).unwrap();
        assert_eq!(rows.iter().map(|r| r.step).collect::<Vec<_>>(), [100, 200, 300]);
        let best = acc_host::validation_log::best(&rows).unwrap();
        let header = acc_core::model::read_header(&out.policy).unwrap();
        assert_eq!((header.metadata.steps, header.observation.to_string()), (best.step, "filters+prev".into()));
        // The portable engine gives the same bits again, and resuming trains the same run again.
        let again = train::train(dir.path(), &cfg, Mode::Resume, &mut Silent).unwrap();
        assert_eq!(again.policy, out.policy);
        // Resuming through the dispatcher reads the run's own configuration (a DAgger run), not
        // the one it is handed (the defaults: SAC).
        let resumed = train::train(dir.path(), &TrainConfig::default(), Mode::Resume, &mut Silent).unwrap();
        assert_eq!(resumed.policy, out.policy);
    }

    #[test]
    fn a_run_on_the_broad_families_imitates_and_validates_on_them() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = TrainConfig { leads: crate::config::Leads::Broad, ..small(300) };
        cfg.validate().unwrap();
        assert!(cfg.to_toml().contains("leads = \"broad\""));
        let out = train::train(dir.path(), &cfg, Mode::New, &mut Silent).unwrap();
        // Mixed: each episode's level is drawn; the three rounds' episodes are the families'.
        assert_eq!(out.log.iter().map(|r| r.step).collect::<Vec<_>>(), [100, 200, 300]);
        let rows = acc_host::validation_log::read(&acc_host::run_dir::RunDir::new(dir.path()).validation()).unwrap();
        assert_eq!(rows.len(), 3);
        // The validation is of the families', not the paper's profiles.
        let best = acc_host::validation_log::best(&rows).unwrap();
        let families = ValidationProfiles::of(crate::config::Leads::Broad).validate(best.step, &out.policy).unwrap();
        assert_eq!(&families, best);
        assert_ne!(ValidationProfiles::default().validate(best.step, &out.policy).unwrap(), families);
        let again = train::train(dir.path(), &cfg, Mode::Force, &mut Silent).unwrap();
        assert_eq!(again.policy, out.policy, "the portable engine on the same families: the same bits");
        let sac_on_files = TrainConfig {
            leads: crate::config::Leads::Broad,
            profiles_dir: Some("p".into()),
            ..TrainConfig::default()
        };
        assert!(sac_on_files.validate().unwrap_err().to_string().contains("leads = broad generates its episodes"));
    }

    #[test]
    fn the_filters_fixtures_own_configuration_retrains_it_bit_for_bit() {
        // tests/fixtures/golden-16x16-filters-prev.accp: `acc-train train --seed 0 --actor-hidden
        // 16,16 --critic-hidden 16,16 --learner dagger --observation filters+prev
        // --normalise-inputs true --dagger-jerk-weight 1 --schedule mixed --steps 3600 --engine
        // portable` (a release build). The portable engine gives the same bits in any build.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures/golden-16x16-filters-prev.accp");
        let fixture = std::fs::read(path).unwrap();
        let header = acc_core::model::read_header(&fixture).unwrap();
        let cfg = TrainConfig::from_toml(header.metadata.config).unwrap();
        assert_eq!((cfg.learner, cfg.engine), (Learner::Dagger, Engine::Portable));
        let dir = tempfile::tempdir().unwrap();
        let out = train::train(dir.path(), &cfg, Mode::New, &mut Silent).unwrap();
        assert!(out.policy == fixture, "the retrained policy differs from the fixture");
    }

    #[test]
    fn dagger_refuses_what_it_cannot_imitate() {
        let bad = |c: TrainConfig| c.validate().unwrap_err().to_string();
        let c = small(300);
        assert!(c.validate().is_ok());
        assert!(bad(TrainConfig { profiles_dir: Some("p".into()), ..c.clone() }).contains("generated profiles"));
        assert!(bad(TrainConfig { engine: Engine::Burn, ..c.clone() }).contains("fused or portable"));
        assert!(bad(with(&c, |d| d.rounds = 0)).contains("at least 1"));
        assert!(bad(with(&c, |d| d.barrier_gain = -0.1)).contains("dagger_barrier_gain"));
        assert!(bad(with(&c, |d| d.barrier_margin = 12.5)).contains("dagger_barrier_margin"));
        for extra in [-1.0, 19.0, f64::NAN] {
            assert!(bad(with(&c, |d| d.barrier_low_extra = extra)).contains("dagger_barrier_low_extra"));
        }
        for spread in [17.5, -1.0, f64::NAN] {
            assert!(bad(with(&c, |d| d.gap_spread = spread)).contains("dagger_gap_spread"));
        }
        let ppo = TrainConfig::from_toml("learner = \"ppo\"\n").unwrap_err();
        assert!(ppo.contains("learner `ppo`: expected one of `sac`, `dagger`"), "{ppo}");
        // A DAgger setting on a SAC run is a mistake, named; at their defaults they are absent.
        let sac = TrainConfig { learner: Learner::Sac, ..c };
        assert_eq!(
            bad(sac.clone()),
            "bad configuration: dagger_rounds, dagger_epochs, dagger_batch_size set, but only learner = dagger reads \
             them, and this run's learner is sac"
        );
        // And a SAC setting on a DAgger run: its own minibatch is dagger_batch_size.
        let mut fast = small(300);
        fast.sac.learning_rate = 1e-3;
        fast.sac.batch_size = 64;
        assert!(bad(fast).contains(
            "learning_rate, batch_size set, but only learner = sac reads them, and this run's learner is dagger"
        ));
        let only_the_barrier = with(&sac, |d| *d = DaggerConfig { barrier_gain: 0.3, ..DaggerConfig::default() });
        assert!(bad(only_the_barrier).contains(": dagger_barrier_gain set, but only learner = dagger"));
        assert!(TrainConfig::default().validate().is_ok());
    }

    #[test]
    fn the_barrier_pulls_back_inside_the_band_and_leaves_the_command_alone_within_it() {
        let cfg = with(&small(300), |d| (d.barrier_gain, d.barrier_margin) = (0.5, 3.0));
        let b = Barrier::of(&cfg);
        assert_eq!((b.low, b.high), (8.0, 27.0));
        for d in [8.0, 17.5, 27.0] {
            assert_eq!(b.pull(-0.0f32, d).to_bits(), (-0.0f32).to_bits(), "inside the band at {d} m");
        }
        assert_eq!(b.pull(0.25, 29.0), 0.25 + 0.5 * 2.0);
        assert_eq!(b.pull(0.25, 4.0), 0.25 - 0.5 * 4.0);
        // The lower band reaching further: its pull starts 5 m higher, the upper one unmoved.
        let low = Barrier::of(&with(&cfg, |d| d.barrier_low_extra = 5.0));
        assert_eq!((low.low, low.high), (13.0, 27.0));
        assert_eq!(low.pull(0.25, 12.0), 0.25 - 0.5 * 1.0);
        let off = Barrier::of(&small(300));
        assert_eq!(off.pull(-0.0, 40.0).to_bits(), (-0.0f32).to_bits(), "no gain: the oracle's command, bit for bit");
    }

    #[test]
    fn collection_behind_the_envelope_visits_the_states_after_its_interventions() {
        // Episodes starting as close as 0.5 m: behind the envelope the oracle's commands are
        // lowered where it would close in too fast, so the same draws visit other states, each
        // labelled with the oracle's own command; without it they are as they always were.
        let collect = |envelope: bool| {
            let cfg = with(&small(300), |d| (d.gap_spread, d.envelope) = (17.0, envelope));
            let mut c = Collection::new(&cfg).unwrap();
            let (mut data, mut step) = (Dataset::default(), 0);
            while step < 300 {
                c.episode(&mut step, 300, Driver::Oracle, &mut data, &mut Silent).unwrap();
            }
            data
        };
        let (bare, behind) = (collect(false), collect(true));
        assert_eq!(bare.labels.len(), behind.labels.len());
        assert_eq!(bare.inputs[..7], behind.inputs[..7], "the same first state");
        assert_ne!(bare.inputs, behind.inputs, "the envelope intervened");
        assert_eq!(collect(false).inputs, bare.inputs);
    }

    #[test]
    fn collection_episodes_start_within_the_gap_spread_and_without_one_draw_nothing() {
        use rand_core::Rng;
        let mut rng = random::stream(5, stream::ENV);
        let mut untouched = rng.clone();
        assert_eq!(initial_gap(0.0, &mut rng), INITIAL_GAP);
        assert_eq!(rng.next_u64(), untouched.next_u64(), "no spread, no draw: the chunk draws stay as they were");
        let gaps: Vec<f32> = (0..1000).map(|_| initial_gap(15.0, &mut rng)).collect();
        assert!(gaps.iter().all(|g| (2.5..=32.5).contains(g)));
        // Both ends of the interval are reached (uniform: 1000 draws land within 0.5 m of each).
        assert!(gaps.iter().any(|&g| g < 3.0) && gaps.iter().any(|&g| g > 32.0));
    }
}
