//! What a set of runs says about the paper's question (does the order of the levels matter?):
//! per-schedule aggregates with intervals, the probability of improvement of every pair of
//! schedules on the training and on the held-out profiles, and the plain verdict on each pair.
//!
//! A pair's verdict needs two things: its 95 % stratified-bootstrap interval of `P(X > Y)` lies
//! above 0.5 throughout (X is better) or below (Y is), and the permutation test of
//! `P(X > Y) = 0.5` gives p < 0.05 (the bootstrap alone is overconfident on a few runs: three
//! against three that all win gives the interval [1, 1] but p = 0.1). Anything else is no
//! detectable difference. Neither is corrected for the number of pairs compared; the answer says
//! how many verdicts survive Holm's correction ([`holm`]).

use std::fmt::Write as _;

use acc_core::metrics::Segment;
use acc_host::rows::{self, Best, Row};

use crate::{
    compare::{RunResult, group},
    stats::{
        bootstrap_ci_of, holm, iqm, mean, median, permutation_p_value, probability_of_improvement,
        probability_of_improvement_ci,
    },
};

/// Bootstrap resamples of every interval here.
const RESAMPLES: usize = 10_000;
/// The permutation test's level: a verdict needs p below it.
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

/// What `P(X > Y)`, its interval and its permutation test say together.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The interval lies above 0.5 and p < [`ALPHA`]: X is better.
    Better,
    /// The interval lies below 0.5 and p < [`ALPHA`]: Y is better.
    Worse,
    /// The interval contains 0.5, or p ≥ [`ALPHA`]: no detectable difference.
    NoDifference,
}

/// The comparison of two schedules on one score.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair {
    /// The first schedule.
    pub x: String,
    /// The second schedule.
    pub y: String,
    /// `P(X > Y)`, ties counted half.
    pub p: f64,
    /// Its 95 % stratified-bootstrap interval.
    pub ci: (f64, f64),
    /// The two-sided permutation p-value of `P(X > Y) = 0.5`.
    pub p_value: f64,
    /// Runs of X and of Y that have the score.
    pub n: (usize, usize),
}

impl Pair {
    /// The verdict of the interval.
    pub fn verdict(&self) -> Verdict {
        if self.p_value >= ALPHA {
            Verdict::NoDifference
        } else if self.ci.0 > 0.5 {
            Verdict::Better
        } else if self.ci.1 < 0.5 {
            Verdict::Worse
        } else {
            Verdict::NoDifference
        }
    }

    /// Whether the interval alone would give a verdict that the permutation test does not
    /// confirm: the interval excludes 0.5, p ≥ [`ALPHA`].
    pub fn interval_only(&self) -> bool {
        self.p_value >= ALPHA && (self.ci.0 > 0.5 || self.ci.1 < 0.5)
    }

    /// "P(curriculum > anti) = 0.30 [0.05, 0.62], p = 0.41".
    pub fn describe(&self) -> String {
        format!(
            "P({} > {}) = {:.2} [{:.2}, {:.2}], p = {}",
            self.x,
            self.y,
            self.p,
            self.ci.0,
            self.ci.1,
            p_text(self.p_value)
        )
    }

    /// The same comparison from the other side: `P(Y > X)`.
    pub fn flipped(&self) -> Pair {
        Pair {
            x: self.y.clone(),
            y: self.x.clone(),
            p: 1.0 - self.p,
            ci: (1.0 - self.ci.1, 1.0 - self.ci.0),
            p_value: self.p_value,
            n: (self.n.1, self.n.0),
        }
    }
}

/// A p-value as the report prints it: three decimals, or "< 0.001".
fn p_text(p: f64) -> String {
    if p < 0.001 { "< 0.001".into() } else { format!("{p:.3}") }
}

/// The oriented scores of each schedule with at least two scored runs, in column order.
fn scored(runs: &[RunResult], score: Score) -> Vec<(String, Vec<f64>)> {
    group(runs)
        .into_iter()
        .map(|(k, rs)| (k, rs.iter().filter_map(|r| score.oriented(r)).collect::<Vec<f64>>()))
        .filter(|(_, v)| v.len() > 1)
        .collect()
}

/// `P(X > Y)` of two sets of oriented scores and its interval, from stream 1 of seed 0.
fn improvement(x: &[f64], y: &[f64]) -> (f64, (f64, f64)) {
    (probability_of_improvement(x, y), probability_of_improvement_ci(x, y, RESAMPLES, 0))
}

