//! A controller through a [`Scenario`], or a platoon of them (docs/SEMANTICS.md §13): the
//! plant of acc-core with the scenario's cuts and reading noise, the paper's metrics and the
//! safety metrics of the whole run, and for each collision whether any command sequence could
//! have avoided it.
//!
//! A controller here is a *driver*: a closure from the reading `[v, v_lead, d]` and the
//! acceleration applied in the step before (m/s²) to the command (m/s²) and whether a safety
//! envelope lowered it.

use acc_core::{
    dynamics::{A_MAX, Env, INITIAL_GAP, Observation, StepRecord},
    envelope::Watch,
    metrics::{Accumulator, Metrics},
    safety::{SafetyAccumulator, SafetyMetrics},
};

use crate::{
    Error, Result,
    scenario::{Cut, ReadingNoise, Scenario},
};

/// A controller: `(reading, previous applied acceleration) → (command, envelope intervened)`.
pub type Driver<'a> = Box<dyn FnMut(Observation, f32) -> (f32, bool) + 'a>;

/// `a` behind the envelope at work `envelope` (or none) on the reading `obs`: the command and
/// whether the envelope lowered it below `a` within the plant's limits (as the firmware
/// controller reports it).
pub fn behind(envelope: Option<&mut Watch>, a: f32, obs: &Observation) -> (f32, bool) {
    match envelope {
        None => (a, false),
        Some(e) => {
            let limited = e.apply_si(a, obs);
            (limited, limited < a.clamp(-A_MAX, A_MAX))
        }
    }
}

/// One collision event of a run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Collision {
    /// The 0-based step at whose end the gap closed.
    pub step: usize,
    /// The closing speed `v − v_lead` at contact (m/s).
    pub impact_speed: f32,
    /// Whether no command sequence within ±2 m/s² avoids a collision from the state before the
    /// threat step it follows (the scenario's last threat at or before it, else the start),
    /// given the lead's actual trace.
    pub unavoidable: bool,
    /// The lowest closing speed at contact that full braking from that state reaches (m/s); 0
    /// when it avoids contact.
    pub least_impact_speed: f32,
}

/// What a controller did in a scenario.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// One record per step (true values).
    pub records: Vec<StepRecord>,
    /// The paper's metrics over the whole run.
    pub metrics: Metrics,
    /// The safety metrics over the whole run.
    pub safety: SafetyMetrics,
    /// Steps whose command the envelope lowered.
    pub interventions: u64,
    /// Every collision event.
    pub collisions: Vec<Collision>,
}

impl ScenarioRun {
    /// Collision events that some command sequence would have avoided.
    pub fn avoidable_collisions(&self) -> usize {
        self.collisions.iter().filter(|c| !c.unavoidable).count()
    }

    /// The ego's speed at each step (m/s): the lead trace of a follower behind it.
    pub fn speeds(&self) -> Vec<f32> {
        self.records.iter().map(|r| r.v).collect()
    }
}

/// Runs `driver` through `s` from the reset state (the ego at the lead's first speed, 17.5 m
/// behind), as acc-core's closed loop runs a [scene](acc_core::scene): before step `k`'s command
/// a cut at `k` sets the gap and the reading shows the new vehicle's speed `lead[k]`; the driver
/// sees each reading through the scenario's noise.
///
/// # Errors
///
/// [`Error::Rollout`] when the scenario's trace is empty or the driver commands a non-finite
/// acceleration (naming the step).
pub fn run(s: &Scenario, mut driver: impl FnMut(Observation, f32) -> (f32, bool)) -> Result<ScenarioRun> {
    let (mut env, mut obs) = Env::reset(&s.lead).map_err(|error| Error::Rollout { step: None, error })?;
    let n = s.lead.len();
    let errors = s.reading_errors();
    let scene = s.scene(&errors);
    let (mut safety, mut metrics) = (SafetyAccumulator::new(INITIAL_GAP), Accumulator::new());
    let mut records = Vec::with_capacity(n);
    let mut before = Vec::with_capacity(n);
    let (mut interventions, mut events, mut a_prev) = (0, Vec::new(), 0.0);
    for k in 0..n {
        if let Some(cut) = scene.apply_cut(k, &mut env, obs) {
            safety.gap_changed(cut[2]);
            obs = cut;
        }
        before.push((obs[0], obs[2]));
        let (u, lowered) = driver(scene.reading(k, obs), a_prev);
        let step = env.step(u).map_err(|error| Error::Rollout { step: Some(k), error })?;
        let r = step.record;
        interventions += u64::from(lowered);
        metrics.push(&r);
        if safety.push(&r) {
            events.push((k, r.v - r.v_lead));
        }
        records.push(r);
        (obs, a_prev) = (step.observation, r.a);
    }
    let collisions = events
        .into_iter()
        .map(|(step, impact_speed)| {
            let from = s.threats.iter().copied().filter(|&t| t <= step).max().unwrap_or(0);
            let (v, d) = before[from];
            let least = full_braking_impact(&s.lead[from..], &s.cuts, from, v, d);
            Collision { step, impact_speed, unavoidable: least.is_some(), least_impact_speed: least.unwrap_or(0.0) }
        })
        .collect();
    Ok(ScenarioRun { records, metrics: metrics.finish(), safety: safety.finish(), interventions, collisions })
}

