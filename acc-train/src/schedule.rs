//! Training schedules (docs/SEMANTICS.md §6): which level an episode trains on, chosen at its reset from
//! the global step count `s`.
//!
//! | schedule | `s < T/3` | `T/3 ≤ s < 2T/3` | `s ≥ 2T/3` |
//! |---|---|---|---|
//! | `curriculum` | easy | medium | difficult |
//! | `anti` | difficult | medium | easy |
//! | `baseline` | difficult | difficult | difficult |
//!
//! With the paper's budget `T = 100,000` the boundaries are 33,333 and 66,666 (`⌊T/3⌋`,
//! `⌊2T/3⌋`). Beyond the paper: `mixed` draws each episode's level uniformly, `adaptive` lets a
//! teacher pick it from the student's learning progress ([`crate::teacher`]), and a phase list
//! `easy:0.2,medium:0.3,difficult:0.5` gives each level a fraction of the budget in order.

use std::fmt;
use std::str::FromStr;

use acc_core::profile::Level;
use acc_host::schedule_names as names;

use crate::Error;

/// One phase of a phase list: a level and its share of the step budget.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// The level trained in this phase.
    pub level: Level,
    /// The share of the total step budget, in `(0, 1]`.
    pub fraction: f64,
}

/// A training schedule.
#[derive(Debug, Clone, PartialEq)]
pub enum Schedule {
    /// Easy, then medium, then difficult, a third of the budget each.
    Curriculum,
    /// Difficult, then medium, then easy.
    Anti,
    /// Difficult throughout.
    Baseline,
    /// Each episode's level drawn uniformly over the three.
    Mixed,
    /// Each episode's level chosen by a Teacher-Student Curriculum Learning bandit
    /// ([`crate::teacher::Teacher`]) from the scores of the episodes so far.
    Adaptive,
    /// A user-defined list of phases whose fractions sum to 1.
    Phases(Vec<Phase>),
}

impl Schedule {
    /// The level of an episode that starts at global step `step` of a `total`-step run.
    /// `uniform` is a draw in `[0, 1)`, used only by [`Schedule::Mixed`]. For
    /// [`Schedule::Adaptive`] the level depends on the episodes so far, which only the training
    /// loop knows: it asks the teacher instead, and this gives the teacher's first choice (easy).
    pub fn level_at(&self, step: u64, total: u64, uniform: f64) -> Level {
        use Level::*;
        let third = |k: u64| (total as u128 * k as u128 / 3) as u64;
        let phase = if step < third(1) {
            0
        } else if step < third(2) {
            1
        } else {
            2
        };
        match self {
            Schedule::Curriculum => [Easy, Medium, Difficult][phase],
            Schedule::Anti => [Difficult, Medium, Easy][phase],
            Schedule::Baseline => Difficult,
            Schedule::Adaptive => Easy,
            Schedule::Mixed => Level::ALL[((uniform * 3.0) as usize).min(2)],
            Schedule::Phases(phases) => {
                let mut end = 0.0;
                for p in phases {
                    end += p.fraction * total as f64;
                    if (step as f64) < end {
                        return p.level;
                    }
                }
                phases.last().map_or(Difficult, |p| p.level)
            }
        }
    }

    /// Whether this schedule needs the uniform draw (so the RNG stream is only consumed when it does).
    pub fn is_random(&self) -> bool {
        matches!(self, Schedule::Mixed)
    }

    /// Whether the level sequence is fixed in advance by the step count (so phase changes can
    /// be announced): not for `mixed` and `adaptive`.
    pub fn is_fixed(&self) -> bool {
        !matches!(self, Schedule::Mixed | Schedule::Adaptive)
    }
}

