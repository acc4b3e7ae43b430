//! Lead scenarios beyond the paper's sines (docs/SEMANTICS.md §13): a lead-speed trace, the
//! cut-ins and cut-outs that change the vehicle ahead, and an optional reading-noise layer.
//!
//! The suite ([`suite`]) holds the paper's test sequence of profile seed 0, the EPA's UDDS and HWFET cycles (vendored under `data/cycles/`,
//! used as given), seeded stop-and-go queues, the lead braking to a standstill from 10, 20 and
//! 30 m/s at 1, 2, 3 and 6 m/s², two cut-ins and two cut-outs; each once as it is and once with
//! reading noise (`+noise`). Every scenario is a pure function of its name.

pub use acc_core::{
    cut::{Cut, CutGap},
    reading_noise::{ReadingError, ReadingNoise},
};
use acc_core::{
    profile, random,
    scene::{Scene, SceneBuf},
};

use crate::{Error, Result, files};

/// Reads a scene CSV (`acc-eval scenario-lead` writes one; a profile CSV is the lead alone).
///
/// # Errors
///
/// [`Error::Io`] when the file cannot be read, [`Error::Csv`] when it is not UTF-8 text,
/// [`Error::Profile`] naming the file and the line when it is not a scene CSV.
pub fn read_scene(path: &std::path::Path) -> Result<SceneBuf> {
    let text = files::read_text(path)?;
    SceneBuf::parse_csv(&text).map_err(|error| Error::Profile { path: path.to_path_buf(), error })
}

/// One scenario: what the lead does, what changes ahead, what the radar adds.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Its name in the suite (`brake-20-at-3`, `udds+noise`, …).
    pub name: String,
    /// What it is, in a sentence.
    pub description: String,
    /// The speed of the vehicle ahead during each step (m/s), one sample per step.
    pub lead: Vec<f32>,
    /// The changes of the vehicle ahead, in step order.
    pub cuts: Vec<Cut>,
    /// The reading noise, if any.
    pub noise: Option<ReadingNoise>,
    /// The steps from which a controller can first see a threat outside the contract (the step
    /// after the lead begins to brake harder than [`CONTRACT_LEAD_BRAKING`], a cut's step): where
    /// [`crate::scenario_run`] asks whether a collision was avoidable (from the start when none
    /// came before it).
    pub threats: Vec<usize>,
}

/// The speeds the suite's braking scenarios start from (m/s).
pub const BRAKE_SPEEDS: [u32; 3] = [10, 20, 30];
/// The decelerations of the suite's braking scenarios (m/s²).
pub const BRAKE_RATES: [u32; 4] = [1, 2, 3, 6];
/// The seed of the suite's stop-and-go queue and of every scenario's reading noise.
pub const SUITE_SEED: u64 = 0;
/// Steps a braking, cut-in or cut-out scenario cruises before its event, so that every
/// controller has settled at its own following distance (s).
pub const SETTLE: usize = 120;

/// The vendored cycles: name, description, CSV text.
const CYCLES: [(&str, &str, &str); 2] = [
    ("udds", "EPA Urban Dynamometer Driving Schedule, 1,370 s, 17 stops", include_str!("../data/cycles/udds.csv")),
    ("hwfet", "EPA Highway Fuel Economy Test, 766 s, up to 26.8 m/s", include_str!("../data/cycles/hwfet.csv")),
];

impl Scenario {
    fn new(name: String, description: String, lead: Vec<f32>) -> Self {
        let threats = hard_braking_onsets(&lead);
        Scenario { name, description, lead, cuts: Vec::new(), noise: None, threats }
    }

    /// The errors of every step's reading, drawn from the scenario's noise (none without it).
    pub fn reading_errors(&self) -> Vec<ReadingError> {
        self.noise.map_or_else(Vec::new, |n| {
            let mut sampler = n.sampler();
            (0..self.lead.len()).map(|_| sampler.next_error()).collect()
        })
    }

    /// The scenario as acc-core's closed loops run it, with `errors` its
    /// [`reading_errors`](Self::reading_errors).
    pub fn scene<'a>(&'a self, errors: &'a [ReadingError]) -> Scene<'a> {
        Scene { lead: &self.lead, cuts: &self.cuts, errors }
    }

