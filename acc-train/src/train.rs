//! The training loop: episodes drawn by the schedule, one SAC gradient step per environment
//! step, a log row per episode, validations and checkpoints at episode boundaries, and the
//! exported actor.

use std::path::{Path, PathBuf};

use acc_core::{
    dynamics::{Env, INITIAL_GAP},
    model::Metadata,
    observation::{Input, Window},
    profile::{self, Level},
    random::{self, Gaussian},
};
use acc_host::{
    files,
    profiles::LevelProfiles,
    run_dir::RunDir,
    training_log::{self, LogRow},
};
use burn::tensor::Device;
use indicatif::ProgressBar;
use rand_chacha::ChaCha8Rng;

use crate::{
    Error, Result,
    agent::{Agent, UpdateStats},
    checkpoint::{self, Checkpoint},
    config::{Learner, Select, TrainConfig},
    export::{self, InputScaling},
    replay::{Batch, ReplayBuffer},
    schedule::Schedule,
    state::SacState,
    teacher::Teacher,
    validation::{Validation, ValidationProfiles},
};

/// How an existing run directory is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The directory must not exist (or be empty).
    New,
    /// Remove the run's files and start over.
    Force,
    /// Continue from the newest usable checkpoint, with the run's own `config.toml`.
    Resume,
}

/// Stream numbers of the run's ChaCha8 generators (all seeded from the run seed).
pub(crate) mod stream {
    pub const INIT: u64 = 0;
    pub const ENV: u64 = 1;
    pub const ACT: u64 = 2;
    pub const UPDATE: u64 = 3;
}

/// What a finished run produced.
#[derive(Debug)]
pub struct Outcome {
    /// The run directory.
    pub dir: PathBuf,
    /// The exported policy's bytes (also in `policy.accp`).
    pub policy: Vec<u8>,
    /// The training log.
    pub log: Vec<LogRow>,
    /// The step this invocation started from (0, or the checkpoint's step on resume).
    pub resumed_from: u64,
}

/// Prepares `dir` for `mode` and returns the configuration to run (on resume: the run's own).
pub fn prepare(dir: &Path, cfg: &TrainConfig, mode: Mode) -> Result<TrainConfig> {
    let run = RunDir::new(dir);
    let config_path = run.config();
    let non_empty = std::fs::read_dir(dir).map(|mut d| d.next().is_some()).unwrap_or(false);
    match mode {
        Mode::Resume => {
            if !config_path.exists() {
                return Err(Error::NoCheckpoint(dir.into()));
            }
            let cfg = TrainConfig::from_run_toml_file(&config_path)?;
            cfg.validate()?;
            Ok(cfg)
        }
        Mode::New | Mode::Force => {
            cfg.validate()?;
            if non_empty {
                if mode == Mode::New {
                    return Err(Error::RunExists(dir.into()));
                }
                let files = [run.policy(), run.config(), run.training_log(), run.machine()];
                let validation = [run.policy_final(), run.policy_best(), run.validation()];
                for f in files.into_iter().chain(validation) {
                    let _ = std::fs::remove_file(f);
                }
                let _ = std::fs::remove_dir_all(run.checkpoints());
            }
            files::create_dir(dir)?;
            files::write_atomic(&config_path, cfg.to_toml().as_bytes())?;
            Ok(cfg.clone())
        }
    }
}

/// The run's profiles: from its profile directory, or generated from its profile seed.
pub fn profiles_for(cfg: &TrainConfig) -> Result<LevelProfiles> {
    Ok(LevelProfiles::from_args(cfg.profiles_dir.as_deref().map(Path::new), cfg.profile_seed)?)
}

/// Everything that evolves during a run.
struct State {
    step: u64,
    episode: u64,
    agent: Agent,
    env_rng: ChaCha8Rng,
    act_rng: Gaussian<ChaCha8Rng>,
    update_rng: Gaussian<ChaCha8Rng>,
    buffer: ReplayBuffer,
    log: Vec<LogRow>,
    validation: Validation,
}

