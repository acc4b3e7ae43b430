//! The scenario suite's evaluation (docs/SEMANTICS.md §13): every contender, behind the safety
//! envelope and without it, through every scenario of [`acc_host::scenario::suite`] and in
//! platoons; the report (`REPORT.md`, `scenarios.json`), one figure per scenario and the overview
//! grid (`acc-eval scenarios`, `acc-eval platoon`).

use std::{fmt::Write as _, path::Path};

use acc_core::{
    classical::OracleCth,
    dynamics::StepRecord,
    envelope::{Envelope, Watch},
    guard::frame_of,
    model::{self, NumberFormat},
    safety::ISO_MIN_TIME_GAP,
};
use acc_host::{
    files, parallel,
    policy::HostPolicy,
    qpolicy::QPolicy,
    scenario::{CONTRACT_LEAD_BRAKING, Scenario},
    scenario_run::{self, Driver, PlatoonRun, ScenarioRun, behind},
};
use plotters::prelude::*;

use crate::{
    Error, Result,
    anchors::Anchor,
    figures::{self, Chart, Series},
};

/// A controller the suite evaluates.
#[derive(Debug, Clone)]
pub enum Contender {
    /// A classical anchor.
    Anchor(Anchor),
    /// A float policy, as `acc-eval run` evaluates it.
    Float {
        /// Its name in the report.
        label: String,
        /// The policy.
        policy: HostPolicy,
    },
    /// A quantised policy through the firmware controller (guard, window, integer policy).
    Quant {
        /// Its name in the report.
        label: String,
        /// The policy.
        policy: QPolicy,
    },
}

/// The anchors every suite runs (the oracle needs a noise-free lead speed no scenario gives).
pub const ANCHORS: [Anchor; 3] = [Anchor::Idm, Anchor::Cth, Anchor::PredictedCth];

impl Contender {
    /// A model file, f32 or quantised (by its header), named after the two directories above it
    /// (`dagger-64x64/mixed-s0`) or, for a file in no run directory, its stem.
    ///
    /// # Errors
    ///
    /// The file cannot be read or decoded.
    pub fn load(path: &Path) -> Result<Contender> {
        let bytes = files::read(path)?;
        let header =
            model::read_header(&bytes).map_err(|error| acc_host::Error::Model { path: path.to_path_buf(), error })?;
        let parts: Vec<String> = path
            .parent()
            .into_iter()
            .flat_map(|p| p.iter().rev().take(2))
            .map(|c| c.to_string_lossy().into_owned())
            .collect();
        let stem = path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
        let base = match parts.as_slice() {
            [run, family] if run.contains("-s") => format!("{family}/{run}"),
            _ => stem.trim_end_matches(".accp").trim_end_matches(".q8").to_string(),
        };
        Ok(match header.number_format {
            NumberFormat::F32 => {
                Contender::Float { label: format!("{base} (float)"), policy: HostPolicy::decode(path, &bytes)? }
            }
            _ => Contender::Quant { label: format!("{base} (int8)"), policy: QPolicy::decode(path, &bytes)? },
        })
    }

    /// Its name in the report.
    pub fn label(&self) -> String {
        match self {
            Contender::Anchor(a) => a.name().to_string(),
            Contender::Float { label, .. } | Contender::Quant { label, .. } => label.clone(),
        }
    }

    /// `classical`, `float` or `int8`.
    pub const fn kind(&self) -> &'static str {
        match self {
            Contender::Anchor(_) => "classical",
            Contender::Float { .. } => "float",
            Contender::Quant { .. } => "int8",
        }
    }

    /// [`Contender::driver`] on an episode whose noise-free lead speed is `noise_free` (one
    /// sample per step): the oracle drives on it ([`Anchor::oracle_driver`], the tuned law); every
    /// other contender, causal, ignores it.
    pub fn driver_knowing<'a>(&'a self, envelope: Option<Envelope>, noise_free: &'a [f32]) -> Driver<'a> {
        match self {
            Contender::Anchor(Anchor::Oracle) => Anchor::oracle_driver(OracleCth::default(), envelope, noise_free),
            _ => self.driver(envelope),
        }
    }

    /// The contender as a fresh scenario driver behind `envelope` (or none). A quantised
    /// policy's envelope is the firmware controller's own, on the guard's values.
    ///
    /// # Panics
    ///
    /// For the oracle, which needs the noise-free lead speed ([`Contender::driver_knowing`]).
    pub fn driver(&self, envelope: Option<Envelope>) -> Driver<'_> {
        match self {
            Contender::Anchor(a) => a.driver(envelope).expect("the oracle drives through driver_knowing"),
            Contender::Float { policy, .. } => {
                let (mut c, mut watch) = (policy.controller(None), envelope.map(Watch::new));
                Box::new(move |o, a_prev| behind(watch.as_mut(), c.act(o, a_prev), &o))
            }
            Contender::Quant { policy, .. } => {
                let mut c = policy.controller(envelope);
                Box::new(move |o, _| {
                    let (a, rep) = c.step(&frame_of(&o));
                    (a as f32 / 1000.0, rep.envelope)
                })
            }
        }
    }
}

