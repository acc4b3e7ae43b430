//! What a set of runs says about the paper's question (does the order of the levels matter?):
//! the two planned contrasts (curriculum against baseline and against anti), every other pair
//! of schedules as exploratory contrasts, per-schedule aggregates with BCa intervals, and the
//! matrix of the probability of improvement.
//!
//! A contrast compares two schedules seed by seed when they have the same seeds ([`Design`]):
//! the Wilcoxon signed-rank test ([`signed_rank`]) and the median advantage with the sign
//! test's interval ([`median_difference`]); otherwise as two samples (the permutation test of
//! `P(X > Y) = 0.5`, the Hodges–Lehmann shift). Holm's correction runs within each [`Family`]; a
//! difference is called when the adjusted p is below [`ALPHA`] ([`Verdict`]). Beside each
//! planned contrast, the smallest advantage the seeds would detect.

use std::fmt::Write as _;

use acc_core::metrics::Segment;
use acc_host::rows::{self, Best, Row};

use crate::{
    compare::{RunResult, group},
    stats::{
        self, Shift, bca_ci_of, hodges_lehmann, holm, iqm, mean, median, median_difference, minimum_detectable_paired,
        minimum_detectable_unpaired, permutation_p_value, probability_of_improvement, probability_of_improvement_ci,
        signed_rank,
    },
};

/// Bootstrap resamples of the probability of improvement's interval (the aggregates' BCa
/// intervals take [`stats::RESAMPLES`]).
const POI_RESAMPLES: usize = 10_000;
/// The level of every test here: a difference is called when its Holm-adjusted p is below it.
pub const ALPHA: f64 = 0.05;

/// One number per run: a metric of the overall test sequence, on the training profiles or
/// averaged over the held-out profile seeds.
#[derive(Debug, Clone, Copy)]
pub struct Score {
    /// The metric's table row (one of [`acc_host::rows::ROWS`]).
    pub metric: &'static Row,
    /// The held-out profiles' mean (`true`) or the training profiles' score.
    pub held_out: bool,
}

impl Score {
    /// The overall average reward on the training profiles.
    pub const REWARD: Score = Score { metric: &rows::AVG_REWARD, held_out: false };
    /// The overall average reward on the held-out profiles.
    pub const HELD_OUT_REWARD: Score = Score { metric: &rows::AVG_REWARD, held_out: true };

    /// The table row of the metric.
    pub fn row(&self) -> &'static Row {
        self.metric
    }

    /// The run's score, when it has one (held-out scores need the held-out evaluations).
    pub fn of(&self, run: &RunResult) -> Option<f64> {
        if self.held_out {
            run.held_out_score(self.row(), Segment::Overall)
        } else {
            (self.row().get)(&run.metrics.overall)
        }
    }

    /// "overall average reward, held-out profiles".
    pub fn describe(&self) -> String {
        let set = if self.held_out { "held-out profiles" } else { "training profiles" };
        format!("overall {}, {set}", self.metric.label.to_lowercase().replace("avg.", "average"))
    }

    /// The run's score turned so that larger is better (MAE and the like negated).
    fn oriented(&self, run: &RunResult) -> Option<f64> {
        let v = self.of(run)?;
        Some(match self.row().best {
            Best::Min => -v,
            Best::MinAbs => -v.abs(),
            Best::Max | Best::None => v,
        })
    }
}

/// How the runs of two schedules are matched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Design {
    /// Both schedules have one run of each of the same `seeds` seeds: compared seed by seed
    /// (runs of one seed share their random stream and, where the levels agree, their beginning).
    Paired {
        /// The seeds in common.
        seeds: usize,
    },
    /// The seeds differ: compared as two independent samples.
    Unpaired,
}

/// Which family of tests a contrast belongs to; Holm's correction runs within a family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// The paper's question, fixed before the data: curriculum against baseline and against anti.
    Planned,
    /// Every other pair of schedules.
    Exploratory,
}

/// What a contrast's test says after Holm's correction within its family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The adjusted p is below [`ALPHA`] and the test statistic points to X.
    Better,
    /// The adjusted p is below [`ALPHA`] and the test statistic points to Y.
    Worse,
    /// The adjusted p is [`ALPHA`] or more: no detectable difference (not proof of equality).
    NoDifference,
}

