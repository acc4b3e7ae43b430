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
    export::InputTransform,
    progress::Observer,
    run::profiles_for,
    schedule::Schedule,
    teacher::Teacher,
};

/// Where a run's episodes come from, for SAC's loop and DAgger's collection alike: the schedule
/// (and the adaptive schedule's teacher), the leads (the paper's profiles, or the broad families'
/// episode drawn last), the input transform (when the networks train on relative or scaled inputs) and the last
/// level (for phase messages).
pub(crate) struct EpisodeSource {
    schedule: Schedule,
    leads: Leads,
    teacher: Option<Teacher>,
    last_level: Option<Level>,
    transform: Option<InputTransform>,
}

/// Where the lead speeds come from, and the episode drawn last.
struct Leads {
    /// The paper's profiles (`paper` and `paper+broad` leads).
    profiles: Option<LevelProfiles>,
    /// Whether episodes are drawn from the broad families (`broad` and `paper+broad` leads).
    families: bool,
    /// With both sources, the probability of the paper's profiles (`paper_share`).
    paper_share: f64,
    /// The episode drawn last.
    current: Current,
    /// A family episode's noise-free speeds and the plant's.
    clean: Vec<f32>,
    noisy: Vec<f32>,
}

/// The episode drawn last.
#[derive(Debug, Clone, Copy)]
enum Current {
    /// A chunk of a level's profile.
    Chunk { level: Level, chunk: usize },
    /// The family episode in [`Leads::clean`] and [`Leads::noisy`].
    Family,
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
        let (paper, families) = match cfg.leads {
            config::Leads::Paper => (true, false),
            config::Leads::Broad => (false, true),
            config::Leads::PaperAndBroad => (true, true),
        };
        let leads = Leads {
            profiles: if paper { Some(profiles_for(cfg)?) } else { None },
            families,
            paper_share: cfg.paper_share,
            current: Current::Chunk { level: Level::Easy, chunk: 0 },
            clean: vec![0.0; profile::CHUNK],
            noisy: vec![0.0; profile::CHUNK],
        };
        Ok(EpisodeSource {
            schedule,
            leads,
            teacher,
            last_level: log.last().map(|r| r.level),
            transform: Some(InputTransform::of(&cfg.network)).filter(|t| !t.is_identity()),
        })
    }

    /// Draws the next episode at `step` of `total` from `rng`: the teacher's level or the
    /// schedule's (a random schedule's uniform draw first); with `paper+broad` leads a draw
    /// between the two sources (the paper's profiles with probability `paper_share`); then a
    /// uniformly drawn chunk of the level's profile (paper leads) or a fresh episode of the
    /// level's family, `CHUNK` steps from a seed drawn from `rng` (broad leads). Tells `obs` when
    /// a fixed schedule moves to another level. Returns the level.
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
        let l = &mut self.leads;
        let family = match (&l.profiles, l.families) {
            (Some(_), true) => random::unit_f64(rng) < 1.0 - l.paper_share,
            (_, families) => families,
        };
        match &l.profiles {
            Some(profiles) if !family => {
                let chunk = random::index(rng, profile::chunk_count(profiles.level(level).len()));
                l.current = Current::Chunk { level, chunk };
            }
            _ => {
                let seed = rand_core::Rng::next_u64(rng);
                let f = &acc_host::families::broad(level).family;
                f.episode(&mut random::stream(seed, level.index() as u64), &mut l.clean, &mut l.noisy);
                l.current = Current::Family;
            }
        }
        level
    }

    /// The plant reset on the episode drawn last at the gap `gap` (m; SAC's episodes start at
    /// [`INITIAL_GAP`](acc_core::dynamics::INITIAL_GAP)), and the run's input window after that
    /// first reading.
    pub(crate) fn reset(&self, cfg: &TrainConfig, gap: f32) -> Result<(Env<'_>, Window<f32>)> {
        let l = &self.leads;
        let lead = match (l.current, &l.profiles) {
            (Current::Chunk { level, chunk }, Some(profiles)) => {
                profile::chunk(profiles.level(level), chunk).ok_or(acc_core::Error::EmptyProfile)?
            }
            _ => &l.noisy,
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
        let clean = &self.leads.clean;
        match self.leads.current {
            Current::Chunk { level, chunk } => profile::noise_free(level, chunk * profile::CHUNK + k) as f32,
            Current::Family => clean.get(k).or(clean.last()).copied().unwrap_or(0.0),
        }
    }

    /// The networks' input for the window's newest step: the layout's inputs, transformed when the run
    /// trains on relative or scaled inputs.
    pub(crate) fn inputs(&self, window: &Window<f32>) -> Input<f32> {
        let mut x = window.input();
        if let Some(t) = &self.transform {
            t.apply(&mut x);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{config::Leads as Setting, progress::Silent};

    #[test]
    fn paper_and_broad_leads_draw_from_both_sources_and_the_others_from_one() {
        for (leads, paper_share, families) in [
            (Setting::Paper, 0.5, 0..=0),
            (Setting::Broad, 0.5, 200..=200),
            (Setting::PaperAndBroad, 0.5, 70..=130),
            // three in four from the paper's profiles: 50 family episodes expected, σ ≈ 6
            (Setting::PaperAndBroad, 0.75, 30..=70),
        ] {
            let cfg = TrainConfig { leads, paper_share, schedule: Schedule::Mixed, ..TrainConfig::default() };
            let mut source = EpisodeSource::new(&cfg, &[]).unwrap();
            let mut rng = random::stream(1, 1);
            let n = (0..200)
                .filter(|_| {
                    source.draw(&mut rng, 0, 100, &mut Silent);
                    let family = matches!(source.leads.current, Current::Family);
                    // The plant's lead and the oracle's speed come from the same episode.
                    let (env, _) = source.reset(&cfg, 17.5).unwrap();
                    assert_eq!(env.steps(), 0);
                    if family {
                        assert_eq!(source.noise_free(3), source.leads.clean[3]);
                    }
                    family
                })
                .count();
            assert!(families.contains(&n), "{leads}: {n} family episodes of 200");
        }
    }
}