/// The comparison of two scored schedules.
fn pair((x, a): &(String, Vec<f64>), (y, b): &(String, Vec<f64>)) -> Pair {
    let (p, ci) = improvement(a, b);
    Pair { x: x.clone(), y: y.clone(), p, ci, p_value: permutation_p_value(a, b, 0), n: (a.len(), b.len()) }
}

/// The comparison of `all[i]` with `all[j]`, always resampled in column order (the earlier
/// schedule first) and flipped when `i` comes after `j`: one bootstrap per unordered pair, so
/// `P(X > Y)` and `P(Y > X)` sum to 1 and their intervals mirror each other wherever a pair is
/// printed (the verdict lines and both halves of the matrix).
fn pair_at(all: &[(String, Vec<f64>)], i: usize, j: usize) -> Pair {
    if i < j { pair(&all[i], &all[j]) } else { pair(&all[j], &all[i]).flipped() }
}

/// Compares schedule `x` with `y` on `score`; `None` unless both have two scored runs or more.
pub fn compare(runs: &[RunResult], score: Score, x: &str, y: &str) -> Option<Pair> {
    let all = scored(runs, score);
    let find = |name: &str| all.iter().position(|(k, _)| k == name);
    Some(pair_at(&all, find(x)?, find(y)?))
}