impl State {
    fn fresh(cfg: &TrainConfig, device: &Device) -> Result<Self> {
        let sac = SacState::init(&cfg.sac, &mut random::stream(cfg.seed, stream::INIT));
        Ok(State {
            step: 0,
            episode: 0,
            agent: Agent::new(&cfg.sac, sac, cfg.engine()?, device),
            env_rng: random::stream(cfg.seed, stream::ENV),
            act_rng: Gaussian::new(random::stream(cfg.seed, stream::ACT)),
            update_rng: Gaussian::new(random::stream(cfg.seed, stream::UPDATE)),
            buffer: ReplayBuffer::new(cfg.sac.buffer_size, cfg.sac.obs_dim()),
            log: Vec::new(),
            validation: Validation::default(),
        })
    }

    fn checkpoint(&self, cfg: &TrainConfig) -> Checkpoint {
        Checkpoint {
            step: self.step,
            episode: self.episode,
            config_toml: cfg.to_toml(),
            sac: self.agent.state.clone(),
            env_rng: self.env_rng.clone(),
            act_rng: self.act_rng.clone().into_parts(),
            update_rng: self.update_rng.clone().into_parts(),
            buffer: self.buffer.clone(),
            log: self.log.clone(),
            validation: self.validation.clone(),
        }
    }

    /// The state of checkpoint `ck` for the run `cfg`. The engine may differ from the one that
    /// wrote it (the state is engine-neutral); every other setting must be the checkpoint's.
    fn from_checkpoint(cfg: &TrainConfig, device: &Device, ck: Checkpoint, path: &Path) -> Result<Self> {
        let bad = |message: String| Error::BadCheckpoint { path: path.into(), message };
        let written = TrainConfig::from_run_toml(&ck.config_toml).ok();
        if written.map(|w| TrainConfig { engine: cfg.engine.clone(), ..w }).as_ref() != Some(cfg) {
            return Err(bad("its configuration differs from the run's config.toml".into()));
        }
        ck.sac.check_shape(&cfg.sac).map_err(&bad)?;
        if ck.buffer.capacity() != cfg.sac.buffer_size {
            return Err(bad("replay buffer capacity differs from the configuration".into()));
        }
        Ok(State {
            step: ck.step,
            episode: ck.episode,
            agent: Agent::new(&cfg.sac, ck.sac, cfg.engine()?, device),
            env_rng: ck.env_rng,
            act_rng: Gaussian::from_parts(ck.act_rng.0, ck.act_rng.1),
            update_rng: Gaussian::from_parts(ck.update_rng.0, ck.update_rng.1),
            buffer: ck.buffer,
            log: ck.log,
            validation: ck.validation,
        })
    }
}

/// Hooks the loop calls; a progress bar in the binary, nothing in tests.
pub trait Observer {
    /// After every environment step.
    fn on_step(&mut self, _step: u64) {}
    /// After every episode.
    fn on_episode(&mut self, _row: &LogRow) {}
    /// When the schedule moves to another level (deterministic schedules only).
    fn on_phase(&mut self, _step: u64, _level: Level) {}
    /// After a checkpoint is written, and on resume.
    fn message(&mut self, _text: &str) {}
    /// Something the user must see even when quiet (a damaged checkpoint, say).
    fn warn(&mut self, text: &str) {
        eprintln!("warning: {text}");
    }
}

/// An observer that does nothing.
#[derive(Debug, Default)]
pub struct Silent;
impl Observer for Silent {}

/// A progress bar: step, steps/s, ETA, level, recent episode return; and, when asked, plain
/// `progress STEP/TOTAL` lines on stderr for a program that watches the run (the protocol).
#[derive(Debug)]
pub struct Progress {
    /// The bar (hidden when stderr is not a terminal).
    pub bar: ProgressBar,
    recent: std::collections::VecDeque<f64>,
    lines_every: Option<u64>,
    total: u64,
}