    /// A vendored drive cycle (`udds`, `hwfet`), as given.
    ///
    /// # Errors
    ///
    /// [`Error::UnknownScenario`] for another name.
    pub fn cycle(name: &str) -> Result<Self> {
        let &(name, description, text) =
            CYCLES.iter().find(|c| c.0 == name).ok_or_else(|| Error::UnknownScenario { name: name.into() })?;
        let mut lead = vec![0.0; text.lines().count()];
        let n = profile::parse_csv(text, &mut lead).expect("the vendored cycles parse (a test reads them)");
        lead.truncate(n);
        Ok(Scenario::new(name.into(), description.into(), lead))
    }

    /// The paper's test sequence of profile seed `seed` (easy ‖ medium ‖ difficult, 3,600 s; its
    /// noise is in the lead's own speed, SPEC §2), named `paper-seed-N`.
    pub fn paper(seed: u64) -> Self {
        Scenario::new(
            format!("paper-seed-{seed}"),
            format!("the paper's test sequence of profile seed {seed}: noisy sines around 10 m/s"),
            profile::TestSequence::generate(seed).as_slice().to_vec(),
        )
    }

    /// The lead cruises at `v0` m/s for [`SETTLE`] s, brakes at `rate` m/s² to a standstill and
    /// stands for 60 s.
    pub fn braking(v0: u32, rate: u32) -> Self {
        let (v0, b) = (v0 as f32, rate as f32);
        let mut lead = vec![v0; SETTLE];
        let mut v = v0;
        while v > 0.0 {
            v = libm::fmaxf(0.0, v - b);
            lead.push(v);
        }
        lead.extend([0.0; 60]);
        Scenario::new(
            format!("brake-{v0}-at-{b}"),
            format!("the lead cruises at {v0} m/s, then brakes at {b} m/s² to a standstill"),
            lead,
        )
    }

    /// A queue: from a standstill, the lead accelerates at 0.5–1.5 m/s² to 5–15 m/s, cruises
    /// 10–40 s, brakes at 0.5–2 m/s² to a standstill and stands 2–20 s, again and again, for
    /// 1,200 s (every draw uniform, from stream 0 of `seed`).
    pub fn stop_and_go(seed: u64) -> Self {
        let mut rng = random::stream(seed, 0);
        let mut uniform = |lo: f64, hi: f64| (lo + (hi - lo) * random::unit_f64(&mut rng)) as f32;
        let mut lead = vec![0.0f32; 5];
        while lead.len() < profile::PROFILE_LEN {
            let (up, top, cruise) = (uniform(0.5, 1.5), uniform(5.0, 15.0), uniform(10.0, 40.0) as usize);
            let (down, stand) = (uniform(0.5, 2.0), uniform(2.0, 20.0) as usize);
            let mut v = 0.0f32;
            while v < top {
                v = libm::fminf(top, v + up);
                lead.push(v);
            }
            lead.extend(core::iter::repeat_n(top, cruise));
            while v > 0.0 {
                v = libm::fmaxf(0.0, v - down);
                lead.push(v);
            }
            lead.extend(core::iter::repeat_n(0.0, stand));
        }
        lead.truncate(profile::PROFILE_LEN);
        Scenario::new("stop-and-go".into(), format!("a queue of stops and restarts, 1,200 s (seed {seed})"), lead)
    }

    /// At 20 m/s, after [`SETTLE`] s a vehicle cuts in `gap` m ahead at `speed` m/s, holds its
    /// speed for 20 s, then accelerates at 1 m/s² back to 20 m/s and cruises for 120 s.
    pub fn cut_in(name: &str, gap: f32, speed: f32) -> Self {
        let mut lead = vec![20.0f32; SETTLE];
        lead.extend([speed; 20]);
        let mut v = speed;
        while v < 20.0 {
            v = libm::fminf(20.0, v + 1.0);
            lead.push(v);
        }
        lead.extend([20.0; 120]);
        let mut s =
            Scenario::new(name.into(), format!("at 20 m/s, a vehicle cuts in {gap} m ahead at {speed} m/s"), lead);
        s.cuts.push(Cut { step: SETTLE, gap: CutGap::At(gap) });
        s.threats = vec![SETTLE];
        s
    }