/// The run family of a contender's label, the seeds of one run directory's family together:
/// `dagger-64x64 (int8)` for `dagger-64x64/mixed-s3 (int8)`; an anchor's label is its own.
pub(crate) fn run_family(label: &str) -> String {
    match (label.split_once('/'), label.rsplit_once(' ')) {
        (Some((family, _)), Some((_, kind))) => format!("{family} {kind}"),
        _ => label.to_string(),
    }
}

/// `rows` grouped by the run family of their controller's `label` ([`run_family`]), the groups
/// in the order their first rows come.
pub(crate) fn by_run_family<'a, T>(
    rows: impl IntoIterator<Item = &'a T>,
    label: impl Fn(&T) -> &str,
) -> Vec<(String, Vec<&'a T>)> {
    let mut groups: Vec<(String, Vec<&'a T>)> = Vec::new();
    for r in rows {
        let g = run_family(label(r));
        match groups.iter_mut().find(|(name, _)| *name == g) {
            Some((_, members)) => members.push(r),
            None => groups.push((g, vec![r])),
        }
    }
    groups
}

/// A run family's `(reward, jerk variance)` pairs against tuned CTH's, as the reports print
/// them.
pub(crate) struct VersusCth {
    /// The mean reward.
    pub mean: f64,
    /// How many beat CTH's reward (`k of n`).
    pub beat: String,
    /// The smallest margin over CTH's reward.
    pub margin: String,
    /// The largest jerk variance as a multiple of CTH's.
    pub jerk: String,
}

impl VersusCth {
    /// The group `group`'s `scores` against CTH's `(reward, jerk variance)`: dashes (and 1.00)
    /// for CTH itself and without CTH to compare with.
    pub(crate) fn of(group: &str, scores: &[(f64, f64)], cth: Option<(f64, f64)>) -> Self {
        let mean = scores.iter().map(|s| s.0).sum::<f64>() / scores.len() as f64;
        match cth.filter(|_| group != "cth") {
            Some((reward, jerk)) => VersusCth {
                mean,
                beat: format!("{} of {}", scores.iter().filter(|s| s.0 > reward).count(), scores.len()),
                margin: format!("{:+.4}", scores.iter().map(|s| s.0 - reward).fold(f64::INFINITY, f64::min)),
                jerk: format!("{:.2}", scores.iter().map(|s| s.1 / jerk).fold(0.0, f64::max)),
            },
            None => VersusCth { mean, beat: "–".into(), margin: "–".into(), jerk: "1.00".into() },
        }
    }
}

/// One contender's run through one scenario: a row of the report and of `scenarios.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Row {
    /// The scenario's name.
    pub scenario: String,
    /// The contender's label.
    pub controller: String,
    /// `classical`, `float` or `int8`.
    pub kind: String,
    /// Whether the safety envelope was on.
    pub envelope: bool,
    /// Steps.
    pub steps: u64,
    /// Collision events.
    pub collision_events: u64,
    /// Of them, those some command sequence would have avoided.
    pub avoidable: u64,
    /// The largest closing speed at contact (m/s), 0 without one.
    pub max_impact_speed: f64,
    /// The largest of the least impact speeds full braking reaches at the unavoidable events (m/s).
    pub least_impact_speed: f64,
    /// The smallest gap (m).
    pub closest_gap: f64,
    /// The smallest time to collision (s).
    pub min_ttc: Option<f64>,
    /// The smallest time gap over steps above 0.5 m/s (s).
    pub min_time_gap: Option<f64>,
    /// Share of steps above 0.5 m/s at a time gap below 0.8 s (%).
    pub below_iso_pct: f64,
    /// Share of steps above 5 m/s at a time gap of 3 s or more: trailing far behind (%).
    pub trailing_pct: f64,
    /// Steps whose command the envelope lowered.
    pub interventions: u64,
    /// Mean step reward (the paper's reward).
    pub avg_reward: f64,
    /// Jerk variance ((m/s³)²).
    pub jerk_var: f64,
}

impl Row {
    fn of(scenario: &str, c: &Contender, envelope: bool, r: &ScenarioRun) -> Row {
        let s = &r.safety;
        let unavoidable = r.collisions.iter().filter(|c| c.unavoidable);
        Row {
            scenario: scenario.into(),
            controller: c.label(),
            kind: c.kind().into(),
            envelope,
            steps: s.steps,
            collision_events: s.collision_events,
            avoidable: r.avoidable_collisions() as u64,
            max_impact_speed: s.max_impact_speed,
            least_impact_speed: unavoidable.map(|c| c.least_impact_speed as f64).fold(0.0, f64::max),
            closest_gap: s.closest_gap,
            min_ttc: s.min_ttc,
            min_time_gap: s.min_time_gap,
            below_iso_pct: s.below_iso_pct(),
            trailing_pct: s.trailing_pct(),
            interventions: r.interventions,
            avg_reward: r.metrics.avg_reward,
            jerk_var: r.metrics.jerk_var,
        }
    }