/// The prefix of a progress line ([`Progress::with_lines`]): `progress STEP/TOTAL`.
pub const PROGRESS_LINE: &str = "progress ";

/// The last `(step, total)` of the progress lines in `text` (a run's stderr log), if any.
pub fn last_progress(text: &str) -> Option<(u64, u64)> {
    text.lines().rev().find_map(|l| {
        let (s, t) = l.strip_prefix(PROGRESS_LINE)?.split_once('/')?;
        Some((s.trim().parse().ok()?, t.trim().parse().ok()?))
    })
}

impl Progress {
    /// Also prints a `progress STEP/TOTAL` line to stderr every `every` steps (and at the end).
    pub fn with_lines(mut self, every: u64) -> Self {
        self.lines_every = Some(every.max(1));
        self
    }

    /// A bar for `total` steps.
    pub fn new(total: u64, quiet: bool) -> Self {
        let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} steps  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        Progress { bar, recent: Default::default(), lines_every: None, total }
    }
}

impl Observer for Progress {
    fn on_step(&mut self, step: u64) {
        if step.is_multiple_of(50) {
            self.bar.set_position(step);
        }
        if self.lines_every.is_some_and(|n| step.is_multiple_of(n) || step == self.total) {
            eprintln!("{PROGRESS_LINE}{step}/{}", self.total);
        }
    }
    fn on_episode(&mut self, row: &LogRow) {
        self.recent.push_back(row.episode_return);
        if self.recent.len() > 10 {
            self.recent.pop_front();
        }
        let mean = self.recent.iter().sum::<f64>() / self.recent.len() as f64;
        self.bar.set_position(row.step);
        self.bar.set_message(format!("level {}  return(10 ep) {mean:.1}", row.level));
    }
    fn on_phase(&mut self, step: u64, level: Level) {
        self.bar.println(format!("step {step}: phase -> {level}"));
    }
    fn message(&mut self, text: &str) {
        self.bar.println(text);
    }
}

/// Trains `cfg` into `dir`. With [`Mode::Resume`], `cfg` is replaced by the run's own.
///
/// The phases: open the run (its directory, configuration and state, fresh or from the newest
/// checkpoint), record the machine, run episodes until the step budget is spent (validating and
/// checkpointing at episode boundaries), export the policy.
///
/// A run whose learner is `dagger` (its own configuration's, on resume) is trained by
/// [`crate::dagger::train`] instead.
pub fn train(dir: &Path, cfg: &TrainConfig, mode: Mode, device: &Device, obs: &mut dyn Observer) -> Result<Outcome> {
    let cfg = prepare(dir, cfg, mode)?;
    if cfg.learner()? == Learner::Dagger {
        return crate::dagger::train_prepared(dir, &cfg, mode, obs);
    }
    let mut s = open(dir, &cfg, mode, device, obs)?;
    let resumed_from = s.step;
    record_machine(dir, &cfg, resumed_from)?;
    let mut run = Episodes::new(&cfg, &s)?;
    let mut next_checkpoint = (s.step / cfg.checkpoint_every + 1) * cfg.checkpoint_every;
    let validation = (cfg.validate_every > 0).then(ValidationProfiles::default);
    let next_after = |step: u64| (step / cfg.validate_every.max(1) + 1) * cfg.validate_every.max(1);
    let mut next_validation = next_after(s.step);
    while s.step < cfg.steps {
        let row = run.episode(&cfg, &mut s, obs)?;
        obs.on_episode(&row);
        run.source.observe(row.level, row.mean_reward);
        s.log.push(row);
        s.episode += 1;
        if let Some(profiles) = validation.as_ref().filter(|_| s.step >= next_validation && s.step < cfg.steps) {
            validate(dir, &cfg, (s.step, &s.agent.state.actor), &mut s.validation, profiles, obs)?;
            next_validation = next_after(s.step);
        }
        if s.step >= next_checkpoint && s.step < cfg.steps {
            let path = checkpoint::save(dir, &s.checkpoint(&cfg))?;
            training_log::write(&RunDir::new(dir).training_log(), &s.log)?;
            obs.message(&format!("checkpoint {}", path.display()));
            next_checkpoint = (s.step / cfg.checkpoint_every + 1) * cfg.checkpoint_every;
        }
    }
    if let Some(profiles) = &validation {
        validate(dir, &cfg, (s.step, &s.agent.state.actor), &mut s.validation, profiles, obs)?;
    }
    let policy = write_policy(dir, &cfg, (s.step, &s.agent.state.actor), &s.validation, &s.log)?;
    Ok(Outcome { dir: dir.into(), policy, log: s.log, resumed_from })
}