/// The comparison of two schedules on one score.
#[derive(Debug, Clone, PartialEq)]
pub struct Contrast {
    /// The first schedule.
    pub x: String,
    /// The second schedule.
    pub y: String,
    /// Seed by seed or as two samples.
    pub design: Design,
    /// Runs of X and of Y that have the score.
    pub n: (usize, usize),
    /// `P(X > Y)` over every pair of a run of X and a run of Y, ties counted half (rliable's
    /// probability of improvement, a description whatever the design).
    pub p: f64,
    /// Its 95 % stratified-bootstrap interval.
    pub ci: (f64, f64),
    /// Paired: the seeds on which X's run scores better than Y's, and those on which Y's does
    /// (ties count for neither).
    pub wins: Option<(usize, usize)>,
    /// X's advantage over Y in the metric's units (> 0: X better; for a metric where lower is
    /// better, Y − X) with its distribution-free interval: paired, the median difference and the
    /// sign test's interval ([`median_difference`]); unpaired, the Hodges–Lehmann shift
    /// ([`hodges_lehmann`]).
    pub advantage: Shift,
    /// The two-sided p-value: the signed-rank test of the paired differences, or the
    /// permutation test of `P(X > Y) = 0.5` (Mann–Whitney) when unpaired.
    pub p_value: f64,
    /// Whether the test statistic leans to X (W⁺ above its null mean, or `P(X > Y)` above 0.5).
    pub leans_x: bool,
    /// `p_value` after Holm's correction within the family it was tested in.
    pub adjusted: f64,
    /// The smallest advantage the runs present would detect, two-sided at 5 % with 80 % power
    /// ([`minimum_detectable_paired`], [`minimum_detectable_unpaired`]).
    pub detectable: f64,
}

impl Contrast {
    /// The verdict of the adjusted p.
    pub fn verdict(&self) -> Verdict {
        match (self.adjusted < ALPHA, self.leans_x) {
            (false, _) => Verdict::NoDifference,
            (true, true) => Verdict::Better,
            (true, false) => Verdict::Worse,
        }
    }

    /// The contrast written the way round that its test statistic leans (the leader first).
    pub fn leader_first(&self) -> Contrast {
        if self.leans_x { self.clone() } else { self.flipped() }
    }

    /// The same contrast from the other side.
    pub fn flipped(&self) -> Contrast {
        let a = self.advantage;
        Contrast {
            x: self.y.clone(),
            y: self.x.clone(),
            design: self.design,
            n: (self.n.1, self.n.0),
            p: 1.0 - self.p,
            ci: (1.0 - self.ci.1, 1.0 - self.ci.0),
            wins: self.wins.map(|(x, y)| (y, x)),
            advantage: Shift { estimate: -a.estimate, ci: (-a.ci.1, -a.ci.0), coverage: a.coverage },
            p_value: self.p_value,
            leans_x: !self.leans_x,
            adjusted: self.adjusted,
            detectable: self.detectable,
        }
    }

    /// "curriculum vs baseline: better on 3 of 10 seeds, median advantage -0.049 [-0.180, 0.056]
    /// (exact 97.9 %), P(curriculum > baseline) = 0.31 [0.07, 0.57], signed-rank p = 0.322, Holm
    /// 0.645", the values formatted as `row` prints them.
    pub fn describe(&self, row: &Row) -> String {
        let v = |x: f64| rows::format_value(row, Some(x));
        let a = self.advantage;
        let (seeds, shift, test) = match (self.design, self.wins) {
            (Design::Paired { seeds }, Some((w, _))) => {
                (format!("better on {w} of {seeds} seeds, "), "median advantage", "signed-rank")
            }
            _ => (String::new(), "Hodges–Lehmann advantage", "permutation"),
        };
        format!(
            "{} vs {}: {seeds}{shift} {} [{}, {}] (exact {:.1} %), P({} > {}) = {:.2} [{:.2}, {:.2}], {test} p = {}, Holm {}",
            self.x,
            self.y,
            v(a.estimate),
            v(a.ci.0),
            v(a.ci.1),
            100.0 * a.coverage,
            self.x,
            self.y,
            self.p,
            self.ci.0,
            self.ci.1,
            p_text(self.p_value),
            p_text(self.adjusted)
        )
    }
}