    /// At 20 m/s, after [`SETTLE`] s the lead changes lane and reveals a vehicle `beyond` m
    /// further ahead at `speed` m/s, which holds that speed for the remaining 120 s.
    pub fn cut_out(name: &str, beyond: f32, speed: f32) -> Self {
        let mut lead = vec![20.0f32; SETTLE];
        lead.extend([speed; 120]);
        let what = if speed == 0.0 { "a stopped vehicle".to_string() } else { format!("a vehicle at {speed} m/s") };
        let mut s = Scenario::new(
            name.into(),
            format!("at 20 m/s, the lead leaves and reveals {what} {beyond} m beyond it"),
            lead,
        );
        s.cuts.push(Cut { step: SETTLE, gap: CutGap::Beyond(beyond) });
        s.threats = vec![SETTLE];
        s
    }

    /// A follower's scenario in a platoon: `lead` is the speeds of the vehicle ahead.
    pub fn following(name: &str, lead: Vec<f32>, noise: Option<ReadingNoise>) -> Self {
        let mut s = Scenario::new(name.into(), "behind the vehicle ahead in a platoon".into(), lead);
        s.noise = noise;
        s
    }

    /// The same scenario read through [`ReadingNoise::radar`] of `seed`, named `NAME+noise`.
    pub fn with_noise(mut self, seed: u64) -> Self {
        self.name.push_str("+noise");
        self.description.push_str(&format!("; radar noise 0.3 m/s, 0.2 m (seed {seed})"));
        self.noise = Some(ReadingNoise::radar(seed));
        self
    }

    /// The largest drop of the lead's speed from one step to the next (m/s per step), the
    /// figure a braking contract bounds; cuts are not drops of one vehicle's speed and are left
    /// out.
    pub fn hardest_braking(&self) -> f32 {
        self.lead
            .windows(2)
            .enumerate()
            .filter(|(k, _)| !self.cuts.iter().any(|c| c.step == k + 1))
            .map(|(_, w)| w[0] - w[1])
            .fold(0.0, libm::fmaxf)
    }

    /// Whether the lead never brakes harder than [`CONTRACT_LEAD_BRAKING`] (cuts aside, as in
    /// [`Scenario::hardest_braking`]).
    pub fn brakes_within_contract(&self) -> bool {
        self.hardest_braking() <= CONTRACT_LEAD_BRAKING
    }

    /// The scenario of a suite name (see [`suite`]).
    ///
    /// # Errors
    ///
    /// [`Error::UnknownScenario`] naming it and the suite's names.
    pub fn from_name(name: &str) -> Result<Self> {
        suite().into_iter().find(|s| s.name == name).ok_or_else(|| Error::UnknownScenario { name: name.into() })
    }
}

/// The lead's braking that the safety contract allows (m/s², a drop of its speed per 1 s step;
/// docs/SEMANTICS.md §13): the ego's own authority. A lead that brakes within it is a threat from
/// the first step on; one that brakes harder is a threat only from when it begins to.
pub const CONTRACT_LEAD_BRAKING: f32 = 2.0;

/// The steps right after each step where the lead begins to brake harder than
/// [`CONTRACT_LEAD_BRAKING`]: where a controller first sees such a lead.
fn hard_braking_onsets(lead: &[f32]) -> Vec<usize> {
    let hard = |k: usize| k >= 1 && lead[k - 1] - lead[k] > CONTRACT_LEAD_BRAKING;
    (1..lead.len()).filter(|&k| hard(k) && !hard(k - 1)).map(|k| k + 1).filter(|&k| k < lead.len()).collect()
}

/// The suite without reading noise, in report order.
pub fn clean_suite() -> Vec<Scenario> {
    let mut s = vec![Scenario::paper(0)];
    s.extend(CYCLES.iter().map(|c| Scenario::cycle(c.0).expect("a vendored cycle")));
    s.push(Scenario::stop_and_go(SUITE_SEED));
    for v0 in BRAKE_SPEEDS {
        for rate in BRAKE_RATES {
            s.push(Scenario::braking(v0, rate));
        }
    }
    s.push(Scenario::cut_in("cut-in", 12.0, 15.0));
    s.push(Scenario::cut_in("cut-in-close", 5.0, 12.0));
    s.push(Scenario::cut_out("cut-out-stopped", 60.0, 0.0));
    s.push(Scenario::cut_out("cut-out-slow", 30.0, 5.0));
    s
}