/// Validates the snapshot of `actor` at `step`, keeps it when it is the best so far, and writes
/// validation.csv and policy-best.accp (so an interrupted run already has its best snapshot).
pub(crate) fn validate(
    dir: &Path,
    cfg: &TrainConfig,
    (step, actor): (u64, &[f32]),
    validation: &mut Validation,
    profiles: &ValidationProfiles,
    obs: &mut dyn Observer,
) -> Result<()> {
    let snapshot = snapshot(cfg, step, actor)?;
    let row = validation.record(step, &snapshot, profiles)?;
    obs.message(&format!(
        "validation at step {}: reward {:.4} per step (worst seed {:.4}), {} collision(s), safe zone ≥ {:.2} %",
        row.step, row.reward, row.worst_reward, row.collisions, row.min_safe_zone_pct
    ));
    let run = RunDir::new(dir);
    acc_host::validation_log::write(&run.validation(), &validation.rows)?;
    if let Some((_, best)) = &validation.best {
        files::write_atomic(&run.policy_best(), best)?;
    }
    Ok(())
}

/// The deterministic actor `actor` after `step` steps, as a model file with the run's metadata.
fn snapshot(cfg: &TrainConfig, step: u64, actor: &[f32]) -> Result<Vec<u8>> {
    let weights = export::deployed_weights(actor, &cfg.sac);
    let config_toml = cfg.to_toml();
    let schedule_name = cfg.schedule()?.to_string();
    let meta = Metadata {
        schedule: &schedule_name,
        seed: cfg.seed,
        profile_seed: cfg.profile_seed,
        steps: step,
        config: &config_toml,
    };
    Ok(weights.to_model_bytes(&meta)?)
}

/// The state of the run `cfg` (as [`prepare`] gave it): fresh, or from the newest usable
/// checkpoint on resume (interrupted checkpoint writes removed first).
fn open(dir: &Path, cfg: &TrainConfig, mode: Mode, device: &Device, obs: &mut dyn Observer) -> Result<State> {
    let interrupted = checkpoint::remove_interrupted_writes(dir);
    if interrupted > 0 {
        obs.message(&format!("removed {interrupted} interrupted checkpoint write(s)"));
    }
    let state = match mode {
        Mode::Resume => match checkpoint::load_latest(dir, |w| obs.warn(w))? {
            Some((path, ck)) => {
                obs.message(&format!("resuming from step {}", ck.step));
                State::from_checkpoint(cfg, device, ck, &path)?
            }
            None => {
                obs.message("no checkpoint yet: starting from step 0");
                State::fresh(cfg, device)?
            }
        },
        Mode::New | Mode::Force => State::fresh(cfg, device)?,
    };
    Ok(state)
}

/// Appends to `machine.txt` where this part of the run is computed (results depend on the CPU:
/// docs/SEMANTICS.md §7) and with which engine.
pub(crate) fn record_machine(dir: &Path, cfg: &TrainConfig, from_step: u64) -> Result<()> {
    let record = format!(
        "from step {from_step}: {} ({}), engine {}\n",
        acc_host::machine::cpu_model(),
        acc_host::machine::caches(),
        cfg.engine
    );
    let path = RunDir::new(dir).machine();
    let previous = std::fs::read_to_string(&path).unwrap_or_default();
    Ok(files::write_atomic(&path, format!("{previous}{record}").as_bytes())?)
}