/// The paper's question as two planned contrasts, each in column order (curriculum first).
pub const PLANNED: [(&str, &str); 2] = {
    use acc_host::schedule_names::{ANTI, BASELINE, CURRICULUM};
    [(CURRICULUM, BASELINE), (CURRICULUM, ANTI)]
};

/// A p-value as the report prints it: three decimals, or "< 0.001".
fn p_text(p: f64) -> String {
    if p < 0.001 { "< 0.001".into() } else { format!("{p:.3}") }
}

/// One schedule's runs that have the score: `(seed, oriented score)`, in run order.
type Scored = (String, Vec<(u64, f64)>);

/// The oriented scores of each schedule with at least two scored runs, in column order.
fn scored(runs: &[RunResult], score: Score) -> Vec<Scored> {
    group(runs)
        .into_iter()
        .map(|(k, rs)| (k, rs.iter().filter_map(|r| Some((r.seed, score.oriented(r)?))).collect::<Vec<_>>()))
        .filter(|(_, v)| v.len() > 1)
        .collect()
}

/// The scores alone.
fn values(v: &[(u64, f64)]) -> Vec<f64> {
    v.iter().map(|&(_, s)| s).collect()
}

/// `P(X > Y)` of two sets of oriented scores and its interval, from stream 1 of seed 0.
fn improvement(x: &[f64], y: &[f64]) -> (f64, (f64, f64)) {
    (probability_of_improvement(x, y), probability_of_improvement_ci(x, y, POI_RESAMPLES, 0))
}

/// [`improvement`] of `all[i]` over `all[j]`, always resampled in column order and mirrored when
/// `i` comes after `j`, as [`contrast_at`] does: the matrix needs no more of a contrast.
fn improvement_at(all: &[Scored], i: usize, j: usize) -> (f64, (f64, f64)) {
    let (a, b) = (values(&all[i.min(j)].1), values(&all[i.max(j)].1));
    let (p, (lo, hi)) = improvement(&a, &b);
    if i < j { (p, (lo, hi)) } else { (1.0 - p, (1.0 - hi, 1.0 - lo)) }
}

/// The paired differences X − Y by seed, when both sides have exactly the same seeds once each.
fn paired_differences(a: &[(u64, f64)], b: &[(u64, f64)]) -> Option<Vec<f64>> {
    let mut a = a.to_vec();
    let mut b = b.to_vec();
    a.sort_by_key(|&(s, _)| s);
    b.sort_by_key(|&(s, _)| s);
    let same =
        a.len() == b.len() && a.iter().zip(&b).all(|(p, q)| p.0 == q.0) && a.windows(2).all(|w| w[0].0 != w[1].0);
    same.then(|| a.iter().zip(&b).map(|(p, q)| p.1 - q.1).collect())
}

/// The contrast of two scored schedules, not yet corrected (`adjusted` is the raw p).
fn contrast((x, a): &Scored, (y, b): &Scored) -> Contrast {
    let (va, vb) = (values(a), values(b));
    let (p, ci) = improvement(&va, &vb);
    let (design, wins, advantage, p_value, leans_x, detectable) = match paired_differences(a, b) {
        Some(d) => {
            let test = signed_rank(&d);
            let wins = (d.iter().filter(|&&v| v > 0.0).count(), d.iter().filter(|&&v| v < 0.0).count());
            let null_mean = (test.n * (test.n + 1)) as f64 / 4.0;
            let shift = median_difference(&d, 0.95);
            (
                Design::Paired { seeds: d.len() },
                Some(wins),
                shift,
                test.p_value,
                test.w_plus > null_mean,
                minimum_detectable_paired(&d),
            )
        }
        None => (
            Design::Unpaired,
            None,
            hodges_lehmann(&va, &vb, 0.95),
            permutation_p_value(&va, &vb, 0),
            p > 0.5,
            minimum_detectable_unpaired(&va, &vb),
        ),
    };
    Contrast {
        x: x.clone(),
        y: y.clone(),
        design,
        n: (a.len(), b.len()),
        p,
        ci,
        wins,
        advantage,
        p_value,
        leans_x,
        adjusted: p_value,
        detectable,
    }
}