    /// The cell colour class of the overview: no collision, unavoidable only, or avoidable.
    fn outcome(&self) -> Outcome {
        match (self.collision_events, self.avoidable) {
            (0, _) => Outcome::Clear,
            (_, 0) => Outcome::Unavoidable,
            _ => Outcome::Avoidable,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Outcome {
    Clear,
    Unavoidable,
    Avoidable,
}

/// One row per follower of a platoon run, for the report and `scenarios.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlatoonRow {
    /// The head's scenario.
    pub head: String,
    /// The contender's label (every follower runs it).
    pub controller: String,
    /// Whether the envelope was on.
    pub envelope: bool,
    /// Closest gap of each follower (m).
    pub closest_gaps: Vec<f64>,
    /// Collision events of each follower.
    pub collision_events: Vec<u64>,
    /// Of them, the avoidable ones.
    pub avoidable: Vec<u64>,
    /// Speed-deviation amplification of each follower over the vehicle ahead (≤ 1: shrinking).
    pub amplification: Vec<Option<f64>>,
}

impl PlatoonRow {
    fn of(head: &str, c: &Contender, envelope: bool, p: &PlatoonRun) -> Self {
        PlatoonRow {
            head: head.into(),
            controller: c.label(),
            envelope,
            closest_gaps: p.followers.iter().map(|f| f.safety.closest_gap).collect(),
            collision_events: p.followers.iter().map(|f| f.safety.collision_events).collect(),
            avoidable: p.followers.iter().map(|f| f.avoidable_collisions() as u64).collect(),
            amplification: p.amplification.clone(),
        }
    }
}

/// A platoon of `n` copies of `c` behind `head`, envelope on or off.
///
/// # Errors
///
/// A rollout error.
pub fn platoon(head: &Scenario, n: usize, c: &Contender, envelope: Option<Envelope>) -> Result<PlatoonRun> {
    Ok(scenario_run::platoon(head, n, || c.driver(envelope))?)
}

/// Everything the suite measured.
#[derive(Debug, Clone)]
pub struct SuiteResult {
    /// The scenarios, in report order.
    pub scenarios: Vec<Scenario>,
    /// The contenders' labels, in report order.
    pub controllers: Vec<String>,
    /// One row per scenario, contender and envelope setting (off first).
    pub rows: Vec<Row>,
    /// The envelope-on records of each scenario's figure contenders: `[scenario][i]`.
    traces: Vec<Vec<Trace>>,
    /// The platoon rows.
    pub platoons: Vec<PlatoonRow>,
}

/// A figure contender's label and its envelope-on records in one scenario.
type Trace = (String, Vec<StepRecord>);

/// The heads the report's platoons follow.
pub const PLATOON_HEADS: [&str; 3] = ["paper-seed-0", "udds", "hwfet"];

/// Which contenders a scenario's figure draws: the anchors, and each policy once (its int8
/// twin when there is one, as deployed).
fn in_figure(c: &Contender, all: &[Contender]) -> bool {
    match c {
        Contender::Float { label, .. } => {
            let twin = label.replace(" (float)", " (int8)");
            !all.iter().any(|o| o.label() == twin)
        }
        _ => true,
    }
}

/// Runs every contender with the envelope off and on through every scenario, and platoons of
/// `followers` behind [`PLATOON_HEADS`] (none when 0).
///
/// # Errors
///
/// A rollout error (a policy that commands a non-finite acceleration).
pub fn evaluate(scenarios: Vec<Scenario>, contenders: &[Contender], followers: usize) -> Result<SuiteResult> {
    let per_scenario = parallel::map(&scenarios, parallel::workers(), |s| -> Result<(Vec<Row>, Vec<Trace>)> {
        let (mut rows, mut traces) = (Vec::new(), Vec::new());
        for c in contenders {
            for envelope in [None, Some(Envelope::DEFAULT)] {
                let r = scenario_run::run(s, c.driver(envelope))?;
                rows.push(Row::of(&s.name, c, envelope.is_some(), &r));
                if envelope.is_some() && in_figure(c, contenders) {
                    traces.push((c.label(), r.records));
                }
            }
        }
        Ok((rows, traces))
    });
    let (mut rows, mut traces) = (Vec::new(), Vec::new());
    for r in per_scenario {
        let (r, t) = r?;
        rows.extend(r);
        traces.push(t);
    }
    let heads: Vec<Scenario> = if followers == 0 {
        Vec::new()
    } else {
        PLATOON_HEADS.iter().map(|h| Scenario::from_name(h)).collect::<Result<_, _>>()?
    };
    let jobs: Vec<(usize, usize, bool)> =
        (0..heads.len()).flat_map(|h| (0..contenders.len()).flat_map(move |c| [(h, c, false), (h, c, true)])).collect();
    let platoons = parallel::map(&jobs, parallel::workers(), |&(h, c, on)| -> Result<PlatoonRow> {
        let envelope = on.then_some(Envelope::DEFAULT);
        let p = platoon(&heads[h], followers, &contenders[c], envelope)?;
        Ok(PlatoonRow::of(&heads[h].name, &contenders[c], on, &p))
    })
    .into_iter()
    .collect::<Result<Vec<_>>>()?;
    Ok(SuiteResult {
        scenarios,
        controllers: contenders.iter().map(Contender::label).collect(),
        rows,
        traces,
        platoons,
    })
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:.digits$}"))
}

fn gaps_line(v: &[f64]) -> String {
    v.iter().map(|g| format!("{g:.1}")).collect::<Vec<_>>().join(" → ")
}

impl SuiteResult {
    fn rows_of<'a>(&'a self, scenario: &'a str, envelope: bool) -> impl Iterator<Item = &'a Row> + 'a {
        self.rows.iter().filter(move |r| r.scenario == scenario && r.envelope == envelope)
    }