/// Every unordered pair of schedules (column order: `x` before `y`) compared on `score`.
pub fn pairs(runs: &[RunResult], score: Score) -> Vec<Pair> {
    let all = scored(runs, score);
    let mut out = Vec::new();
    for (i, x) in all.iter().enumerate() {
        out.extend(all[i + 1..].iter().map(|y| pair(x, y)));
    }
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
                let Pair { p, ci: (lo, hi), .. } = pair_at(&all, i, j);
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
/// their 95 % bootstrap intervals over seeds: one table on the training profiles and, when the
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
            "### Aggregates over seeds, {set}\n\nCell: statistic [95 % bootstrap CI over seeds] (n runs).\n"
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
                                let (lo, hi) = bootstrap_ci_of(&v, statistic, RESAMPLES, 0);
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

/// The paper's claim, pair by pair: curriculum ≥ anti ≥ baseline (each pair in the column order
/// of [`group`]).
const PAPER_ORDER: [(&str, &str); 3] = {
    use acc_host::schedule_names::{ANTI, BASELINE, CURRICULUM};
    [(CURRICULUM, ANTI), (ANTI, BASELINE), (CURRICULUM, BASELINE)]
};

/// Plain statements, two per score: the paper's three pairs with their verdicts, then every pair
/// that differs detectably ([`Verdict`]) and how many do not.
pub fn answer(runs: &[RunResult], scores: &[Score]) -> Vec<String> {
    let mut out = Vec::new();
    for &score in scores {
        let all = pairs(runs, score);
        if all.is_empty() {
            continue;
        }
        // The paper's pairs are in column order, so each is one of `all` as it stands.
        let paper: Vec<String> = PAPER_ORDER
            .iter()
            .filter_map(|(x, y)| all.iter().find(|p| p.x == *x && p.y == *y))
            .map(|p| {
                let what = match p.verdict() {
                    Verdict::Better => "as the paper claims",
                    Verdict::Worse => "against the paper's claim",
                    Verdict::NoDifference => "no detectable difference",
                };
                format!("{} ({what})", p.describe())
            })
            .collect();
        if !paper.is_empty() {
            out.push(format!("The paper's ordering on the {}: {}.", score.describe(), paper.join("; ")));
        }
        // Each verdict with its Holm-adjusted p over all the pairs compared.
        let adjusted = holm(&all.iter().map(|p| p.p_value).collect::<Vec<_>>());
        let (found, called): (Vec<String>, Vec<f64>) = all
            .iter()
            .zip(&adjusted)
            .filter_map(|(p, &a)| match p.verdict() {
                Verdict::Better => Some((format!("{} beats {}: {}", p.x, p.y, p.describe()), a)),
                Verdict::Worse => Some((format!("{} beats {}: {}", p.y, p.x, p.flipped().describe()), a)),
                Verdict::NoDifference => None,
            })
            .unzip();
        let none = all.len() - found.len();
        // Each written the way round that its interval points.
        let unconfirmed: Vec<String> = all
            .iter()
            .filter(|p| p.interval_only())
            .map(|p| if p.ci.1 < 0.5 { p.flipped() } else { p.clone() }.describe())
            .collect();
        let unconfirmed = match unconfirmed.len() {
            0 => String::new(),
            _ => format!(
                " Not called, the interval excluding 0.5 but the permutation test not confirming it: {}.",
                unconfirmed.join("; ")
            ),
        };
        if found.is_empty() {
            out.push(format!(
                "On the {}, none of the {} schedule pairs differs detectably.{unconfirmed}",
                score.describe(),
                all.len()
            ));
        } else {
            let differ = if found.len() == 1 { "differs" } else { "differ" };
            let rest = match none {
                0 => String::new(),
                1 => "; the other shows no detectable difference".into(),
                n => format!("; the other {n} show no detectable difference"),
            };
            // How many verdicts survive Holm's correction for the pairs compared.
            let kept = called.iter().filter(|&&a| a < ALPHA).count();
            let smallest = called.iter().copied().fold(1.0, f64::min);
            let holm_text = match kept {
                0 => format!(
                    " Corrected for the {} pairs compared (Holm), none stays below {ALPHA}: the smallest adjusted p is {}.",
                    all.len(),
                    p_text(smallest)
                ),
                k => format!(" Corrected for the {} pairs compared (Holm), {k} of them stay below {ALPHA}.", all.len()),
            };
            out.push(format!(
                "On the {}, {} of {} pairs {differ} detectably ({}){rest}.{holm_text}{unconfirmed}",
                score.describe(),
                found.len(),
                all.len(),
                found.join("; ")
            ));
        }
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
        "\nA verdict needs the 95 % stratified-bootstrap interval of P(X > Y) to exclude 0.5 and the permutation test \
         of P(X > Y) = 0.5 to give p < {ALPHA}; otherwise there is no detectable difference (which is not proof of \
         equality). Neither is corrected for the number of pairs compared; where there are verdicts, the line says how \
         many survive Holm's correction for them.\n"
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

    fn runs() -> Vec<RunResult> {
        let each = |schedule: &str, rewards: [f64; 4], maes: [f64; 4]| {
            (0..4).map(move |k| run(schedule, k as u64, rewards[k], maes[k])).collect::<Vec<_>>()
        };
        // Every curriculum run beats every anti run; baseline is split between the two.
        let mut r = each("curriculum", [-1.0, -1.2, -1.4, -1.6], [0.50, 0.52, 0.54, 0.56]);
        r.extend(each("anti", [-3.0, -3.2, -3.4, -3.6], [0.70, 0.72, 0.74, 0.76]));
        r.extend(each("baseline", [-1.1, -3.1, -1.3, -3.3], [0.40, 0.90, 0.45, 0.95]));
        r
    }

    #[test]
    fn pairs_and_verdicts_by_hand() {
        let r = runs();
        let ca = compare(&r, Score::REWARD, "curriculum", "anti").unwrap();
        // 16 of 16 wins, every resample keeps them, and 2 of the C(8, 4) = 70 splits are as
        // extreme: p = 0.029.
        assert_eq!((ca.p, ca.ci, ca.n), (1.0, (1.0, 1.0), (4, 4)));
        assert!((ca.p_value - 2.0 / 70.0).abs() < 1e-12);
        assert_eq!(ca.verdict(), Verdict::Better);
        assert_eq!(compare(&r, Score::REWARD, "anti", "curriculum").unwrap().verdict(), Verdict::Worse);
        assert_eq!(ca.flipped(), compare(&r, Score::REWARD, "anti", "curriculum").unwrap());
        // curriculum against baseline {-1.1, -1.3, -3.1, -3.3}: -1.0 beats 4, -1.2 beats 3,
        // -1.4 and -1.6 beat 2 each: 11 / 16.
        let cb = compare(&r, Score::REWARD, "curriculum", "baseline").unwrap();
        assert_eq!(cb.p, 11.0 / 16.0);
        assert_eq!(cb.verdict(), Verdict::NoDifference, "{cb:?}");
        assert_eq!(pairs(&r, Score::REWARD).len(), 3);
        assert!(compare(&r, Score::REWARD, "curriculum", "mixed").is_none());
        // Two against two that all win: the bootstrap says [1, 1], the permutation test p = 1/3.
        let few: Vec<RunResult> = r.iter().filter(|x| x.seed < 2).cloned().collect();
        let p = compare(&few, Score::REWARD, "curriculum", "anti").unwrap();
        assert_eq!((p.ci, p.verdict()), ((1.0, 1.0), Verdict::NoDifference));
        assert!(p.interval_only() && !ca.interval_only() && !cb.interval_only());
        // The answer names it, not as a verdict, and the right way round.
        let lines = answer(&few, &[Score::REWARD]);
        assert!(
            lines[1].starts_with("On the overall average reward, training profiles, none of the 3"),
            "{}",
            lines[1]
        );
        assert!(
            lines[1].ends_with(
                "the permutation test not confirming it: P(curriculum > anti) = 1.00 [1.00, 1.00], p = 0.333."
            ),
            "{}",
            lines[1]
        );
    }

    #[test]
    fn smaller_is_better_metrics_are_turned() {
        // MAE: curriculum's is lower (better) than anti's throughout.
        let p = compare(&runs(), Score { metric: &rows::MAE, held_out: false }, "curriculum", "anti").unwrap();
        assert_eq!((p.p, p.verdict()), (1.0, Verdict::Better));
    }

    #[test]
    fn the_answer_names_the_papers_pairs_and_the_detectable_ones() {
        let lines = answer(&runs(), &[Score::REWARD]);
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(
            lines[0].contains("P(curriculum > anti) = 1.00 [1.00, 1.00], p = 0.029 (as the paper claims)"),
            "{}",
            lines[0]
        );
        // anti against baseline: -3.0 beats -3.1 and -3.3, -3.2 beats -3.3: 3 / 16.
        assert!(lines[0].contains("P(anti > baseline) = 0.19"), "{}", lines[0]);
        assert!(lines[1].starts_with("On the overall average reward, training profiles, 1 of 3 pairs"), "{}", lines[1]);
        assert!(lines[1].contains("1 of 3 pairs differs detectably (curriculum beats anti: "), "{}", lines[1]);
        // Holm over the 3 pairs: the smallest p, 2/70, times 3 is 0.086.
        assert!(
            lines[1].ends_with(
                "; the other 2 show no detectable difference. Corrected for the 3 pairs compared (Holm), none stays \
                 below 0.05: the smallest adjusted p is 0.086."
            ),
            "{}",
            lines[1]
        );
    }

    #[test]
    fn aggregates_give_mean_median_and_iqm() {
        let md = aggregates_md(&runs());
        // curriculum rewards -1.0 .. -1.6: mean = median = IQM = -1.3.
        for stat in ["mean", "median", "IQM"] {
            let line = md.lines().find(|l| l.starts_with(&format!("| Avg. Reward · {stat} |"))).unwrap();
            assert!(line.starts_with(&format!("| Avg. Reward · {stat} | -1.300 [")), "{line}");
            assert!(line.contains("] (4) |"), "{line}");
        }
        assert!(md.contains("| MAE · IQM |") && md.contains("held-out profiles"), "{md}");
    }

    #[test]
    fn the_matrix_and_the_verdicts_print_one_bootstrap_per_pair() {
        let r = runs();
        let md = improvement_md(&r, Score::REWARD);
        let cell = |row: &str, col: usize| -> String {
            let line = md.lines().find(|l| l.starts_with(&format!("| {row} |"))).unwrap();
            line.split(" | ").nth(col).unwrap().trim_end_matches(" |").to_string()
        };
        // Column 1 curriculum, 2 anti, 3 baseline. Baseline against curriculum: 5 / 16, the
        // mirror of curriculum's 11 / 16, and its interval the mirror of curriculum's.
        let cb = compare(&r, Score::REWARD, "curriculum", "baseline").unwrap();
        let bc = compare(&r, Score::REWARD, "baseline", "curriculum").unwrap();
        assert_eq!(bc, cb.flipped());
        assert_eq!(bc.p, 5.0 / 16.0);
        assert_eq!(cell("baseline", 1), format!("{:.2} [{:.2}, {:.2}]", bc.p, bc.ci.0, bc.ci.1));
        assert_eq!(cell("curriculum", 3), format!("{:.2} [{:.2}, {:.2}]", cb.p, cb.ci.0, cb.ci.1));
    }
}