/// The contrast of `all[i]` with `all[j]`, always computed in column order (the earlier
/// schedule first) and flipped when `i` comes after `j`: one bootstrap per unordered pair, so
/// `P(X > Y)` and `P(Y > X)` sum to 1 and their intervals mirror each other wherever a pair is
/// printed (the contrasts and both halves of the matrix).
fn contrast_at(all: &[Scored], i: usize, j: usize) -> Contrast {
    if i < j { contrast(&all[i], &all[j]) } else { contrast(&all[j], &all[i]).flipped() }
}

/// Holm's correction over `family`, in place.
fn correct(family: &mut [Contrast]) {
    let adjusted = holm(&family.iter().map(|c| c.p_value).collect::<Vec<_>>());
    family.iter_mut().zip(adjusted).for_each(|(c, a)| c.adjusted = a);
}

/// Compares schedule `x` with `y` on `score`, uncorrected (`adjusted` = `p_value`); `None`
/// unless both have two scored runs or more.
pub fn compare(runs: &[RunResult], score: Score, x: &str, y: &str) -> Option<Contrast> {
    let all = scored(runs, score);
    let find = |name: &str| all.iter().position(|(k, _)| k == name);
    Some(contrast_at(&all, find(x)?, find(y)?))
}

/// The contrasts of `family` on `score`, each in column order, Holm-corrected together: the
/// [`PLANNED`] pairs present, or every other unordered pair of schedules with two scored runs.
pub fn contrasts(runs: &[RunResult], score: Score, family: Family) -> Vec<Contrast> {
    let all = scored(runs, score);
    let planned = |x: &str, y: &str| PLANNED.iter().any(|&(a, b)| (a, b) == (x, y) || (a, b) == (y, x));
    let mut out = Vec::new();
    for i in 0..all.len() {
        for j in i + 1..all.len() {
            if planned(&all[i].0, &all[j].0) == (family == Family::Planned) {
                out.push(contrast_at(&all, i, j));
            }
        }
    }
    if family == Family::Planned {
        // In the order of the question, not of the columns.
        out.sort_by_key(|c| PLANNED.iter().position(|&(a, b)| (a, b) == (c.x.as_str(), c.y.as_str())));
    }
    correct(&mut out);
    out
}

/// The matrix `P(row > column)` on `score` for every schedule with two runs or more (empty when
/// fewer than two such schedules).
pub fn improvement_md(runs: &[RunResult], score: Score) -> String {
    let all = scored(runs, score);
    if all.len() < 2 {
        return String::new();
    }
    let better = if score.row().best == Best::Max { "higher" } else { "better (lower)" };
    let mut s = format!(
        "### Probability of improvement, {}\n\nCell: P(row > column), the chance that a run of the row's schedule scores {better} than one of the column's (ties count half; 0.5 = no difference) [95 % stratified bootstrap].\n\n",
        score.describe()
    );
    let _ = writeln!(s, "| | {} |", all.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(all.len()));
    for (i, (x, _)) in all.iter().enumerate() {
        let cells: Vec<String> = (0..all.len())
            .map(|j| {
                if i == j {
                    return "–".into();
                }
                let (p, (lo, hi)) = improvement_at(&all, i, j);
                format!("{p:.2} [{lo:.2}, {hi:.2}]")
            })
            .collect();
        let _ = writeln!(s, "| {x} | {} |", cells.join(" | "));
    }
    s.push('\n');
    s
}

/// A statistic over seeds.
type Statistic = fn(&[f64]) -> f64;

/// The statistics of the aggregate table, by name.
const STATISTICS: [(&str, Statistic); 3] = [("mean", mean), ("median", median), ("IQM", iqm)];

/// The headline metrics of the aggregate table.
const AGGREGATE_METRICS: [&Row; 4] = [&rows::AVG_REWARD, &rows::SAFE_ZONE, &rows::MAE, &rows::MIN_TIME_GAP];