/// The closing speed at the first contact when the ego brakes at full authority from speed `v`
/// and gap `d` over `lead` (the trace from step `from` on, with the cuts after it); `None` when
/// it never touches. Full braking minimises the ego's position at every later step, so no
/// command sequence within ±2 m/s² avoids a contact this one makes.
fn full_braking_impact(lead: &[f32], cuts: &[Cut], from: usize, v: f32, d: f32) -> Option<f32> {
    let mut env = Env::from_state(lead, v, d);
    for (i, &v_lead) in lead.iter().enumerate() {
        if let Some(c) = cuts.iter().find(|c| c.step == from + i && i > 0) {
            env.set_gap(c.gap.resolve(env.observation()[2]));
        }
        let r = env.step(-A_MAX).ok()?.record;
        if r.d <= 0.0 {
            return Some(r.v - v_lead);
        }
    }
    None
}

/// A platoon behind a scenario: what each follower did, and how speed disturbances grow from
/// one to the next.
#[derive(Debug, Clone)]
pub struct PlatoonRun {
    /// Follower 1 (behind the scenario's lead) first.
    pub followers: Vec<ScenarioRun>,
    /// Per follower `i`, `‖v_i − mean(v_i)‖₂ / ‖v_(i−1) − mean(v_(i−1))‖₂`, `v_0` the scenario's
    /// lead (≤ 1: the disturbance shrinks); `None` where the vehicle ahead's speed is constant.
    pub amplification: Vec<Option<f64>>,
}

/// `n` followers, each a fresh `make_driver()`, follower 1 through `s` and follower `i` behind
/// follower `i − 1`'s speeds (with the scenario's reading noise on its own stream, seed
/// `seed + i − 1`). Each starts at the speed of the vehicle ahead's first step, 17.5 m behind it.
///
/// # Errors
///
/// As [`run`].
pub fn platoon<'a>(s: &Scenario, n: usize, mut make_driver: impl FnMut() -> Driver<'a>) -> Result<PlatoonRun> {
    let mut followers: Vec<ScenarioRun> = Vec::with_capacity(n);
    let mut amplification = Vec::with_capacity(n);
    for i in 0..n {
        let ahead = followers.last().map_or_else(|| s.lead.clone(), ScenarioRun::speeds);
        let run = if i == 0 {
            run(s, make_driver())?
        } else {
            let noise = s.noise.map(|z| ReadingNoise { seed: z.seed + i as u64, ..z });
            run(&Scenario::following(&format!("{} follower {}", s.name, i + 1), ahead.clone(), noise), make_driver())?
        };
        amplification.push(spread(&ahead).filter(|&a| a > 0.0).and_then(|a| spread(&run.speeds()).map(|b| b / a)));
        followers.push(run);
    }
    Ok(PlatoonRun { followers, amplification })
}

