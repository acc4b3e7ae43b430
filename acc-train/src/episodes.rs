//! Where a run's episodes come from, for SAC's loop and DAgger's collection alike.

use acc_core::{
    dynamics::Env,
    observation::{Input, Window},
    profile::{self, Level},
    random,
};
use acc_host::{profiles::LevelProfiles, training_log::LogRow};
use rand_chacha::ChaCha8Rng;

use crate::{
    Result,
    config::{self, TrainConfig},
    export::InputScaling,
    progress::Observer,
    run::profiles_for,
    schedule::Schedule,
    teacher::Teacher,
};

/// Where a run's episodes come from, for SAC's loop and DAgger's collection alike: the schedule
/// (and the adaptive schedule's teacher), the leads (the paper's profiles, or the broad families'
/// episode drawn last), the input scaling (when the networks train on scaled inputs) and the last
/// level (for phase messages).
pub(crate) struct EpisodeSource {
    schedule: Schedule,
    leads: Leads,
    teacher: Option<Teacher>,
    last_level: Option<Level>,
    scaling: Option<InputScaling>,
}

/// Where the lead speeds come from, and the episode drawn last.
enum Leads {
    /// The paper's profiles: the level and chunk drawn last.
    Paper { profiles: LevelProfiles, level: Level, chunk: usize },
    /// The broad families: the episode drawn last, its noise-free speeds and the plant's.
    Broad { clean: Vec<f32>, noisy: Vec<f32> },
}

impl EpisodeSource {
    /// The source of the run `cfg` after the episodes of `log` (none for a fresh run; on resume
    /// the adaptive schedule's teacher is rebuilt from them).
    pub(crate) fn new(cfg: &TrainConfig, log: &[LogRow]) -> Result<Self> {
        let schedule = cfg.schedule.clone();
        let teacher = (schedule == Schedule::Adaptive).then(|| {
            let mut t = Teacher::new(cfg.teacher_alpha, cfg.teacher_epsilon);
            log.iter().for_each(|r| t.observe(r.level, r.mean_reward));
            t
        });
        let leads = match cfg.leads {
            config::Leads::Paper => Leads::Paper { profiles: profiles_for(cfg)?, level: Level::Easy, chunk: 0 },
            config::Leads::Broad => Leads::Broad { clean: vec![0.0; profile::CHUNK], noisy: vec![0.0; profile::CHUNK] },
        };
        Ok(EpisodeSource {
            schedule,
            leads,
            teacher,
            last_level: log.last().map(|r| r.level),
            scaling: cfg.network.normalise_inputs.then(|| InputScaling::of(cfg.network.observation)),
        })
    }

    /// Draws the next episode at `step` of `total` from `rng`: the teacher's level or the
    /// schedule's (a random schedule's uniform draw first), then a uniformly drawn chunk of the
    /// level's profile (paper leads) or a fresh episode of the level's family, `CHUNK` steps from
    /// a seed drawn from `rng` (broad leads). Tells `obs` when a fixed schedule moves to another
    /// level. Returns the level.
    pub(crate) fn draw(&mut self, rng: &mut ChaCha8Rng, step: u64, total: u64, obs: &mut dyn Observer) -> Level {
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
        match &mut self.leads {
            Leads::Paper { profiles, level: l, chunk } => {
                (*l, *chunk) = (level, random::index(rng, profile::chunk_count(profiles.level(level).len())));
            }
            Leads::Broad { clean, noisy } => {
                let seed = rand_core::Rng::next_u64(rng);
                let family = &acc_host::families::broad(level).family;
                family.episode(&mut random::stream(seed, level.index() as u64), clean, noisy);
            }
        }
        level
    }

    /// The plant reset on the episode drawn last at the gap `gap` (m; SAC's episodes start at
    /// [`INITIAL_GAP`](acc_core::dynamics::INITIAL_GAP)), and the run's input window after that
    /// first reading.
    pub(crate) fn reset(&self, cfg: &TrainConfig, gap: f32) -> Result<(Env<'_>, Window<f32>)> {
        let lead = match &self.leads {
            Leads::Paper { profiles, level, chunk } => {
                profile::chunk(profiles.level(*level), *chunk).ok_or(acc_core::Error::EmptyProfile)?
            }
            Leads::Broad { noisy, .. } => noisy,
        };
        let (env, first) = Env::reset_with_gap(lead, gap)?;
        let mut window = Window::new(cfg.network.observation);
        window.push(first, 0.0);
        Ok((env, window))
    }

    /// The noise-free lead speed (m/s) at step `k` of the episode drawn last: the formula's for
    /// the paper's generated profiles (their level and the chunk's offset), the family's for
    /// broad leads (the last one past the end).
    pub(crate) fn noise_free(&self, k: usize) -> f32 {
        match &self.leads {
            Leads::Paper { level, chunk, .. } => profile::noise_free(*level, chunk * profile::CHUNK + k) as f32,
            Leads::Broad { clean, .. } => clean.get(k).or(clean.last()).copied().unwrap_or(0.0),
        }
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