    /// The report's opening answer, from the rows: who collides avoidably behind the envelope,
    /// within the contract and beyond it, and which scenarios' collisions no controller in that
    /// state could have avoided.
    fn in_short_md(&self) -> String {
        let within_names: Vec<&str> =
            self.scenarios.iter().filter(|s| s.brakes_within_contract()).map(|s| s.name.as_str()).collect();
        let within = |name: &str| within_names.contains(&name);
        let on: Vec<&Row> = self.rows.iter().filter(|r| r.envelope).collect();
        let clean_within = self
            .controllers
            .iter()
            .filter(|c| !on.iter().any(|r| &r.controller == *c && r.avoidable > 0 && within(&r.scenario)))
            .count();
        let beyond: Vec<String> = on
            .iter()
            .filter(|r| r.avoidable > 0 && !within(&r.scenario))
            .map(|r| format!("{} behind {}", r.controller, r.scenario))
            .collect();
        let unavoidable: Vec<&str> = self
            .scenarios
            .iter()
            .map(|s| s.name.as_str())
            .filter(|n| {
                let rows: Vec<&&Row> = on.iter().filter(|r| r.scenario == *n && r.collision_events > 0).collect();
                !rows.is_empty() && rows.iter().all(|r| r.avoidable == 0)
            })
            .collect();
        // The largest excess of an unavoidable collision's impact speed over the least one that
        // full braking from the threat allowed, behind the envelope.
        let excess = on
            .iter()
            .filter(|r| r.collision_events > 0 && r.avoidable == 0)
            .map(|r| (r.max_impact_speed - r.least_impact_speed, *r))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        let mut md = String::from("## In short\n\n");
        let _ = writeln!(
            md,
            "- Behind the envelope, **{clean_within} of {} controllers have no avoidable collision on any \
             scenario whose lead brakes within the contract** ({CONTRACT_LEAD_BRAKING} m/s² per step; \
             cuts included).",
            self.controllers.len()
        );
        let _ = writeln!(
            md,
            "- Avoidable collisions behind the envelope beyond the contract: {}.",
            if beyond.is_empty() { "none".to_string() } else { beyond.join("; ") }
        );
        let _ = writeln!(
            md,
            "- Scenarios where every collision behind the envelope was unavoidable from the state the \
             controller was in: {}.\n",
            if unavoidable.is_empty() { "none".to_string() } else { unavoidable.join(", ") }
        );
        match excess {
            Some((gap, r)) if gap > 0.05 => {
                let _ = writeln!(
                    md,
                    "- The impact speeds of unavoidable collisions behind the envelope exceed the least that \
                     full braking from the threat allowed by up to {gap:.1} m/s ({} behind {}: {:.1} against {:.1} m/s).\n",
                    r.controller, r.scenario, r.max_impact_speed, r.least_impact_speed
                );
            }
            Some(_) => {
                let _ = writeln!(
                    md,
                    "- Every unavoidable collision behind the envelope comes at the least impact speed full braking \
                     from the threat reaches (to 0.05 m/s): the envelope answers a lead it reads braking harder than \
                     the contract by full braking from that reading on (docs/SEMANTICS.md §8).\n"
                );
            }
            None => {}
        }
        md
    }