/// The whole suite: each of [`clean_suite`] as it is and with [`ReadingNoise::radar`] of
/// [`SUITE_SEED`].
pub fn suite() -> Vec<Scenario> {
    clean_suite().into_iter().flat_map(|s| [s.clone(), s.with_noise(SUITE_SEED)]).collect()
}

/// The names of [`suite`], for messages.
pub fn suite_names() -> String {
    suite().iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cycles_are_the_vendored_files_as_given() {
        let udds = Scenario::cycle("udds").unwrap();
        let hwfet = Scenario::cycle("hwfet").unwrap();
        assert_eq!((udds.lead.len(), hwfet.lead.len()), (1370, 766));
        // Sample 21 of UDDS is the source's 1.341141759 m/s, parsed as f32.
        assert_eq!(udds.lead[21], "1.341141759".parse::<f32>().unwrap());
        let top = |s: &Scenario| s.lead.iter().copied().fold(0.0, f32::max);
        assert_eq!((top(&udds), top(&hwfet)), (25.347_58, 26.778_13));
        // Both brake at most 1.475 m/s² per step: within a 2 m/s² contract.
        assert!(udds.hardest_braking() < 1.48 && hwfet.hardest_braking() < 1.48);
        assert!(matches!(Scenario::cycle("ftp"), Err(Error::UnknownScenario { .. })));
    }

    #[test]
    fn a_braking_lead_settles_brakes_and_stands() {
        let s = Scenario::braking(20, 3);
        assert_eq!(s.name, "brake-20-at-3");
        assert_eq!(&s.lead[SETTLE - 1..SETTLE + 8], &[20.0, 17.0, 14.0, 11.0, 8.0, 5.0, 2.0, 0.0, 0.0]);
        assert_eq!(s.lead.len(), SETTLE + 7 + 60);
        assert_eq!(s.hardest_braking(), 3.0);
        // Braking beyond the contract is a threat from the step after the first braking step;
        // within it, the lead is one from the start.
        assert_eq!(s.threats, vec![SETTLE + 1]);
        assert_eq!(Scenario::braking(20, 2).threats, Vec::<usize>::new());
    }

    #[test]
    fn the_queue_is_seeded_bounded_and_stops() {
        let s = Scenario::stop_and_go(SUITE_SEED);
        assert_eq!(s, Scenario::stop_and_go(SUITE_SEED));
        assert_ne!(s.lead, Scenario::stop_and_go(1).lead);
        assert_eq!(s.lead.len(), 1200);
        assert!(s.lead.iter().all(|&v| (0.0..=15.0).contains(&v)));
        assert!(s.hardest_braking() <= 2.0);
        let stops = s.lead.windows(2).filter(|w| w[0] > 0.0 && w[1] == 0.0).count();
        assert!(stops >= 10, "{stops} stops");
    }

    #[test]
    fn cuts_change_the_gap_at_their_step() {
        let s = Scenario::cut_in("cut-in", 12.0, 15.0);
        assert_eq!(s.cuts, vec![Cut { step: SETTLE, gap: CutGap::At(12.0) }]);
        assert_eq!((s.lead[SETTLE - 1], s.lead[SETTLE]), (20.0, 15.0));
        // The cut is not a braking step of the lead.
        assert_eq!(s.hardest_braking(), 0.0);
        assert_eq!(CutGap::Beyond(60.0).resolve(25.0), 85.0);
        let o = Scenario::cut_out("cut-out-stopped", 60.0, 0.0);
        assert_eq!((o.lead[SETTLE], o.lead.len(), o.threats.clone()), (0.0, SETTLE + 120, vec![SETTLE]));
    }

    #[test]
    fn the_suite_names_each_scenario_once_with_and_without_noise() {
        let s = suite();
        assert_eq!(s.len(), 2 * clean_suite().len());
        let mut names: Vec<_> = s.iter().map(|s| s.name.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), s.len());
        for pair in s.chunks(2) {
            assert_eq!(pair[1].name, format!("{}+noise", pair[0].name));
            assert_eq!((pair[0].noise, pair[1].noise), (None, Some(ReadingNoise::radar(SUITE_SEED))));
            assert_eq!(pair[0].lead, pair[1].lead);
        }
        assert_eq!(Scenario::from_name("brake-30-at-6+noise").unwrap().noise, Some(ReadingNoise::radar(SUITE_SEED)));
        assert!(matches!(Scenario::from_name("nope"), Err(Error::UnknownScenario { .. })));
    }
}
