//! The `sac` learner: episodes drawn by the schedule, one SAC gradient step per environment step
//! ([`crate::agent::Agent::update`]), a log row per episode, validations and checkpoints at
//! episode boundaries, and the exported actor.

use std::path::Path;

use acc_core::{
    dynamics::INITIAL_GAP,
    random::{self, Gaussian},
};
use acc_host::{
    run_dir::RunDir,
    training_log::{self, LogRow},
};
use rand_chacha::ChaCha8Rng;

use crate::{
    Error, Result,
    agent::{Agent, UpdateStats},
    checkpoint::{self, Checkpoint},
    config::TrainConfig,
    episodes::EpisodeSource,
    progress::Observer,
    replay::{Batch, ReplayBuffer},
    run::{self, Mode, Outcome, stream},
    state::SacState,
    validation::{Validation, ValidationProfiles},
};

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
    fn fresh(cfg: &TrainConfig) -> Result<Self> {
        let sac = SacState::init(&cfg.network, &cfg.sac, &mut random::stream(cfg.seed, stream::INIT));
        Ok(State {
            step: 0,
            episode: 0,
            agent: Agent::new(&cfg.network, &cfg.sac, sac, cfg.engine),
            env_rng: random::stream(cfg.seed, stream::ENV),
            act_rng: Gaussian::new(random::stream(cfg.seed, stream::ACT)),
            update_rng: Gaussian::new(random::stream(cfg.seed, stream::UPDATE)),
            buffer: ReplayBuffer::new(cfg.sac.buffer_size, cfg.network.obs_dim()),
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
    fn from_checkpoint(cfg: &TrainConfig, ck: Checkpoint, path: &Path) -> Result<Self> {
        let bad = |message: String| Error::BadCheckpoint { path: path.into(), message };
        let written = TrainConfig::from_run_toml(&ck.config_toml).ok();
        if written.map(|w| TrainConfig { engine: cfg.engine, ..w }).as_ref() != Some(cfg) {
            return Err(bad("its configuration differs from the run's config.toml".into()));
        }
        ck.sac.check_shape(&cfg.network).map_err(&bad)?;
        if ck.buffer.capacity() != cfg.sac.buffer_size {
            return Err(bad("replay buffer capacity differs from the configuration".into()));
        }
        Ok(State {
            step: ck.step,
            episode: ck.episode,
            agent: Agent::new(&cfg.network, &cfg.sac, ck.sac, cfg.engine),
            env_rng: ck.env_rng,
            act_rng: Gaussian::from_parts(ck.act_rng.0, ck.act_rng.1),
            update_rng: Gaussian::from_parts(ck.update_rng.0, ck.update_rng.1),
            buffer: ck.buffer,
            log: ck.log,
            validation: ck.validation,
        })
    }
}

/// Trains the run `cfg` (whose learner is `sac`, its directory prepared by [`run::prepare`]) in
/// `dir`: open its state (fresh, or from the newest checkpoint on resume), record the machine,
/// run episodes until the step budget is spent (validating and checkpointing at episode
/// boundaries), export the policy.
pub fn train(dir: &Path, cfg: &TrainConfig, mode: Mode, obs: &mut dyn Observer) -> Result<Outcome> {
    let cfg = cfg.clone();
    let mut s = open(dir, &cfg, mode, obs)?;
    let resumed_from = s.step;
    run::record_machine(dir, &cfg, resumed_from)?;
    let mut run = Episodes::new(&cfg, &s)?;
    let mut next_checkpoint = (s.step / cfg.checkpoint_every + 1) * cfg.checkpoint_every;
    let validation = (cfg.validate_every > 0).then(|| ValidationProfiles::of_run(&cfg));
    let next_after = |step: u64| (step / cfg.validate_every.max(1) + 1) * cfg.validate_every.max(1);
    let mut next_validation = next_after(s.step);
    while s.step < cfg.steps {
        let row = run.episode(&cfg, &mut s, obs)?;
        obs.on_episode(&row);
        run.source.observe(row.level, row.mean_reward);
        s.log.push(row);
        s.episode += 1;
        if let Some(profiles) = validation.as_ref().filter(|_| s.step >= next_validation && s.step < cfg.steps) {
            run::validate(dir, &cfg, (s.step, &s.agent.state.actor), &mut s.validation, profiles, obs)?;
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
        run::validate(dir, &cfg, (s.step, &s.agent.state.actor), &mut s.validation, profiles, obs)?;
    }
    let policy = run::write_policy(dir, &cfg, (s.step, &s.agent.state.actor), &s.validation, &s.log)?;
    Ok(Outcome { dir: dir.into(), policy, log: s.log, resumed_from })
}

/// The state of the run `cfg` (as [`prepare`] gave it): fresh, or from the newest usable
/// checkpoint on resume (interrupted checkpoint writes removed first).
fn open(dir: &Path, cfg: &TrainConfig, mode: Mode, obs: &mut dyn Observer) -> Result<State> {
    let interrupted = checkpoint::remove_interrupted_writes(dir);
    if interrupted > 0 {
        obs.message(&format!("removed {interrupted} interrupted checkpoint write(s)"));
    }
    let state = match mode {
        Mode::Resume => match checkpoint::load_latest(dir, |w| obs.warn(w))? {
            Some((path, ck)) => {
                obs.message(&format!("resuming from step {}", ck.step));
                State::from_checkpoint(cfg, ck, &path)?
            }
            None => {
                obs.message("no checkpoint yet: starting from step 0");
                State::fresh(cfg)?
            }
        },
        Mode::New | Mode::Force => State::fresh(cfg)?,
    };
    Ok(state)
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
        let level = self.source.draw(&mut s.env_rng, s.step, cfg.steps, obs);
        let (mut env, mut window) = self.source.reset(cfg, INITIAL_GAP)?;
        let mut x = self.source.inputs(&window);

        let (mut ret, mut n, mut updates) = (0.0f64, 0u64, 0u64);
        let mut sums = [0.0f64; 3];
        loop {
            let a_unit = if s.step < cfg.sac.learning_starts {
                2.0 * random::unit_f32_of_u64(s.act_rng.rng()) - 1.0
            } else {
                s.agent.act(&x, s.act_rng.sample_f32())
            };
            let st = env.step(cfg.network.action_scale * a_unit)?;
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

#[cfg(test)]
mod tests {
    use acc_core::profile::Level;
    use acc_host::files;

    use super::*;
    use crate::{
        config::{Engine, Select},
        progress::Silent,
        train::train,
    };

    #[test]
    fn the_adaptive_schedule_tries_every_level_and_resumes_exactly() {
        let cfg = TrainConfig {
            schedule: crate::schedule::Schedule::Adaptive,
            steps: 1_500,
            checkpoint_every: 500,
            teacher_epsilon: 0.3,
            network: crate::config::NetworkConfig::default().with_hidden(8),
            sac: crate::config::SacConfig { batch_size: 16, ..crate::config::SacConfig::default() },
            ..TrainConfig::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let first = train(dir.path(), &cfg, Mode::New, &mut Silent).unwrap();
        let levels: Vec<Level> = first.log.iter().map(|r| r.level).collect();
        assert_eq!(levels[..3], Level::ALL, "the warm-up tries each level once, in order");
        assert!(levels[3..].iter().any(|&l| l != levels[3]), "the teacher never changed its mind: {levels:?}");
        // Resume from the newest checkpoint (mid-run): the teacher is rebuilt from the log.
        let again = train(dir.path(), &cfg, Mode::Resume, &mut Silent).unwrap();
        assert!(again.resumed_from > 0 && again.resumed_from < 1_500);
        assert_eq!(again.policy, first.policy);
        assert_eq!(again.log, first.log);
    }

    #[test]
    fn a_checkpoint_of_either_engine_resumes_in_the_other() {
        for (first, then) in [(Engine::Fused, Engine::Burn), (Engine::Burn, Engine::Fused)] {
            let cfg = TrainConfig {
                steps: 1_000,
                checkpoint_every: 400,
                engine: first,
                network: crate::config::NetworkConfig::default().with_hidden(8),
                sac: crate::config::SacConfig { batch_size: 16, ..crate::config::SacConfig::default() },
                ..TrainConfig::default()
            };
            let dir = tempfile::tempdir().unwrap();
            let whole = train(dir.path(), &cfg, Mode::New, &mut Silent).unwrap();
            // The run's config now names the other engine; the checkpoint is the same file.
            let other = TrainConfig { engine: then, ..cfg.clone() };
            files::write_atomic(&RunDir::new(dir.path()).config(), other.to_toml().as_bytes()).unwrap();
            let resumed = train(dir.path(), &cfg, Mode::Resume, &mut Silent).unwrap();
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
        let mut network = crate::config::NetworkConfig::default().with_hidden(16);
        network.observation = acc_core::observation::Layout::from_name("lead4+prev").unwrap();
        TrainConfig {
            steps,
            checkpoint_every: 400,
            validate_every: 300,
            select: Select::Best,
            network,
            sac: crate::config::SacConfig { batch_size: 16, ..crate::config::SacConfig::default() },
            ..TrainConfig::default()
        }
    }

    #[test]
    fn a_validating_run_keeps_the_best_snapshot_and_resumes_with_its_history() {
        let cfg = validating(1_000);
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path());
        let whole = train(dir.path(), &cfg, Mode::New, &mut Silent).unwrap();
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
        let again = train(dir.path(), &cfg, Mode::Resume, &mut Silent).unwrap();
        assert_eq!(again.resumed_from, 800);
        assert_eq!(again.policy, whole.policy);
        assert_eq!(acc_host::validation_log::read(&run.validation()).unwrap(), rows);
        assert_eq!(std::fs::read(run.policy_final()).unwrap(), last);
    }

    #[test]
    fn validation_changes_nothing_the_run_trains_and_select_final_keeps_the_last() {
        let plain = TrainConfig { validate_every: 0, select: Select::Final, ..validating(700) };
        let final_ = TrainConfig { select: Select::Final, ..validating(700) };
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let p = train(a.path(), &plain, Mode::New, &mut Silent).unwrap();
        let v = train(b.path(), &final_, Mode::New, &mut Silent).unwrap();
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
        let cfg = TrainConfig { validate_every: 0, select: Select::Final, ..validating(900) };
        let dir = tempfile::tempdir().unwrap();
        let whole = train(dir.path(), &cfg, Mode::New, &mut Silent).unwrap();
        // Rewrite the newest checkpoint as version 2: the body without the validation.
        let path = checkpoint::list(dir.path()).remove(0);
        let ck = checkpoint::load(&path).unwrap();
        let mut bytes = b"ACCK".to_vec();
        bytes.extend_from_slice(&2u32.to_le_bytes());
        bytes.extend(postcard::to_stdvec(&ck).unwrap());
        bytes.extend_from_slice(&crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&bytes).to_le_bytes());
        std::fs::write(&path, bytes).unwrap();
        assert_eq!(checkpoint::load(&path).unwrap().validation, Validation::default());
        let again = train(dir.path(), &cfg, Mode::Resume, &mut Silent).unwrap();
        assert_eq!((again.resumed_from, again.policy), (ck.step, whole.policy));
    }
}
