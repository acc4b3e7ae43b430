//! The fixed-step car-following plant (docs/SEMANTICS.md §4).
//!
//! State: ego speed `v`, gap `d`, previous acceleration `a_prev`, step index `k`. One step
//! with policy output `u`:
//!
//! 1. `a = clamp(u, -2, 2)` (a non-finite `u` is [`Error::NonFiniteAction`]);
//! 2. `jerk = (a - a_prev) / dt`, `a_prev = a`;
//! 3. `v = max(0, v + a·dt)`;
//! 4. `d = d + (v_L[k] - v)·dt`: the lead moves with `v_L[k]`, the ego with the new `v`;
//! 5. reward with `v_lead = v_L[k]`, observation `[v, v_L[k], d]`, `k = k + 1`;
//! 6. the episode is *truncated* (a time limit, not a terminal state) when `k == n`.

use crate::{Error, OBS_DIM, reward};

/// The step length (s).
pub const DT: f32 = 1.0;
/// The acceleration bound (m/s²): actions are clamped to `[-A_MAX, A_MAX]`.
pub const A_MAX: f32 = 2.0;
/// The gap at reset (m).
pub const INITIAL_GAP: f32 = 17.5;

/// An observation `[v, v_lead, d]` in m/s, m/s, m.
pub type Observation = [f32; OBS_DIM];

/// Everything that happened in one step, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepRecord {
    /// Ego speed after the step (m/s).
    pub v: f32,
    /// Lead speed during the step (m/s).
    pub v_lead: f32,
    /// Gap after the step (m).
    pub d: f32,
    /// Applied (clamped) acceleration (m/s²).
    pub a: f32,
    /// Jerk `(a - a_prev) / dt` (m/s³).
    pub jerk: f32,
    /// Step reward.
    pub reward: f32,
}

impl StepRecord {
    /// The observation after this step, from which the next action is computed.
    pub fn observation(&self) -> Observation {
        [self.v, self.v_lead, self.d]
    }
}

/// What [`Env::step`] returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The next observation.
    pub observation: Observation,
    /// The step reward.
    pub reward: f32,
    /// The full record of the step.
    pub record: StepRecord,
    /// Whether the episode ended by its time limit. Never a terminal state: a critic target
    /// bootstraps through it.
    pub truncated: bool,
}

/// The environment over a borrowed lead-speed profile `v_L[0..n)`.
#[derive(Debug, Clone)]
pub struct Env<'a> {
    lead: &'a [f32],
    v: f32,
    d: f32,
    a_prev: f32,
    k: usize,
}

impl<'a> Env<'a> {
    /// Starts an episode on `lead`: `v = v_L[0]`, `d = 17.5`, `a_prev = 0`, `k = 0`. Returns
    /// the environment and the first observation `[v, v_L[0], d]`.
    pub fn reset(lead: &'a [f32]) -> Result<(Self, Observation), Error> {
        Self::reset_with_gap(lead, INITIAL_GAP)
    }

    /// Starts an episode as [`reset`](Self::reset) does, but at the gap `gap` (m) instead of
    /// 17.5 m (beyond SPEC: the DAgger learner's collection starts some episodes elsewhere,
    /// docs/SEMANTICS.md §7b).
    ///
    /// # Panics
    ///
    /// If `gap` is not a finite positive number (the caller's settings are checked first).
    pub fn reset_with_gap(lead: &'a [f32], gap: f32) -> Result<(Self, Observation), Error> {
        assert!(gap.is_finite() && gap > 0.0, "an episode starts at a finite positive gap, not {gap}");
        let &v0 = lead.first().ok_or(Error::EmptyProfile)?;
        let env = Env { lead, v: v0, d: gap, a_prev: 0.0, k: 0 };
        Ok((env, [v0, v0, gap]))
    }

    /// The plant in a given state on `lead` (its first sample is the next step's lead speed): ego
    /// speed `v` (m/s), gap `d` (m), `a_prev = 0`, `k = 0`. Beyond SPEC: what-if rollouts from a
    /// state reached elsewhere (docs/SEMANTICS.md §13, the unavoidable-collision check).
    pub fn from_state(lead: &'a [f32], v: f32, d: f32) -> Self {
        Env { lead, v, d, a_prev: 0.0, k: 0 }
    }