    /// `REPORT.md`: what the suite says, then a table per scenario; with `figures`, the links
    /// to the overview and to each scenario's figure.
    pub fn report_md(&self, command: &str, figures: bool) -> String {
        let mut md = String::new();
        let _ = writeln!(md, "# Scenario suite: every controller behind leads beyond the paper's sines\n");
        let _ = writeln!(
            md,
            "Written by `{command}`; every figure here is a \
             deterministic function of the committed policies and the suite, so the command rewrites \
             this directory byte for byte. Definitions: docs/SEMANTICS.md §13. The plant, reward \
             and metrics are the paper's (§4, §5, §9); after contact the plant goes on integrating \
             and only a gap that reopens and closes again is a new collision event.\n"
        );
        let _ = writeln!(
            md,
            "**Avoidable** collisions count against the controller: some command sequence within ±2 \
             m/s² would have kept the gap above 0 from the state before the threat it follows, given \
             the lead's actual trace (full braking is that sequence when any is). The threat of a lead \
             that brakes within the contract ({CONTRACT_LEAD_BRAKING} m/s² per step) is there from \
             the start; a lead braking harder, a cut-in and a cut-out are threats from the step a \
             controller first sees them. So an **unavoidable** collision is one no controller in that \
             state could have avoided — though a controller that followed further behind might not \
             have been in that state. The envelope is the deployed one (docs/SEMANTICS.md §8: its \
             contract, the proof that no lead within it can force a collision, its parameters; \
             ENVELOPE.md here: how often the paper's own lead breaks the contract and what the \
             envelope costs there); `int8` policies run through the firmware controller (sensor \
             guard, input window, integer policy, envelope) exactly as deployed.\n"
        );
        if figures {
            let _ = writeln!(md, "![overview](overview.png)\n");
        }
        md.push_str(&self.in_short_md());
        let _ = writeln!(md, "## Safe where?\n");
        let _ = writeln!(
            md,
            "Per controller, over the {} scenarios: those with an avoidable collision (and their \
             events), those whose only collisions were unavoidable, and the share of moving steps \
             below ISO 15622's 0.8 s time gap (median over scenarios).\n",
            self.scenarios.len()
        );
        let _ = writeln!(
            md,
            "| controller | kind | envelope | scenarios with avoidable collisions | avoidable events | unavoidable only | worst impact (m/s) | median % below 0.8 s |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        for name in &self.controllers {
            for envelope in [false, true] {
                let rows: Vec<&Row> =
                    self.rows.iter().filter(|r| &r.controller == name && r.envelope == envelope).collect();
                let bad: Vec<&str> =
                    rows.iter().filter(|r| r.outcome() == Outcome::Avoidable).map(|r| r.scenario.as_str()).collect();
                let events: u64 = rows.iter().map(|r| r.avoidable).sum();
                let unavoidable = rows.iter().filter(|r| r.outcome() == Outcome::Unavoidable).count();
                let impact = rows.iter().map(|r| r.max_impact_speed).fold(0.0, f64::max);
                let mut below: Vec<f64> = rows.iter().map(|r| r.below_iso_pct).collect();
                below.sort_by(f64::total_cmp);
                let median = below.get(below.len() / 2).copied().unwrap_or(0.0);
                let list = if bad.is_empty() {
                    "**none**".to_string()
                } else {
                    format!("{} ({})", bad.len(), short_list(&bad))
                };
                let _ = writeln!(
                    md,
                    "| {name} | {} | {} | {list} | {events} | {unavoidable} | {impact:.1} | {median:.1} |",
                    rows.first().map_or("", |r| r.kind.as_str()),
                    if envelope { "on" } else { "off" },
                );
            }
        }
        md.push('\n');
        md.push_str(&self.against_cth_md());
        if !self.platoons.is_empty() {
            md.push_str(&self.platoon_md());
        }
        let _ = writeln!(md, "## Scenario by scenario\n");
        for s in &self.scenarios {
            let hard = s.hardest_braking();
            let _ = writeln!(md, "### {}\n", s.name);
            let _ = writeln!(
                md,
                "{} ({} s; the lead's hardest braking {hard:.2} m/s², {} the contract{}).\n",
                capitalise(&s.description),
                s.lead.len(),
                if s.brakes_within_contract() { "within" } else { "beyond" },
                if s.cuts.is_empty() { "" } else { "; a cut is a threat outside it" },
            );
            // One figure per lead, drawn without the reading noise where both variants ran.
            let has_clean = self.scenarios.iter().any(|c| c.name == s.name.trim_end_matches("+noise"));
            let clean = if has_clean { s.name.trim_end_matches("+noise") } else { s.name.as_str() };
            if figures {
                let _ = writeln!(md, "![{clean}](figures/{clean}.png)\n");
            }
            let _ = writeln!(
                md,
                "| controller | envelope | collisions (avoidable) | impact / least (m/s) | closest gap (m) | min TTC (s) | min time gap (s) | % below 0.8 s | % at ≥ 3 s above 5 m/s | interventions | reward | jerk var |"
            );
            let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
            for envelope in [false, true] {
                for r in self.rows_of(&s.name, envelope) {
                    let collisions = match (r.collision_events, r.avoidable) {
                        (0, _) => "0".to_string(),
                        (n, 0) => format!("{n} (0)"),
                        (n, a) => format!("**{n} ({a})**"),
                    };
                    let impact = if r.collision_events == 0 {
                        "–".to_string()
                    } else {
                        format!("{:.1} / {:.1}", r.max_impact_speed, r.least_impact_speed)
                    };
                    let _ = writeln!(
                        md,
                        "| {} | {} | {collisions} | {impact} | {:.2} | {} | {} | {:.1} | {:.1} | {} | {:.3} | {:.3} |",
                        r.controller,
                        if envelope { "on" } else { "off" },
                        r.closest_gap,
                        opt(r.min_ttc, 1),
                        opt(r.min_time_gap, 2),
                        r.below_iso_pct,
                        r.trailing_pct,
                        r.interventions,
                        r.avg_reward,
                        r.jerk_var,
                    );
                }
            }
            md.push('\n');
        }
        md
    }