/// `‖x − mean(x)‖₂` in `f64`; `None` for an empty trace.
fn spread(x: &[f32]) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    let mean = x.iter().map(|&v| v as f64).sum::<f64>() / x.len() as f64;
    Some(libm::sqrt(x.iter().map(|&v| (v as f64 - mean) * (v as f64 - mean)).sum::<f64>()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::CutGap;
    use acc_core::envelope::Envelope;

    fn constant(a: f32) -> impl FnMut(Observation, f32) -> (f32, bool) {
        move |_, _| (a, false)
    }

    #[test]
    fn a_cut_in_too_close_to_brake_for_is_unavoidable_and_braking_reaches_its_least_impact() {
        // 20 m/s, a vehicle at 12 m/s cuts in 5 m ahead: braking at once, the ego still moves
        // at 18 m/s in the cut's step and closes 6 m, contact at 6 m/s.
        let s = Scenario::cut_in("cut-in-close", 5.0, 12.0);
        let r = run(&s, |o: Observation, _| (if o[1] < o[0] { -2.0 } else { 0.0 }, false)).unwrap();
        let c = r.collisions.first().copied().expect("a collision");
        assert!(c.unavoidable, "{c:?}");
        assert_eq!(c.step, crate::scenario::SETTLE);
        assert_eq!((c.impact_speed, c.least_impact_speed), (6.0, 6.0));
        assert_eq!(r.avoidable_collisions(), 0);
    }

    #[test]
    fn behind_the_envelope_a_lead_braking_harder_than_the_contract_is_met_at_the_least_impact() {
        // Full throttle behind the envelope: it follows at the contract's safe distance, which a
        // lead braking at 3 or 6 m/s² defeats; from the step the reading shows the harder braking,
        // the envelope brakes fully, so the contact comes at the least closing speed full braking
        // from there reaches (exactly: the same commands on the same plant).
        for (v0, rate) in [(20, 3), (30, 6)] {
            let s = Scenario::braking(v0, rate);
            let mut e = Watch::new(Envelope::DEFAULT);
            let r = run(&s, |o, _| behind(Some(&mut e), 2.0, &o)).unwrap();
            let c = r.collisions.first().copied().expect("a collision");
            assert!(c.unavoidable, "{c:?}");
            assert!(c.impact_speed > 0.0 && c.impact_speed == c.least_impact_speed, "{c:?}");
        }
    }

    #[test]
    fn a_driver_that_ignores_a_braking_lead_collides_avoidably() {
        let s = Scenario::braking(20, 2);
        let r = run(&s, constant(0.0)).unwrap();
        assert_eq!(r.safety.collision_events, 1);
        let c = r.collisions[0];
        assert!(!c.unavoidable && c.least_impact_speed == 0.0, "{c:?}");
        assert_eq!(r.avoidable_collisions(), 1);
        // The paper's metrics over the run, the interventions counted from the driver.
        assert_eq!(r.metrics.steps, s.lead.len() as u64);
        assert_eq!(r.interventions, 0);
        let r = run(&s, |_, _| (0.0, true)).unwrap();
        assert_eq!(r.interventions, s.lead.len() as u64);
    }

    #[test]
    fn a_cut_out_sets_the_gap_beyond_the_one_before_and_the_reading_shows_the_new_vehicle() {
        let s = Scenario::cut_out("cut-out-stopped", 60.0, 0.0);
        let mut seen = Vec::new();
        run(&s, |o, _| {
            seen.push(o);
            (0.0, false)
        })
        .unwrap();
        let k = crate::scenario::SETTLE;
        // The ego cruises with the lead at 17.5 m, then reads a stopped vehicle 77.5 m ahead.
        assert_eq!(seen[k - 1], [20.0, 20.0, 17.5]);
        assert_eq!(seen[k], [20.0, 0.0, 77.5]);
        assert_eq!(s.cuts[0].gap, CutGap::Beyond(60.0));
    }

    #[test]
    fn behind_reports_only_a_lowered_command() {
        let mut e = Watch::new(Envelope::DEFAULT);
        assert_eq!(behind(Some(&mut e), 1.5, &[16.0, 10.0, 12.0]), (-2.0, true));
        assert_eq!(behind(Some(&mut e), 3.0, &[10.0, 10.0, 20.0]), (1.083, true));
        assert_eq!(behind(Some(&mut e), 3.0, &[10.0, 10.0, 30.0]), (2.0, false));
        assert_eq!(behind(None, 3.0, &[16.0, 10.0, 1.0]), (3.0, false));
    }

    #[test]
    fn a_platoon_of_copies_of_a_steady_lead_stays_steady_and_the_gain_of_a_sluggish_follower_is_below_one() {
        let s = Scenario::braking(10, 1);
        // A follower that matches the reading's speed with half the error per step.
        let p = platoon(&s, 3, || Box::new(|o: Observation, _| (0.5 * (o[1] - o[0]), false))).unwrap();
        assert_eq!(p.followers.len(), 3);
        for a in &p.amplification {
            let a = a.expect("a moving lead");
            assert!(a > 0.0 && a <= 1.0, "{a}");
        }
        // Follower 2 drives behind follower 1's speeds.
        assert_eq!(p.followers[1].records[5].v_lead, p.followers[0].records[5].v);
    }
}