    /// Advances one step with the policy output `u` (clamped to `[-2, 2]`).
    pub fn step(&mut self, u: f32) -> Result<Step, Error> {
        if !u.is_finite() {
            return Err(Error::NonFiniteAction);
        }
        let &v_lead = self.lead.get(self.k).ok_or(Error::EpisodeOver)?;
        let a = u.clamp(-A_MAX, A_MAX);
        let jerk = (a - self.a_prev) / DT;
        self.a_prev = a;
        self.v = libm::fmaxf(0.0, self.v + a * DT);
        self.d += (v_lead - self.v) * DT;
        let r = reward::reward(self.v, v_lead, self.d, jerk, a);
        self.k += 1;
        let record = StepRecord { v: self.v, v_lead, d: self.d, a, jerk, reward: r };
        Ok(Step { observation: record.observation(), reward: r, record, truncated: self.k == self.lead.len() })
    }

    /// Sets the gap to `gap` (m) between two steps: the vehicle ahead changes (a cut-in at a
    /// shorter gap, a cut-out revealing one further ahead; docs/SEMANTICS.md §13). The lead
    /// profile from the next step on is that vehicle's speed.
    pub fn set_gap(&mut self, gap: f32) {
        self.d = gap;
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> usize {
        self.k
    }

    /// The episode's length `n`.
    pub fn len(&self) -> usize {
        self.lead.len()
    }

    /// Never true: [`Env::reset`] refuses an empty profile.
    pub fn is_empty(&self) -> bool {
        self.lead.is_empty()
    }

    /// The current observation `[v, v_L[k-1], d]` (at reset, `[v, v_L[0], d]`).
    pub fn observation(&self) -> Observation {
        let v_lead = self.lead.get(self.k.saturating_sub(1)).copied().unwrap_or(self.v);
        [self.v, v_lead, self.d]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reset_and_first_step() {
        let lead = [10.0, 11.0, 12.0];
        let (mut env, obs) = Env::reset(&lead).unwrap();
        assert_eq!(obs, [10.0, 10.0, 17.5]);
        let s = env.step(1.0).unwrap();
        // a = 1, jerk = 1, v = 11, d = 17.5 + (10 - 11)
        assert_eq!(s.record, StepRecord { v: 11.0, v_lead: 10.0, d: 16.5, a: 1.0, jerk: 1.0, reward: s.reward });
        assert_eq!(s.observation, [11.0, 10.0, 16.5]);
        assert!(!s.truncated);
        let s = env.step(-5.0).unwrap();
        assert_eq!((s.record.a, s.record.jerk, s.record.v, s.record.d), (-2.0, -3.0, 9.0, 18.5));
        let s = env.step(0.0).unwrap();
        assert!(s.truncated);
        assert_eq!(env.step(0.0), Err(Error::EpisodeOver));
    }

    #[test]
    fn reset_with_gap_starts_there_and_reset_at_the_set_gap() {
        let lead = [10.0, 10.0];
        let (mut env, obs) = Env::reset_with_gap(&lead, 9.0).unwrap();
        assert_eq!(obs, [10.0, 10.0, 9.0]);
        assert_eq!(env.step(-1.0).unwrap().record.d, 10.0);
        assert_eq!(Env::reset(&lead).unwrap().1, Env::reset_with_gap(&lead, INITIAL_GAP).unwrap().1);
    }

    #[test]
    fn set_gap_moves_the_vehicle_ahead_between_steps() {
        let lead = [10.0, 8.0, 8.0];
        let (mut env, _) = Env::reset(&lead).unwrap();
        env.step(0.0).unwrap();
        env.set_gap(6.0);
        assert_eq!(env.observation(), [10.0, 10.0, 6.0]);
        // The next step integrates from the new gap against the new lead's speed.
        assert_eq!(env.step(0.0).unwrap().record.d, 4.0);
    }

    #[test]
    fn clamp_and_non_negative_speed() {
        let lead = [1.0; 10];
        let (mut env, _) = Env::reset(&lead).unwrap();
        for _ in 0..5 {
            let s = env.step(-1e9).unwrap();
            assert_eq!(s.record.a, -A_MAX);
            assert!(s.record.v >= 0.0);
        }
        assert_eq!(env.observation()[0], 0.0);
        let s = env.step(f32::MAX).unwrap();
        assert_eq!((s.record.a, s.record.jerk), (A_MAX, 4.0));
    }

    #[test]
    fn non_finite_action_rejected_and_state_untouched() {
        let lead = [10.0; 4];
        let (mut env, _) = Env::reset(&lead).unwrap();
        for u in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(env.step(u), Err(Error::NonFiniteAction));
        }
        assert_eq!(env.steps(), 0);
        assert!(env.step(0.0).is_ok());
    }

    #[test]
    fn empty_profile_rejected() {
        assert!(matches!(Env::reset(&[]), Err(Error::EmptyProfile)));
    }
}