    /// Per scenario behind the envelope, the runs of each run family together against tuned
    /// CTH's, as the families report groups them: the mean reward, how many beat CTH, the smallest
    /// margin, the largest jerk variance as a multiple of CTH's, the largest share trailing far
    /// behind.
    fn against_cth_md(&self) -> String {
        let mut md = String::from("## Against tuned CTH\n\n");
        let _ = writeln!(
            md,
            "Behind the envelope, per scenario, the runs of a run family together (its seeds): their mean \
             reward per step, how many beat tuned CTH's reward there, the smallest margin, the largest \
             jerk variance as a multiple of CTH's, and the largest share of moving steps (above 5 m/s) \
             at a time gap of 3 s or more.\n"
        );
        let _ = writeln!(
            md,
            "| scenario | controllers | runs | mean reward | beat CTH | smallest margin | jerk var ÷ CTH | % at ≥ 3 s above 5 m/s |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        for s in &self.scenarios {
            let cth = self.rows_of(&s.name, true).find(|r| r.controller == "cth");
            for (g, rs) in &by_run_family(self.rows_of(&s.name, true), |r| &r.controller) {
                let scores: Vec<(f64, f64)> = rs.iter().map(|r| (r.avg_reward, r.jerk_var)).collect();
                let VersusCth { mean, beat, margin, jerk } =
                    VersusCth::of(g, &scores, cth.map(|c| (c.avg_reward, c.jerk_var)));
                let _ = writeln!(
                    md,
                    "| {} | {g} | {} | {mean:.4} | {beat} | {margin} | {jerk} | {:.1} |",
                    s.name,
                    rs.len(),
                    rs.iter().map(|r| r.trailing_pct).fold(0.0, f64::max),
                );
            }
        }
        md.push('\n');
        md
    }