/// Per schedule, the mean, median and IQM of each headline metric (overall test sequence) with
/// their 95 % BCa bootstrap intervals over seeds: one table on the training profiles and, when the
/// runs have them, one on the held-out profiles.
pub fn aggregates_md(runs: &[RunResult]) -> String {
    let groups = group(runs);
    let mut s = String::new();
    for held_out in [false, true] {
        if held_out && runs.iter().all(|r| r.held_out.is_empty()) {
            continue;
        }
        let set =
            if held_out { "held-out profiles (mean of the 5 held-out seeds per run)" } else { "training profiles" };
        let _ = writeln!(
            s,
            "### Aggregates over seeds, {set}\n\nCell: statistic [95 % BCa bootstrap interval over seeds] (n runs).\n"
        );
        let _ = writeln!(s, "| metric | {} |", groups.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(groups.len()));
        for metric in AGGREGATE_METRICS {
            let score = Score { metric, held_out };
            let row = score.row();
            for (name, statistic) in STATISTICS {
                let cells: Vec<String> = groups
                    .iter()
                    .map(|(_, rs)| {
                        let v: Vec<f64> = rs.iter().filter_map(|r| score.of(r)).collect();
                        match v.len() {
                            0 => "–".into(),
                            1 => format!("{} (1)", rows::format_value(row, Some(v[0]))),
                            n => {
                                let (lo, hi) = bca_ci_of(&v, statistic, stats::RESAMPLES, 0);
                                format!(
                                    "{} [{}, {}] ({n})",
                                    rows::format_value(row, Some(statistic(&v))),
                                    rows::format_value(row, Some(lo)),
                                    rows::format_value(row, Some(hi))
                                )
                            }
                        }
                    })
                    .collect();
                let _ = writeln!(s, "| {} · {name} | {} |", metric.label, cells.join(" | "));
            }
        }
        s.push('\n');
    }
    s
}

/// What a contrast's verdict means for the question.
fn verdict_text(c: &Contrast) -> String {
    match c.verdict() {
        Verdict::Better => format!("{} better", c.x),
        Verdict::Worse => format!("{} better", c.y),
        Verdict::NoDifference => "no detectable difference".into(),
    }
}

/// "Paired by seed (10 seeds)" or "unpaired (the seeds differ)", for a family.
fn design_text(family: &[Contrast]) -> String {
    let paired: Vec<usize> = family
        .iter()
        .filter_map(|c| match c.design {
            Design::Paired { seeds } => Some(seeds),
            Design::Unpaired => None,
        })
        .collect();
    match (paired.len(), paired.first()) {
        (0, _) => "unpaired, the seeds differ".into(),
        (k, Some(&s)) if k == family.len() && paired.iter().all(|&p| p == s) => format!("paired by seed, {s} seeds"),
        _ => "paired by seed where both have the same seeds".into(),
    }
}

/// Plain statements, two per score: the planned contrasts with their verdicts, effect sizes and
/// the smallest effect the seeds would detect; then the exploratory pairs, how many differ after
/// their own correction, and which would before it (not findings).
pub fn answer(runs: &[RunResult], scores: &[Score]) -> Vec<String> {
    let mut out = Vec::new();
    for &score in scores {
        let row = score.row();
        let planned = contrasts(runs, score, Family::Planned);
        if !planned.is_empty() {
            let items: Vec<String> = planned
                .iter()
                .map(|c| {
                    format!(
                        "{}: {} (the seeds would detect an advantage of {} at 80 % power)",
                        c.describe(row),
                        verdict_text(c),
                        rows::format_value(row, Some(c.detectable))
                    )
                })
                .collect();
            out.push(format!(
                "Planned contrasts on the {} ({}; Holm over the {} contrast{}): {}.",
                score.describe(),
                design_text(&planned),
                planned.len(),
                if planned.len() == 1 { "" } else { "s" },
                items.join("; ")
            ));
        }
        let exploratory = contrasts(runs, score, Family::Exploratory);
        if exploratory.is_empty() {
            continue;
        }
        let found: Vec<String> = exploratory
            .iter()
            .filter(|c| c.verdict() != Verdict::NoDifference)
            .map(|c| c.leader_first().describe(row))
            .collect();
        let uncorrected: Vec<String> = exploratory
            .iter()
            .filter(|c| c.p_value < ALPHA && c.verdict() == Verdict::NoDifference)
            .map(|c| {
                let c = c.leader_first();
                format!("{} over {} (p = {}, Holm {})", c.x, c.y, p_text(c.p_value), p_text(c.adjusted))
            })
            .collect();
        let m = exploratory.len();
        let head = match found.len() {
            0 => "none differs detectably after correction".to_string(),
            k => format!(
                "{k} of {m} differ{} detectably after correction ({})",
                if k == 1 { "s" } else { "" },
                found.join("; ")
            ),
        };
        let tail = if uncorrected.is_empty() {
            String::new()
        } else {
            format!("; before correction p < {ALPHA} also for {}, not findings", uncorrected.join(", "))
        };
        out.push(format!(
            "Exploratory pairs on the {} ({}; Holm over the {m} pair{}): {head}{tail}.",
            score.describe(),
            design_text(&exploratory),
            if m == 1 { "" } else { "s" }
        ));
    }
    out
}

