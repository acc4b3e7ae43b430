//! A seeded sensor-fault campaign over the test sequence: NaN, ±inf, spikes, stuck values,
//! dropouts and negative speeds, injected into random channels at random steps for random
//! durations, through the firmware controller's sensor guard.

use std::panic::{AssertUnwindSafe, catch_unwind};

use acc_core::{dynamics::Observation, envelope::Envelope, metrics::Metrics, random, scene::Scene};
use acc_host::profiles::LevelProfiles;
use rand_chacha::ChaCha8Rng;

use crate::{QPolicy, Result};

/// A kind of sensor fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The reading is NaN.
    Nan,
    /// The reading is +∞.
    PosInf,
    /// The reading is −∞.
    NegInf,
    /// The reading jumps: speeds +30 m/s, gap +80 m.
    Spike,
    /// The reading freezes at its value when the fault starts.
    Stuck,
    /// The reading is lost (NaN) for the whole duration: a dropout.
    Dropout,
    /// The reading's sign flips (a negative speed or gap).
    Negative,
}

impl FaultKind {
    /// Every kind.
    pub const ALL: [FaultKind; 7] = [
        FaultKind::Nan,
        FaultKind::PosInf,
        FaultKind::NegInf,
        FaultKind::Spike,
        FaultKind::Stuck,
        FaultKind::Dropout,
        FaultKind::Negative,
    ];
}

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// Channel: [`acc_core::guard::EGO`], [`acc_core::guard::LEAD`] or [`acc_core::guard::GAP`].
    pub channel: usize,
    /// What happens to it.
    pub kind: FaultKind,
    /// First step.
    pub start: usize,
    /// Steps it lasts.
    pub duration: usize,
}

/// Draws `1..=max_faults` faults for an episode of `n` steps, durations `1..=max_duration`
/// (dropouts longer: up to 5×).
pub fn draw_faults(rng: &mut ChaCha8Rng, n: usize, max_faults: usize, max_duration: usize) -> Vec<Fault> {
    let mut pick = |m: usize| random::index(rng, m);
    let count = 1 + pick(max_faults);
    (0..count)
        .map(|_| {
            let kind = FaultKind::ALL[pick(FaultKind::ALL.len())];
            let scale = if kind == FaultKind::Dropout { 5 } else { 1 };
            Fault { channel: pick(3), kind, start: pick(n), duration: 1 + pick(max_duration * scale) }
        })
        .collect()
}

/// Applies the faults active at step `k` to an observation. `stuck` (one slot per fault,
/// initially `None`) remembers frozen values.
pub fn apply(faults: &[Fault], stuck: &mut [Option<f32>], k: usize, mut obs: Observation) -> Observation {
    for (f, frozen) in faults.iter().zip(stuck.iter_mut()) {
        if k < f.start || k >= f.start + f.duration {
            continue;
        }
        let x = &mut obs[f.channel];
        *x = match f.kind {
            FaultKind::Nan | FaultKind::Dropout => f32::NAN,
            FaultKind::PosInf => f32::INFINITY,
            FaultKind::NegInf => f32::NEG_INFINITY,
            FaultKind::Spike => *x + if f.channel == 2 { 80.0 } else { 30.0 },
            FaultKind::Stuck => *frozen.get_or_insert(*x),
            FaultKind::Negative => -*x,
        };
    }
    obs
}

/// The campaign's figures.
#[derive(Debug, Clone, Default)]
pub struct CampaignReport {
    /// Episodes run.
    pub episodes: usize,
    /// Faults injected.
    pub faults: usize,
    /// Episodes that panicked (must be 0).
    pub panics: usize,
    /// Episodes the plant refused (a non-finite action; must be 0).
    pub non_finite_actions: usize,
    /// Collision steps summed over the faulted episodes.
    pub collisions: u64,
    /// Episodes with at least one collision.
    pub episodes_with_collision: usize,
    /// Mean overall safe-zone % of the faulted episodes.
    pub mean_safe_zone_pct: f64,
    /// Lowest overall safe-zone % of a faulted episode.
    pub min_safe_zone_pct: f64,
    /// Mean overall average reward of the faulted episodes.
    pub mean_avg_reward: f64,
    /// Readings held by the guard, summed.
    pub held: u64,
    /// Readings saturated by the guard, summed.
    pub saturated: u64,
    /// Readings rejected as implausible, summed.
    pub implausible: u64,
    /// Steps answered with the safe action, summed.
    pub safe_actions: u64,
    /// Steps whose command the safety envelope lowered, summed.
    pub envelope_steps: u64,
    /// The same policy without faults.
    pub clean: Metrics,
    /// Steps of the clean run whose command the envelope lowered.
    pub clean_envelope_steps: u64,
}