    fn platoon_md(&self) -> String {
        let mut md = String::new();
        let followers = self.platoons.first().map_or(0, |p| p.closest_gaps.len());
        let _ = writeln!(md, "## Platoons of {followers}\n");
        let _ = writeln!(
            md,
            "Follower 1 behind the head's lead, follower *i* behind follower *i − 1*, every follower \
             the same controller. Closest gap of each follower, collision events over the platoon \
             (avoidable), and the largest speed-deviation amplification from one follower to the \
             next (≤ 1: disturbances shrink down the platoon).\n"
        );
        let _ = writeln!(
            md,
            "| head | controller | envelope | closest gap per follower (m) | collisions (avoidable) | max amplification |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        for p in &self.platoons {
            let events: u64 = p.collision_events.iter().sum();
            let avoidable: u64 = p.avoidable.iter().sum();
            let amp = p.amplification.iter().flatten().copied().fold(f64::NAN, f64::max);
            let collisions = if events == 0 { "0".to_string() } else { format!("**{events} ({avoidable})**") };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {collisions} | {} |",
                p.head,
                p.controller,
                if p.envelope { "on" } else { "off" },
                gaps_line(&p.closest_gaps),
                if amp.is_nan() { "–".into() } else { format!("{amp:.2}") },
            );
        }
        md.push('\n');
        md
    }

    /// `scenarios.json`: the scenarios, every row and every platoon row.
    pub fn json(&self) -> String {
        #[derive(serde::Serialize)]
        struct ScenarioInfo<'a> {
            name: &'a str,
            description: &'a str,
            steps: usize,
            hardest_braking: f32,
            cuts: usize,
            reading_noise: bool,
        }
        #[derive(serde::Serialize)]
        struct File<'a> {
            contract_lead_braking: f32,
            iso_min_time_gap: f64,
            scenarios: Vec<ScenarioInfo<'a>>,
            rows: &'a [Row],
            platoons: &'a [PlatoonRow],
        }
        let scenarios = self
            .scenarios
            .iter()
            .map(|s| ScenarioInfo {
                name: &s.name,
                description: &s.description,
                steps: s.lead.len(),
                hardest_braking: s.hardest_braking(),
                cuts: s.cuts.len(),
                reading_noise: s.noise.is_some(),
            })
            .collect();
        let file = File {
            contract_lead_braking: CONTRACT_LEAD_BRAKING,
            iso_min_time_gap: ISO_MIN_TIME_GAP,
            scenarios,
            rows: &self.rows,
            platoons: &self.platoons,
        };
        serde_json::to_string_pretty(&file).expect("plain data serialises") + "\n"
    }

    /// Writes `REPORT.md`, `scenarios.json` and, with `figures`, `overview.png` and
    /// `figures/NAME.png` into `dir` (one figure per lead: a noisy variant shares its clean
    /// twin's).
    ///
    /// # Errors
    ///
    /// A file or figure that cannot be written.
    pub fn write(&self, dir: &Path, command: &str, figures: bool) -> Result<()> {
        files::write_atomic(&dir.join("REPORT.md"), self.report_md(command, figures).as_bytes())?;
        files::write_atomic(&dir.join("scenarios.json"), self.json().as_bytes())?;
        if !figures {
            return Ok(());
        }
        let figures_dir = dir.join("figures");
        files::create_dir(&figures_dir)?;
        // A noisy variant shares its clean twin's figure, drawn only when the twin is not here.
        let has = |name: &str| self.scenarios.iter().any(|s| s.name == name);
        let drawn = |s: &Scenario| s.noise.is_none() || !has(s.name.trim_end_matches("+noise"));
        for (s, traces) in self.scenarios.iter().zip(&self.traces).filter(|(s, _)| drawn(s)) {
            figures::write_png(&figures_dir.join(&s.name), &scenario_charts(s, traces), (1000, 300))?;
        }
        self.write_overview(&dir.join("overview.png"))
    }

    fn write_overview(&self, path: &Path) -> Result<()> {
        let tmp = path.with_extension("tmp.png");
        self.draw_overview(&tmp).map_err(|message| Error::Figure { path: path.into(), message })?;
        std::fs::rename(&tmp, path).map_err(files::io_err(path)).map_err(Error::from)
    }

    /// The grid: a row per scenario, a column per controller, envelope off on the left and on on
    /// the right; green no collision, amber only unavoidable ones, red an avoidable one.
    fn draw_overview(&self, path: &Path) -> std::result::Result<(), String> {
        figures::register_fonts();
        let (cell_w, cell_h, left, top) = (30i32, 18i32, 170i32, 250i32);
        let cols = self.controllers.len() as i32;
        let gap = 40;
        let width = left + 2 * cols * cell_w + gap + 20;
        let height = top + self.scenarios.len() as i32 * cell_h + 60;
        let root = BitMapBackend::new(path, (width as u32, height as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let text = |size| (figures::FONT, size).into_font().color(&BLACK);
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        root.draw(&Text::new("Collisions per scenario and controller", (10, 8), text(20))).map_err(e)?;
        for (half, label) in [(0, "envelope off"), (1, "envelope on")] {
            let x0 = left + half * (cols * cell_w + gap);
            root.draw(&Text::new(label, (x0, 36), text(16))).map_err(e)?;
            for (j, name) in self.controllers.iter().enumerate() {
                let x = x0 + j as i32 * cell_w + cell_w / 2 - 6;
                let style = text(12).transform(FontTransform::Rotate270);
                root.draw(&Text::new(name.as_str(), (x, top - 6), style)).map_err(e)?;
            }
            for (i, s) in self.scenarios.iter().enumerate() {
                let y = top + i as i32 * cell_h;
                if half == 0 {
                    root.draw(&Text::new(s.name.as_str(), (8, y + 3), text(12))).map_err(e)?;
                }
                for (j, name) in self.controllers.iter().enumerate() {
                    let Some(r) = self
                        .rows
                        .iter()
                        .find(|r| r.scenario == s.name && &r.controller == name && r.envelope == (half == 1))
                    else {
                        continue;
                    };
                    let colour = match r.outcome() {
                        Outcome::Clear => RGBColor(120, 190, 120),
                        Outcome::Unavoidable => RGBColor(240, 190, 80),
                        Outcome::Avoidable => RGBColor(215, 60, 50),
                    };
                    let x = x0 + j as i32 * cell_w;
                    root.draw(&Rectangle::new([(x + 1, y + 1), (x + cell_w - 1, y + cell_h - 1)], colour.filled()))
                        .map_err(e)?;
                }
            }
        }
        let y = top + self.scenarios.len() as i32 * cell_h + 20;
        for (k, (label, colour)) in [
            ("no collision", RGBColor(120, 190, 120)),
            ("only unavoidable collisions", RGBColor(240, 190, 80)),
            ("an avoidable collision", RGBColor(215, 60, 50)),
        ]
        .into_iter()
        .enumerate()
        {
            let x = 10 + k as i32 * 260;
            root.draw(&Rectangle::new([(x, y), (x + 14, y + 14)], colour.filled())).map_err(e)?;
            root.draw(&Text::new(label, (x + 20, y), text(13))).map_err(e)?;
        }
        root.present().map_err(|e| e.to_string())
    }
}

/// The first few names of a list, then how many more.
fn short_list(names: &[&str]) -> String {
    const SHOWN: usize = 4;
    let mut s = names.iter().take(SHOWN).copied().collect::<Vec<_>>().join(", ");
    if names.len() > SHOWN {
        let _ = write!(s, ", … {} more", names.len() - SHOWN);
    }
    s
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next().map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
}

/// A scenario's two panels: every figure contender's gap, and the lead's and their speeds.
fn scenario_charts(s: &Scenario, traces: &[Trace]) -> [Chart; 2] {
    let runs: Vec<(String, &[StepRecord])> = traces.iter().map(|(l, r)| (l.clone(), r.as_slice())).collect();
    gap_and_speed_charts(
        (format!("{}: gap, envelope on", s.name), format!("{}: speeds", s.name)),
        ("lead (true)", &s.lead),
        &runs,
    )
}

/// A platoon's two panels: each follower's gap and speed.
pub fn platoon_charts(head: &Scenario, label: &str, p: &PlatoonRun) -> [Chart; 2] {
    let runs: Vec<(String, &[StepRecord])> =
        p.followers.iter().enumerate().map(|(i, r)| (format!("follower {}", i + 1), r.records.as_slice())).collect();
    gap_and_speed_charts(
        (format!("Platoon of {} × {label} behind {}: gaps", p.followers.len(), head.name), "speeds".into()),
        ("head", &head.lead),
        &runs,
    )
}

/// The gap of each run over time, and the lead's and each run's speed, in one colour per run
/// across both panels (the lead in black).
fn gap_and_speed_charts(
    (gap_title, speed_title): (String, String),
    (lead_label, lead): (&str, &[f32]),
    runs: &[(String, &[StepRecord])],
) -> [Chart; 2] {
    let line = |label: &str, r: &[StepRecord], f: fn(&StepRecord) -> f32| Series {
        label: label.into(),
        points: r.iter().enumerate().map(|(k, x)| (k as f64, f(x) as f64)).collect(),
        dots: false,
    };
    let gap = Chart {
        title: gap_title,
        x_label: "time (s)".into(),
        y_label: "gap d (m)".into(),
        series: runs.iter().map(|(l, r)| line(l, r, |x| x.d)).collect(),
        hlines: vec![(0.0, "contact".into())],
        wide_palette: true,
        palette_offset: 1,
        ..Chart::default()
    };
    let lead = Series {
        label: lead_label.into(),
        points: lead.iter().enumerate().map(|(k, &v)| (k as f64, v as f64)).collect(),
        dots: false,
    };
    let speed = Chart {
        title: speed_title,
        x_label: "time (s)".into(),
        y_label: "speed (m/s)".into(),
        series: std::iter::once(lead).chain(runs.iter().map(|(l, r)| line(l, r, |x| x.v))).collect(),
        wide_palette: true,
        ..Chart::default()
    };
    [gap, speed]
}

/// A platoon's table, one line per follower.
pub fn platoon_table(p: &PlatoonRun) -> String {
    let mut md = String::from(
        "| follower | closest gap (m) | collisions (avoidable) | min time gap (s) | amplification |\n|---|---|---|---|---|\n",
    );
    for (i, (f, a)) in p.followers.iter().zip(&p.amplification).enumerate() {
        let _ = writeln!(
            md,
            "| {} | {:.2} | {} ({}) | {} | {} |",
            i + 1,
            f.safety.closest_gap,
            f.safety.collision_events,
            f.avoidable_collisions(),
            opt(f.safety.min_time_gap, 2),
            opt(*a, 3),
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_families_group_the_seeds_of_a_run_family() {
        assert_eq!(run_family("dagger-64x64/mixed-s3 (int8)"), "dagger-64x64 (int8)");
        assert_eq!(run_family("cth"), "cth");
        assert_eq!(run_family("cth-predicted"), "cth-predicted");
    }

    #[test]
    fn a_group_against_cth_by_hand() {
        let scores = [(-0.50, 2.0), (-0.60, 1.0), (-0.45, 3.0)];
        let show = |v: VersusCth| (format!("{:.4}", v.mean), v.beat, v.margin, v.jerk);
        let got = show(VersusCth::of("dagger", &scores, Some((-0.52, 2.0))));
        assert_eq!(got, ("-0.5167".into(), "2 of 3".into(), "-0.0800".into(), "1.50".into()));
        // Without CTH, and for CTH itself: dashes.
        let dashes = ("-0.5167".into(), "–".into(), "–".into(), "1.00".into());
        assert_eq!(show(VersusCth::of("dagger", &scores, None)), dashes);
        assert_eq!(show(VersusCth::of("cth", &scores, Some((-0.52, 2.0)))), dashes);
    }
}