/// Where a run's episodes come from, for SAC's loop and DAgger's collection alike: the schedule
/// (and the adaptive schedule's teacher), the profiles, the input scaling (when the networks train
/// on scaled inputs) and the last level (for phase messages).
pub(crate) struct EpisodeSource {
    schedule: Schedule,
    profiles: LevelProfiles,
    teacher: Option<Teacher>,
    last_level: Option<Level>,
    scaling: Option<InputScaling>,
}

impl EpisodeSource {
    /// The source of the run `cfg` after the episodes of `log` (none for a fresh run; on resume
    /// the adaptive schedule's teacher is rebuilt from them).
    pub(crate) fn new(cfg: &TrainConfig, log: &[LogRow]) -> Result<Self> {
        let schedule = cfg.schedule()?;
        let teacher = (schedule == Schedule::Adaptive).then(|| {
            let mut t = Teacher::new(cfg.teacher_alpha, cfg.teacher_epsilon);
            log.iter().for_each(|r| t.observe(r.level, r.mean_reward));
            t
        });
        Ok(EpisodeSource {
            schedule,
            profiles: profiles_for(cfg)?,
            teacher,
            last_level: log.last().map(|r| r.level),
            scaling: cfg.sac.normalise_inputs.then(|| InputScaling::of(cfg.sac.layout())),
        })
    }

    /// Draws the next episode at `step` of `total` from `rng`: the teacher's level or the
    /// schedule's (a random schedule's uniform draw first), then a uniformly drawn chunk of it.
    /// Tells `obs` when a fixed schedule moves to another level. Returns the level and the
    /// chunk's index.
    pub(crate) fn draw(
        &mut self,
        rng: &mut ChaCha8Rng,
        step: u64,
        total: u64,
        obs: &mut dyn Observer,
    ) -> (Level, usize) {
        let level = match &self.teacher {
            Some(t) => {
                let (u1, u2) = (random::unit_f64(rng), random::unit_f64(rng));
                t.choose(u1, u2)
            }
            None => {
                let uniform = if self.schedule.is_random() { random::unit_f64(rng) } else { 0.0 };
                self.schedule.level_at(step, total, uniform)
            }
        };
        if self.schedule.is_fixed() && self.last_level != Some(level) {
            obs.on_phase(step, level);
        }
        self.last_level = Some(level);
        (level, random::index(rng, profile::chunk_count(self.profiles.level(level).len())))
    }

    /// The plant reset on chunk `chunk` of `level` at the gap `gap` (m; SAC's episodes start at
    /// [`INITIAL_GAP`]), and the run's input window after that first reading.
    pub(crate) fn reset(
        &self,
        cfg: &TrainConfig,
        level: Level,
        chunk: usize,
        gap: f32,
    ) -> Result<(Env<'_>, Window<f32>)> {
        let lead = profile::chunk(self.profiles.level(level), chunk).ok_or(acc_core::Error::EmptyProfile)?;
        let (env, first) = Env::reset_with_gap(lead, gap)?;
        let mut window = Window::new(cfg.sac.layout());
        window.push(first, 0.0);
        Ok((env, window))
    }

    /// The networks' input for the window's newest step: the layout's inputs, scaled when the run
    /// trains on scaled inputs.
    pub(crate) fn inputs(&self, window: &Window<f32>) -> Input<f32> {
        let mut x = window.input();
        if let Some(s) = &self.scaling {
            s.apply(&mut x);
        }
        x
    }

    /// Tells the adaptive schedule's teacher (if any) the mean reward of an episode of `level`.
    pub(crate) fn observe(&mut self, level: Level, mean_reward: f64) {
        if let Some(t) = &mut self.teacher {
            t.observe(level, mean_reward);
        }
    }
}