/// The scores the verdicts are given on: reward and safe zone, training and held-out profiles.
pub const VERDICT_SCORES: [Score; 4] = [
    Score::REWARD,
    Score::HELD_OUT_REWARD,
    Score { metric: &rows::SAFE_ZONE, held_out: false },
    Score { metric: &rows::SAFE_ZONE, held_out: true },
];

/// The whole comparison as a Markdown section, "What the runs say": the verdicts on
/// [`VERDICT_SCORES`] as a list, the aggregate tables, and the matrices of `P(X > Y)` on the
/// reward, training and held-out. Empty when fewer than two schedules have two runs or more.
pub fn section_md(runs: &[RunResult]) -> String {
    let lines = answer(runs, &VERDICT_SCORES);
    if lines.is_empty() {
        return String::new();
    }
    let mut s = String::from("## What the runs say\n\n");
    for line in lines {
        let _ = writeln!(s, "- {line}");
    }
    let _ = writeln!(
        s,
        "\nThe paper's question is two planned contrasts, curriculum against baseline and against anti; every other \
         pair is exploratory, and Holm's correction runs within each family. Runs of two schedules with the same seeds \
         are compared seed by seed (they share their random stream and, where the levels agree, their first steps): \
         the exact Wilcoxon signed-rank test, and the median advantage (the median of the paired differences, in the \
         metric's units, > 0 when the first schedule is better) with the sign test's distribution-free interval, \
         which a collapsed seed moves only at its own end; otherwise the permutation test of P(X > Y) = 0.5 and the \
         two-sample Hodges–Lehmann shift. A difference is called when the Holm-adjusted p is below {ALPHA}; otherwise there is no \
         detectable difference, which is not proof of equality: the advantage's interval bounds how large a \
         difference the runs allow, and the detectable advantage (paired t-test, two-sided 5 %, 80 % power, the \
         differences' spread by 1.4826 × MAD) says how large one the seeds would see. P(X > Y), rliable's probability \
         of improvement over every pair of runs with its stratified-bootstrap interval, describes; it does not decide.\n"
    );
    s.push_str(&aggregates_md(runs));
    s.push_str(&improvement_md(runs, Score::REWARD));
    s.push_str(&improvement_md(runs, Score::HELD_OUT_REWARD));
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use acc_core::metrics::Metrics;
    use acc_host::eval_files::EvalMetrics;

    fn run(schedule: &str, seed: u64, reward: f64, mae: f64) -> RunResult {
        let m = Metrics { avg_reward: reward, mae, ..Metrics::default() };
        let e = EvalMetrics { easy: m, medium: m, difficult: m, overall: m };
        RunResult {
            dir: format!("{schedule}-s{seed}"),
            schedule: schedule.into(),
            seed,
            metrics: e,
            held_out: vec![e; 5],
            profile_seed: 0,
        }
    }

    /// Six seeds of three schedules, in binary fractions so that every difference is exact.
    /// Curriculum beats anti by 2 on every seed; against baseline it wins by 0.5 on three seeds
    /// and loses by 0.75 on three.
    fn runs() -> Vec<RunResult> {
        let each = |schedule: &str, rewards: [f64; 6], maes: [f64; 6]| {
            (0..6).map(move |k| run(schedule, k as u64, rewards[k], maes[k])).collect::<Vec<_>>()
        };
        let mut r = each("curriculum", [-1.0, -1.25, -1.5, -1.75, -2.0, -2.25], [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]);
        r.extend(each("anti", [-3.0, -3.25, -3.5, -3.75, -4.0, -4.25], [0.75, 0.75, 0.75, 0.75, 0.75, 0.75]));
        r.extend(each("baseline", [-1.5, -0.5, -2.0, -1.0, -2.5, -1.5], [0.25, 1.0, 0.25, 1.0, 0.25, 1.0]));
        r
    }

    #[test]
    fn paired_contrasts_by_hand() {
        let r = runs();
        let ca = compare(&r, Score::REWARD, "curriculum", "anti").unwrap();
        // Six positive differences of 2: 2 of the 64 sign patterns are as extreme; the median is
        // 2; at n = 6, P(B ≤ 0) = 1/64 < 0.025 ≤ P(B ≤ 1) = 7/64, so k = 1 (the extremes) and the
        // coverage is 1 − 2/64. Every curriculum run beats every anti run: P = 1, interval [1, 1].
        assert_eq!(ca.design, Design::Paired { seeds: 6 });
        assert_eq!((ca.wins, ca.p_value, ca.leans_x), (Some((6, 0)), 2.0 / 64.0, true));
        assert_eq!(ca.advantage, Shift { estimate: 2.0, ci: (2.0, 2.0), coverage: 1.0 - 2.0 / 64.0 });
        assert_eq!((ca.p, ca.ci), (1.0, (1.0, 1.0)));
        assert_eq!(ca.flipped(), compare(&r, Score::REWARD, "anti", "curriculum").unwrap());
        // Against baseline: d = 0.5, −0.75 three times each. |d| ranks tie: 2 for the 0.5s, 5 for
        // the 0.75s, W⁺ = 6 (null mean 10.5). Of the 64 patterns (i of the 2s and j of the 5s,
        // C(3, i)·C(3, j) ways, W⁺ = 2i + 5j), W⁺ ≤ 6 in 1 + 3 + 3 + 1 + 3 = 11: p = 2·11/64.
        // The median of three −0.75 and three 0.5 is −0.125; k = 1 again.
        let cb = compare(&r, Score::REWARD, "curriculum", "baseline").unwrap();
        assert_eq!((cb.wins, cb.p_value, cb.leans_x), (Some((3, 3)), 22.0 / 64.0, false));
        assert_eq!(cb.advantage, Shift { estimate: -0.125, ci: (-0.75, 0.5), coverage: 1.0 - 2.0 / 64.0 });
        assert!(compare(&r, Score::REWARD, "curriculum", "mixed").is_none());
    }

    #[test]
    fn the_planned_family_is_corrected_on_its_own() {
        let r = runs();
        let planned = contrasts(&r, Score::REWARD, Family::Planned);
        let names: Vec<(&str, &str)> = planned.iter().map(|c| (c.x.as_str(), c.y.as_str())).collect();
        assert_eq!(names, [("curriculum", "baseline"), ("curriculum", "anti")]);
        // Holm over the two: 2 × 2/64 = 0.0625 for anti (no longer below 0.05), 22/64 kept.
        assert_eq!((planned[0].adjusted, planned[1].adjusted), (22.0 / 64.0, 0.0625));
        assert!(planned.iter().all(|c| c.verdict() == Verdict::NoDifference));
        // The one exploratory pair, anti against baseline, is its own family of one: baseline
        // wins all six seeds, p = 2/64 uncorrected and corrected.
        let exploratory = contrasts(&r, Score::REWARD, Family::Exploratory);
        assert_eq!(exploratory.len(), 1);
        let ab = &exploratory[0];
        assert_eq!((ab.x.as_str(), ab.y.as_str(), ab.adjusted), ("anti", "baseline", 2.0 / 64.0));
        assert_eq!(ab.verdict(), Verdict::Worse);
        assert_eq!(ab.leader_first().x, "baseline");
    }

    #[test]
    fn runs_without_common_seeds_are_compared_as_two_samples() {
        // Baseline's seeds moved to 10..16: no seed in common, so the permutation test (here the
        // exact Mann–Whitney test) and the two-sample shift.
        let r: Vec<RunResult> = runs()
            .into_iter()
            .map(|mut x| {
                if x.schedule == "baseline" {
                    x.seed += 10;
                }
                x
            })
            .collect();
        let cb = compare(&r, Score::REWARD, "curriculum", "baseline").unwrap();
        assert_eq!((cb.design, cb.wins), (Design::Unpaired, None));
        let (c, b) = ([-1.0, -1.25, -1.5, -1.75, -2.0, -2.25], [-1.5, -0.5, -2.0, -1.0, -2.5, -1.5]);
        assert_eq!(cb.p_value, permutation_p_value(&c, &b, 0));
        assert_eq!(cb.advantage, hodges_lehmann(&c, &b, 0.95));
        assert!(cb.detectable.is_finite());
    }

    #[test]
    fn smaller_is_better_metrics_are_turned() {
        // MAE: curriculum's (0.5) is lower, so better, than anti's (0.75) on every seed.
        let p = compare(&runs(), Score { metric: &rows::MAE, held_out: false }, "curriculum", "anti").unwrap();
        assert_eq!((p.p, p.wins, p.leans_x, p.advantage.estimate), (1.0, Some((6, 0)), true, 0.25));
    }

    #[test]
    fn the_answer_states_both_families() {
        let lines = answer(&runs(), &[Score::REWARD]);
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(
            lines[0].starts_with(
                "Planned contrasts on the overall average reward, training profiles (paired by seed, 6 seeds; Holm \
                 over the 2 contrasts): curriculum vs baseline: better on 3 of 6 seeds, median advantage -0.125 [-0.750, \
                 0.500] (exact 96.9 %), P(curriculum > baseline) = "
            ),
            "{}",
            lines[0]
        );
        assert!(lines[0].contains("signed-rank p = 0.344, Holm 0.344: no detectable difference"), "{}", lines[0]);
        assert!(lines[0].contains("signed-rank p = 0.031, Holm 0.062: no detectable difference"), "{}", lines[0]);
        assert!(
            lines[1].starts_with(
                "Exploratory pairs on the overall average reward, training profiles (paired by seed, 6 seeds; Holm \
                 over the 1 pair): 1 of 1 differs detectably after correction (baseline vs anti: better on 6 of 6 \
                 seeds, median advantage 2.125 [1.500, 2.750] (exact 96.9 %), P(baseline > anti) = 1.00 [1.00, \
                 1.00], signed-rank p = 0.031, Holm 0.031)."
            ),
            "{}",
            lines[1]
        );
    }

    #[test]
    fn aggregates_give_mean_median_and_iqm() {
        let md = aggregates_md(&runs());
        // curriculum rewards -1.0 .. -2.25: mean = median = IQM (the middle 4) = -1.625.
        for stat in ["mean", "median", "IQM"] {
            let line = md.lines().find(|l| l.starts_with(&format!("| Avg. Reward · {stat} |"))).unwrap();
            assert!(line.starts_with(&format!("| Avg. Reward · {stat} | -1.625 [")), "{line}");
            assert!(line.contains("] (6) |"), "{line}");
        }
        assert!(md.contains("| MAE · IQM |") && md.contains("held-out profiles"), "{md}");
    }

    #[test]
    fn the_matrix_and_the_contrasts_print_one_bootstrap_per_pair() {
        let r = runs();
        let md = improvement_md(&r, Score::REWARD);
        let cell = |row: &str, col: usize| -> String {
            let line = md.lines().find(|l| l.starts_with(&format!("| {row} |"))).unwrap();
            line.split(" | ").nth(col).unwrap().trim_end_matches(" |").to_string()
        };
        // Column 1 curriculum, 2 anti, 3 baseline: each half the mirror of the other.
        let cb = compare(&r, Score::REWARD, "curriculum", "baseline").unwrap();
        let bc = compare(&r, Score::REWARD, "baseline", "curriculum").unwrap();
        assert_eq!(bc, cb.flipped());
        assert_eq!(cell("baseline", 1), format!("{:.2} [{:.2}, {:.2}]", bc.p, bc.ci.0, bc.ci.1));
        assert_eq!(cell("curriculum", 3), format!("{:.2} [{:.2}, {:.2}]", cb.p, cb.ci.0, cb.ci.1));
    }
}