impl FromStr for Schedule {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            names::CURRICULUM => return Ok(Schedule::Curriculum),
            names::ANTI | "anti-curriculum" => return Ok(Schedule::Anti),
            names::BASELINE => return Ok(Schedule::Baseline),
            names::MIXED => return Ok(Schedule::Mixed),
            names::ADAPTIVE => return Ok(Schedule::Adaptive),
            _ => {}
        }
        if !s.contains(':') {
            return Err(Error::BadSchedule(format!(
                "unknown schedule `{s}`: expected curriculum, anti, baseline, mixed, adaptive or a phase list like easy:0.2,medium:0.3,difficult:0.5"
            )));
        }
        let mut phases = Vec::new();
        for part in s.split(',') {
            let (level, fraction) = part
                .split_once(':')
                .ok_or_else(|| Error::BadSchedule(format!("phase `{part}` is not LEVEL:FRACTION")))?;
            let level = Level::from_name(level.trim()).ok_or_else(|| {
                Error::BadSchedule(format!("unknown level `{level}` in phase `{part}` (easy, medium or difficult)"))
            })?;
            let fraction: f64 = fraction
                .trim()
                .parse()
                .map_err(|_| Error::BadSchedule(format!("fraction `{fraction}` in phase `{part}` is not a number")))?;
            if !(fraction > 0.0 && fraction <= 1.0) {
                return Err(Error::BadSchedule(format!("fraction {fraction} in phase `{part}` is not in (0, 1]")));
            }
            phases.push(Phase { level, fraction });
        }
        let sum: f64 = phases.iter().map(|p| p.fraction).sum();
        if (sum - 1.0).abs() > 1e-6 {
            return Err(Error::BadSchedule(format!("phase fractions sum to {sum}, not 1")));
        }
        Ok(Schedule::Phases(phases))
    }
}

impl fmt::Display for Schedule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Schedule::Curriculum => f.write_str(names::CURRICULUM),
            Schedule::Anti => f.write_str(names::ANTI),
            Schedule::Baseline => f.write_str(names::BASELINE),
            Schedule::Mixed => f.write_str(names::MIXED),
            Schedule::Adaptive => f.write_str(names::ADAPTIVE),
            Schedule::Phases(phases) => {
                for (i, p) in phases.iter().enumerate() {
                    if i > 0 {
                        f.write_str(",")?;
                    }
                    write!(f, "{}:{}", p.level, p.fraction)?;
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Level::*;

    #[test]
    fn paper_boundaries_at_33333_and_66666() {
        let t = 100_000;
        let s = Schedule::Curriculum;
        assert_eq!(s.level_at(0, t, 0.0), Easy);
        assert_eq!(s.level_at(33_332, t, 0.0), Easy);
        assert_eq!(s.level_at(33_333, t, 0.0), Medium);
        assert_eq!(s.level_at(66_665, t, 0.0), Medium);
        assert_eq!(s.level_at(66_666, t, 0.0), Difficult);
        assert_eq!(s.level_at(99_999, t, 0.0), Difficult);
        let a = Schedule::Anti;
        assert_eq!(a.level_at(33_332, t, 0.0), Difficult);
        assert_eq!(a.level_at(33_333, t, 0.0), Medium);
        assert_eq!(a.level_at(66_665, t, 0.0), Medium);
        assert_eq!(a.level_at(66_666, t, 0.0), Easy);
        for step in [0, 33_333, 66_666, 99_999] {
            assert_eq!(Schedule::Baseline.level_at(step, t, 0.5), Difficult);
        }
    }

    #[test]
    fn mixed_uses_the_draw() {
        let m = Schedule::Mixed;
        assert_eq!(m.level_at(0, 10, 0.0), Easy);
        assert_eq!(m.level_at(0, 10, 0.34), Medium);
        assert_eq!(m.level_at(0, 10, 0.999), Difficult);
    }

    #[test]
    fn phase_lists() {
        let s: Schedule = "easy:0.2,medium:0.3,difficult:0.5".parse().unwrap();
        assert_eq!(s.level_at(199, 1000, 0.0), Easy);
        assert_eq!(s.level_at(200, 1000, 0.0), Medium);
        assert_eq!(s.level_at(499, 1000, 0.0), Medium);
        assert_eq!(s.level_at(500, 1000, 0.0), Difficult);
        assert_eq!(s.to_string(), "easy:0.2,medium:0.3,difficult:0.5");
        assert_eq!(s.to_string().parse::<Schedule>().unwrap(), s);
        for bad in [
            "easy:0.5,medium:0.4",
            "easy:0.5,hard:0.5",
            "easy:x,medium:1",
            "foo",
            "easy:1.5",
            "easy:-0.5,medium:1.5",
            "easy",
        ] {
            assert!(bad.parse::<Schedule>().is_err(), "{bad}");
        }
        assert_eq!("anti".parse::<Schedule>().unwrap(), Schedule::Anti);
    }
}