/// What the episode loop keeps besides the [`State`]: where the episodes come from and the
/// minibatch buffer.
struct Episodes {
    source: EpisodeSource,
    batch: Batch,
}

impl Episodes {
    fn new(cfg: &TrainConfig, s: &State) -> Result<Self> {
        Ok(Episodes { source: EpisodeSource::new(cfg, &s.log)?, batch: Batch::default() })
    }

    /// One episode: a chunk of the level drawn uniformly, an action and (after the warm-up)
    /// the gradient steps per environment step, until the chunk's time limit or the budget.
    fn episode(&mut self, cfg: &TrainConfig, s: &mut State, obs: &mut dyn Observer) -> Result<LogRow> {
        let (level, chunk) = self.source.draw(&mut s.env_rng, s.step, cfg.steps, obs);
        let (mut env, mut window) = self.source.reset(cfg, level, chunk, INITIAL_GAP)?;
        let mut x = self.source.inputs(&window);

        let (mut ret, mut n, mut updates) = (0.0f64, 0u64, 0u64);
        let mut sums = [0.0f64; 3];
        loop {
            let a_unit = if s.step < cfg.sac.learning_starts {
                2.0 * random::unit_f32_of_u64(s.act_rng.rng()) - 1.0
            } else {
                s.agent.act(&x, s.act_rng.sample_f32())
            };
            let st = env.step(cfg.sac.action_scale * a_unit)?;
            window.push(st.observation, st.record.a);
            let next = self.source.inputs(&window);
            s.buffer.push(&x, a_unit, st.reward, &next, false, st.truncated);
            x = next;
            s.step += 1;
            ret += st.reward as f64;
            n += 1;
            if s.step > cfg.sac.learning_starts {
                for _ in 0..cfg.sac.gradient_steps {
                    s.buffer.sample_into(cfg.sac.batch_size, s.update_rng.rng(), &mut self.batch);
                    let UpdateStats { critic_loss, actor_loss, ent_coef, .. } =
                        s.agent.update(&self.batch, &mut s.update_rng);
                    sums[0] += critic_loss as f64;
                    sums[1] += actor_loss as f64;
                    sums[2] += ent_coef as f64;
                    updates += 1;
                }
            }
            obs.on_step(s.step);
            if st.truncated || s.step >= cfg.steps {
                break;
            }
        }
        let mean = |x: f64| (updates > 0).then(|| x / updates as f64);
        Ok(LogRow {
            step: s.step,
            episode: s.episode,
            level,
            episode_return: ret,
            mean_reward: ret / n as f64,
            critic_loss: mean(sums[0]),
            actor_loss: mean(sums[1]),
            ent_coef: mean(sums[2]),
        })
    }
}

