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
    Result, config::TrainConfig, export::InputScaling, progress::Observer, run::profiles_for, schedule::Schedule,
    teacher::Teacher,
};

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
        let schedule = cfg.schedule.clone();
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
            scaling: cfg.network.normalise_inputs.then(|| InputScaling::of(cfg.network.observation)),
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
        let mut window = Window::new(cfg.network.observation);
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