/// Runs `episodes` faulted episodes of the test sequence, seeded by `seed`, with the safety
/// envelope `envelope` (or none).
pub fn campaign(
    q: &QPolicy,
    profiles: &LevelProfiles,
    envelope: Option<Envelope>,
    episodes: usize,
    seed: u64,
) -> Result<CampaignReport> {
    let lead = profiles.test_sequence();
    let clean_run = q.closed_loop(envelope, Scene::lead(&lead), profiles.lengths(), |_, o| o, |_, _| {})?;
    let clean = clean_run.metrics.overall().finish();
    // Stream 0 of the seed: what `ChaCha8Rng::seed_from_u64(seed)` gives.
    let mut rng = random::stream(seed, 0);
    let mut rep = CampaignReport {
        episodes,
        clean,
        clean_envelope_steps: clean_run.faults.envelope_steps.into(),
        min_safe_zone_pct: 100.0,
        ..Default::default()
    };
    let (mut safe_sum, mut reward_sum) = (0.0, 0.0);
    for _ in 0..episodes {
        let faults = draw_faults(&mut rng, lead.len(), 5, 20);
        rep.faults += faults.len();
        let mut stuck = vec![None; faults.len()];
        let result = catch_unwind(AssertUnwindSafe(|| {
            q.closed_loop(
                envelope,
                Scene::lead(&lead),
                profiles.lengths(),
                |k, o| apply(&faults, &mut stuck, k, o),
                |_, _| {},
            )
        }));
        match result {
            Err(_) => rep.panics += 1,
            Ok(Err(_)) => rep.non_finite_actions += 1,
            Ok(Ok(s)) => {
                let m = s.metrics.overall().finish();
                rep.collisions += m.collisions;
                rep.episodes_with_collision += usize::from(m.collisions > 0);
                safe_sum += m.safe_zone_pct;
                reward_sum += m.avg_reward;
                rep.min_safe_zone_pct = rep.min_safe_zone_pct.min(m.safe_zone_pct);
                rep.held += u64::from(s.faults.held);
                rep.saturated += u64::from(s.faults.saturated);
                rep.implausible += u64::from(s.faults.implausible);
                rep.safe_actions += u64::from(s.faults.safe_actions);
                rep.envelope_steps += u64::from(s.faults.envelope_steps);
            }
        }
    }
    let finished = (episodes - rep.panics - rep.non_finite_actions).max(1) as f64;
    rep.mean_safe_zone_pct = safe_sum / finished;
    rep.mean_avg_reward = reward_sum / finished;
    Ok(rep)
}

/// The fault matrix's start steps: 20, spread over the test sequence.
pub fn matrix_starts() -> impl Iterator<Item = usize> {
    (100..3500).step_by(170)
}

/// The fault matrix: for each kind ([`FaultKind::ALL`], in order) and channel (ego speed, lead
/// speed, gap), how many of the episodes with one 15-step fault of that kind on that channel,
/// starting at each of [`matrix_starts`], have a collision.
pub fn matrix(q: &QPolicy, profiles: &LevelProfiles, envelope: Option<Envelope>) -> Result<[[usize; 3]; 7]> {
    let lead = profiles.test_sequence();
    let mut out = [[0; 3]; 7];
    for (row, kind) in out.iter_mut().zip(FaultKind::ALL) {
        for (channel, cell) in row.iter_mut().enumerate() {
            for start in matrix_starts() {
                let faults = [Fault { channel, kind, start, duration: 15 }];
                let mut stuck = [None];
                let s = q.closed_loop(
                    envelope,
                    Scene::lead(&lead),
                    profiles.lengths(),
                    |k, o| apply(&faults, &mut stuck, k, o),
                    |_, _| {},
                )?;
                *cell += usize::from(s.metrics.overall().finish().collisions > 0);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_apply_as_described() {
        let f = [
            Fault { channel: 0, kind: FaultKind::Nan, start: 2, duration: 2 },
            Fault { channel: 2, kind: FaultKind::Stuck, start: 1, duration: 10 },
            Fault { channel: 1, kind: FaultKind::Negative, start: 0, duration: 1 },
        ];
        let mut stuck = vec![None; 3];
        assert_eq!(apply(&f, &mut stuck, 0, [10.0, 11.0, 20.0]), [10.0, -11.0, 20.0]);
        assert_eq!(apply(&f, &mut stuck, 1, [10.0, 11.0, 21.0]), [10.0, 11.0, 21.0]);
        let o = apply(&f, &mut stuck, 2, [10.0, 11.0, 22.0]);
        assert!(o[0].is_nan() && o[2] == 21.0);
        assert_eq!(apply(&f, &mut stuck, 4, [10.0, 11.0, 23.0])[0], 10.0);
    }
}