/// Writes the training log and `policy.accp`: the final snapshot (of `actor` at `step`), or with
/// `select = best` the best validated one (and, when the run validates, policy-final.accp beside
/// it); returns the bytes of policy.accp.
pub(crate) fn write_policy(
    dir: &Path,
    cfg: &TrainConfig,
    (step, actor): (u64, &[f32]),
    validation: &Validation,
    log: &[LogRow],
) -> Result<Vec<u8>> {
    let run = RunDir::new(dir);
    let last = snapshot(cfg, step, actor)?;
    if cfg.validate_every > 0 {
        files::write_atomic(&run.policy_final(), &last)?;
    }
    let policy = match (cfg.select()?, &validation.best) {
        (Select::Best, Some((_, best))) => best.clone(),
        _ => last,
    };
    training_log::write(&run.training_log(), log)?;
    files::write_atomic(&run.policy(), &policy)?;
    Ok(policy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Engine;

    #[test]
    fn the_adaptive_schedule_tries_every_level_and_resumes_exactly() {
        let device = Device::flex().autodiff();
        let cfg = TrainConfig {
            schedule: "adaptive".into(),
            steps: 1_500,
            checkpoint_every: 500,
            teacher_epsilon: 0.3,
            sac: crate::config::SacConfig { batch_size: 16, ..crate::config::SacConfig::default().with_hidden(8) },
            ..TrainConfig::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let first = train(dir.path(), &cfg, Mode::New, &device, &mut Silent).unwrap();
        let levels: Vec<Level> = first.log.iter().map(|r| r.level).collect();
        assert_eq!(levels[..3], Level::ALL, "the warm-up tries each level once, in order");
        assert!(levels[3..].iter().any(|&l| l != levels[3]), "the teacher never changed its mind: {levels:?}");
        // Resume from the newest checkpoint (mid-run): the teacher is rebuilt from the log.
        let again = train(dir.path(), &cfg, Mode::Resume, &device, &mut Silent).unwrap();
        assert!(again.resumed_from > 0 && again.resumed_from < 1_500);
        assert_eq!(again.policy, first.policy);
        assert_eq!(again.log, first.log);
    }

    #[test]
    fn a_checkpoint_of_either_engine_resumes_in_the_other() {
        let device = Device::flex().autodiff();
        for (first, then) in [(Engine::Fused, Engine::Burn), (Engine::Burn, Engine::Fused)] {
            let cfg = TrainConfig {
                steps: 1_000,
                checkpoint_every: 400,
                engine: first.to_string(),
                sac: crate::config::SacConfig { batch_size: 16, ..crate::config::SacConfig::default().with_hidden(8) },
                ..TrainConfig::default()
            };
            let dir = tempfile::tempdir().unwrap();
            let whole = train(dir.path(), &cfg, Mode::New, &device, &mut Silent).unwrap();
            // The run's config now names the other engine; the checkpoint is the same file.
            let other = TrainConfig { engine: then.to_string(), ..cfg.clone() };
            files::write_atomic(&RunDir::new(dir.path()).config(), other.to_toml().as_bytes()).unwrap();
            let resumed = train(dir.path(), &cfg, Mode::Resume, &device, &mut Silent).unwrap();
            let at = resumed.resumed_from;
            assert!(at > 0 && at < 1_000, "{first} → {then}: resumed from {at}");
            let before = whole.log.iter().take_while(|r| r.step <= at).count();
            assert_eq!(resumed.log[..before], whole.log[..before], "{first} → {then}: the log before the checkpoint");
            assert_eq!(resumed.log.last().unwrap().step, 1_000);
            let machine = std::fs::read_to_string(RunDir::new(dir.path()).machine()).unwrap();
            assert!(machine.contains(&format!("engine {first}")) && machine.contains(&format!("from step {at}: ")));
            assert!(machine.trim_end().ends_with(&format!("engine {then}")), "{machine}");
        }
    }

    /// A small run of a richer layout that validates every 300 steps and deploys the best.
    fn validating(steps: u64) -> TrainConfig {
        let mut sac =
            crate::config::SacConfig { batch_size: 16, ..crate::config::SacConfig::default().with_hidden(16) };
        sac.observation = "lead4+prev".into();
        TrainConfig {
            steps,
            checkpoint_every: 400,
            validate_every: 300,
            select: "best".into(),
            sac,
            ..TrainConfig::default()
        }
    }

    #[test]
    fn a_validating_run_keeps_the_best_snapshot_and_resumes_with_its_history() {
        let device = Device::flex().autodiff();
        let cfg = validating(1_000);
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path());
        let whole = train(dir.path(), &cfg, Mode::New, &device, &mut Silent).unwrap();
        let rows = acc_host::validation_log::read(&run.validation()).unwrap();
        // Every 300 steps at the next episode boundary (100-step episodes), then the end.
        assert_eq!(rows.iter().map(|r| r.step).collect::<Vec<_>>(), [300, 600, 900, 1_000]);
        let best = rows.iter().fold(&rows[0], |b, r| if r.beats(b) { r } else { b });
        let best_bytes = std::fs::read(run.policy_best()).unwrap();
        assert_eq!(acc_core::model::read_header(&best_bytes).unwrap().metadata.steps, best.step);
        assert_eq!(whole.policy, best_bytes, "select = best deploys the best snapshot");
        let last = std::fs::read(run.policy_final()).unwrap();
        let header = acc_core::model::read_header(&last).unwrap();
        assert_eq!(
            (header.metadata.steps, header.observation.to_string(), header.shape.input),
            (1_000, "lead4+prev".into(), 7)
        );
        // The validation is that of the deployed bytes, recomputed here.
        let again = ValidationProfiles::default().validate(best.step, &best_bytes).unwrap();
        assert_eq!(&again, best);
        // Resumed from the newest checkpoint (step 800), the run ends with the same files.
        let again = train(dir.path(), &cfg, Mode::Resume, &device, &mut Silent).unwrap();
        assert_eq!(again.resumed_from, 800);
        assert_eq!(again.policy, whole.policy);
        assert_eq!(acc_host::validation_log::read(&run.validation()).unwrap(), rows);
        assert_eq!(std::fs::read(run.policy_final()).unwrap(), last);
    }

    #[test]
    fn validation_changes_nothing_the_run_trains_and_select_final_keeps_the_last() {
        let device = Device::flex().autodiff();
        let plain = TrainConfig { validate_every: 0, select: "final".into(), ..validating(700) };
        let final_ = TrainConfig { select: "final".into(), ..validating(700) };
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let p = train(a.path(), &plain, Mode::New, &device, &mut Silent).unwrap();
        let v = train(b.path(), &final_, Mode::New, &device, &mut Silent).unwrap();
        assert_eq!(p.log, v.log, "validation drew a number or touched the state");
        assert_eq!(std::fs::read(RunDir::new(b.path()).policy_final()).unwrap(), v.policy);
        assert!(!RunDir::new(a.path()).validation().exists() && !RunDir::new(a.path()).policy_best().exists());
        // The policies differ only in the embedded configuration text.
        let (wa, _) = acc_core::policy::Weights::from_model_bytes(&p.policy).unwrap();
        let (wb, _) = acc_core::policy::Weights::from_model_bytes(&v.policy).unwrap();
        assert_eq!(wa, wb);
    }

    #[test]
    fn a_version_2_checkpoint_resumes_with_an_empty_validation() {
        let device = Device::flex().autodiff();
        let cfg = TrainConfig { validate_every: 0, select: "final".into(), ..validating(900) };
        let dir = tempfile::tempdir().unwrap();
        let whole = train(dir.path(), &cfg, Mode::New, &device, &mut Silent).unwrap();
        // Rewrite the newest checkpoint as version 2: the body without the validation.
        let path = checkpoint::list(dir.path()).remove(0);
        let ck = checkpoint::load(&path).unwrap();
        let mut bytes = b"ACCK".to_vec();
        bytes.extend_from_slice(&2u32.to_le_bytes());
        bytes.extend(postcard::to_stdvec(&ck).unwrap());
        bytes.extend_from_slice(&crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&bytes).to_le_bytes());
        std::fs::write(&path, bytes).unwrap();
        assert_eq!(checkpoint::load(&path).unwrap().validation, Validation::default());
        let again = train(dir.path(), &cfg, Mode::Resume, &device, &mut Silent).unwrap();
        assert_eq!((again.resumed_from, again.policy), (ck.step, whole.policy));
    }

    #[test]
    fn the_last_progress_line_of_a_log_is_found() {
        let log = "warning: x\nprogress 500/2000\nprogress 1000/2000\nprogress 15\ntrained 1000 steps\n";
        assert_eq!(last_progress(log), Some((1000, 2000)));
        assert_eq!(last_progress("no progress here\n"), None);
        assert_eq!(last_progress(""), None);
    }
}
