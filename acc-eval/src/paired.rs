//! Paired comparisons of two run families across the suites of the generated reports (`acc-eval
//! paired`, PAIRED.md, paired.json): the runs of the two families that share a seed (the run
//! directory's `-sN`: `mixed-s3` pairs with `curriculum-s3`, so schedules compare seed by seed)
//! and a kind are paired, and per suite the differences of their mean reward per step are
//! summarised as the sweep's are ([`crate::answer`]):
//! the median difference with the sign test's interval, the Wilcoxon signed-rank test, Holm's
//! correction over the suites of one pair.
//!
//! The suites are read from the reports' JSON: each family of `families.json`, the paper's
//! held-out profiles behind the deployed envelope of `envelope.json` (its `cost` rows, setting
//! `deployed`), each scenario behind the envelope of `scenarios.json`.

use std::{fmt::Write as _, path::Path};

use serde::Serialize;
use serde_json::Value;

use crate::{
    Result,
    stats::{holm, median_difference, signed_rank},
};

/// One controller's mean reward per step on one suite, as a report recorded it.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// The suite: a family's, a scenario's name, or `paper held-out`.
    pub suite: String,
    /// The controller's label (`dagger-broad-64x64/mixed-s3 (float)`).
    pub controller: String,
    /// Its mean reward per step there.
    pub avg_reward: f64,
}

/// The scores a report's JSON holds (`families.json`, `envelope.json` or `scenarios.json`); the
/// reports' other rows (anchors included) come along and pair with nothing.
///
/// # Errors
///
/// The file cannot be read, is not JSON, or is none of the three reports.
pub fn scores(path: &Path) -> Result<Vec<Score>> {
    let bad = |message: String| acc_host::Error::Json { path: path.to_path_buf(), message };
    let bytes = acc_host::files::read(path)?;
    let json: Value = serde_json::from_slice(&bytes).map_err(|e| bad(format!("not JSON: {e}")))?;
    let score = |suite: String, row: &Value| -> Option<Score> {
        Some(Score {
            suite,
            controller: row["controller"].as_str()?.to_string(),
            avg_reward: row["avg_reward"].as_f64()?,
        })
    };
    let report =
        Report::of(&json).ok_or_else(|| bad("neither families.json, envelope.json nor scenarios.json".into()))?;
    let rows = match report {
        Report::Families => json.as_array(),
        Report::Envelope => json["cost"].as_array(),
        Report::Scenarios => json["rows"].as_array(),
    };
    Ok(rows.map_or(&[][..], Vec::as_slice).iter().filter_map(|r| score(report.suite(r)?, r)).collect())
}

/// The report a JSON value is, by its shape.
#[derive(Debug, Clone, Copy)]
enum Report {
    /// `families.json`: an array of rows, one per controller and family.
    Families,
    /// `envelope.json`: `cost` rows, one per controller and setting.
    Envelope,
    /// `scenarios.json`: `rows`, one per controller, scenario and setting.
    Scenarios,
}

impl Report {
    fn of(json: &Value) -> Option<Self> {
        match json {
            Value::Array(_) => Some(Self::Families),
            Value::Object(o) if o.contains_key("cost") => Some(Self::Envelope),
            Value::Object(o) if o.contains_key("scenarios") => Some(Self::Scenarios),
            _ => None,
        }
    }

    /// The suite a row scores, or `None` for a row of another setting (no envelope). A scenario's
    /// suite is named `udds (scenario)`, apart from the family of the same name (`stop-and-go` is
    /// both).
    fn suite(self, row: &Value) -> Option<String> {
        match self {
            Self::Families => row["family"].as_str().map(str::to_string),
            Self::Envelope => (row["setting"] == "deployed").then(|| "paper held-out".to_string()),
            Self::Scenarios => {
                (row["envelope"] == true).then(|| row["scenario"].as_str().map(|s| format!("{s} (scenario)")))?
            }
        }
    }
}

/// One suite of one pair of run families.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The run family compared against.
    pub baseline: String,
    /// The run family compared.
    pub variant: String,
    /// The suite.
    pub suite: String,
    /// The runs' kind, as their labels end (`float`, `int8`).
    pub kind: String,
    /// Pairs of runs (the same seed and kind in both families).
    pub pairs: usize,
    /// The baseline's mean reward per step over the pairs.
    pub baseline_mean: f64,
    /// The variant's.
    pub variant_mean: f64,
    /// The median of the variant's minus the baseline's reward per step.
    pub median_difference: f64,
    /// The sign test's interval of that median.
    pub interval: (f64, f64),
    /// The interval's exact coverage.
    pub coverage: f64,
    /// Pairs in which the variant scores higher.
    pub variant_better: usize,
    /// The two-sided Wilcoxon signed-rank p-value.
    pub p_value: f64,
    /// The p-value after Holm's correction over the suites and kinds of this pair.
    pub holm_p: f64,
}

/// The run of a label in `family`: `mixed-s3 (float)` for `family/mixed-s3 (float)`.
fn run_of<'a>(label: &'a str, family: &str) -> Option<&'a str> {
    label.strip_prefix(family)?.strip_prefix('/')
}

/// What pairs a run of `family` with another family's: its seed and kind, `3 (float)` for
/// `family/curriculum-s3 (float)` (a run directory's name is `SCHEDULE-sSEED`; one named otherwise
/// pairs by its whole name).
fn pairing_key<'a>(label: &'a str, family: &str) -> Option<&'a str> {
    let run = run_of(label, family)?;
    Some(run.rsplit_once("-s").map_or(run, |(_, seed)| seed))
}

/// The kind a label ends with: `float` for `family/mixed-s3 (float)`.
fn kind_of(label: &str) -> &str {
    label.rsplit_once(" (").map_or("", |(_, k)| k.trim_end_matches(')'))
}

/// Every suite and kind of `scores` in which `baseline` and `variant` (run families) have paired
/// runs, in the order the suites and then the kinds first appear.
pub fn compare(scores: &[Score], baseline: &str, variant: &str) -> Vec<Comparison> {
    let mut cells: Vec<(&str, &str)> = Vec::new();
    for s in scores.iter().filter(|s| run_of(&s.controller, baseline).is_some()) {
        let cell = (s.suite.as_str(), kind_of(&s.controller));
        if !cells.contains(&cell) {
            cells.push(cell);
        }
    }
    cells.sort_by_key(|&(suite, _)| scores.iter().position(|s| s.suite == suite));
    let mut out: Vec<Comparison> = cells
        .into_iter()
        .filter_map(|(suite, kind)| {
            let here: Vec<&Score> =
                scores.iter().filter(|s| s.suite == suite && kind_of(&s.controller) == kind).collect();
            let pairs: Vec<(f64, f64)> = here
                .iter()
                .filter_map(|b| {
                    let key = pairing_key(&b.controller, baseline)?;
                    let v = here.iter().find(|v| pairing_key(&v.controller, variant) == Some(key))?;
                    Some((b.avg_reward, v.avg_reward))
                })
                .collect();
            if pairs.is_empty() {
                return None;
            }
            let n = pairs.len() as f64;
            let d: Vec<f64> = pairs.iter().map(|(b, v)| v - b).collect();
            let shift = median_difference(&d, 0.95);
            Some(Comparison {
                baseline: baseline.to_string(),
                variant: variant.to_string(),
                suite: suite.to_string(),
                kind: kind.to_string(),
                pairs: pairs.len(),
                baseline_mean: pairs.iter().map(|p| p.0).sum::<f64>() / n,
                variant_mean: pairs.iter().map(|p| p.1).sum::<f64>() / n,
                median_difference: shift.estimate,
                interval: shift.ci,
                coverage: shift.coverage,
                variant_better: d.iter().filter(|&&x| x > 0.0).count(),
                p_value: signed_rank(&d).p_value,
                holm_p: 0.0,
            })
        })
        .collect();
    let adjusted = holm(&out.iter().map(|c| c.p_value).collect::<Vec<_>>());
    for (c, p) in out.iter_mut().zip(adjusted) {
        c.holm_p = p;
    }
    out
}

/// `PAIRED.md`: one table per pair, one row per suite; `command` is what wrote it.
pub fn report_md(comparisons: &[Comparison], command: &str) -> String {
    let mut md = String::from("# Paired comparisons of run families\n\n");
    let _ = writeln!(
        md,
        "Written by `{command}`. Runs of the two families with the same seed (the run directory's `-sN`) \
         and kind are paired; per suite the variant's minus the baseline's mean reward per step: the \
         median difference with the sign test's distribution-free interval (its exact coverage; at 5 pairs \
         the widest, 94 %), the pairs the variant wins, the two-sided Wilcoxon signed-rank p-value (at 5 \
         pairs never below 0.0625, at 10 never below 0.002) and Holm's correction over the pair's suites and kinds (float runs pair with float runs, int8 with int8).\n"
    );
    let mut heads: Vec<(&str, &str)> = Vec::new();
    for c in comparisons {
        if !heads.contains(&(c.baseline.as_str(), c.variant.as_str())) {
            heads.push((&c.baseline, &c.variant));
        }
    }
    for (baseline, variant) in heads {
        let _ = writeln!(md, "## {variant} against {baseline}\n");
        md.push_str(
            "| suite | kind | pairs | baseline | variant | median difference | interval (coverage) | variant better | p | Holm p |\n\
             |---|---|---|---|---|---|---|---|---|---|\n",
        );
        for c in comparisons.iter().filter(|c| c.baseline == baseline && c.variant == variant) {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.4} | {:.4} | {:+.4} | [{:+.4}, {:+.4}] ({:.1} %) | {} of {} | {:.4} | {:.4} |",
                c.suite,
                c.kind,
                c.pairs,
                c.baseline_mean,
                c.variant_mean,
                c.median_difference,
                c.interval.0,
                c.interval.1,
                100.0 * c.coverage,
                c.variant_better,
                c.pairs,
                c.p_value,
                c.holm_p,
            );
        }
        md.push('\n');
    }
    md
}

/// Writes `PAIRED.md` and `paired.json` into `dir`.
///
/// # Errors
///
/// A file that cannot be written.
pub fn write(dir: &Path, comparisons: &[Comparison], command: &str) -> Result<()> {
    let json = serde_json::to_string_pretty(comparisons).expect("plain data serialises") + "\n";
    acc_host::files::write_atomic(&dir.join("PAIRED.md"), report_md(comparisons, command).as_bytes())?;
    acc_host::files::write_atomic(&dir.join("paired.json"), json.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(suite: &str, controller: &str, avg_reward: f64) -> Score {
        Score { suite: suite.into(), controller: controller.into(), avg_reward }
    }

    #[test]
    fn runs_pair_by_seed_and_kind_and_only_within_a_suite() {
        let mut scores = vec![score("a", "cth", -1.0)];
        for s in 0..5 {
            let run = format!("mixed-s{s}");
            scores.push(score("a", &format!("base/{run} (float)"), -1.0 - s as f64));
            // another schedule's run of the same seed pairs with it
            scores.push(score("a", &format!("var/curriculum-s{s} (float)"), -0.5 - s as f64));
            // A quantised run of the variant and another family's run pair with nothing here.
            scores.push(score("a", &format!("var/{run} (int8)"), 100.0));
            scores.push(score("a", &format!("variant/{run} (float)"), 100.0));
        }
        scores.push(score("b", "base/mixed-s0 (float)", -2.0));
        scores.push(score("b", "var/mixed-s0 (float)", -3.0));
        scores.push(score("c", "base/mixed-s0 (float)", -2.0));
        let c = compare(&scores, "base", "var");
        assert_eq!(c.len(), 2, "suite c has no pair, and no baseline run is int8");
        assert_eq!((c[0].suite.as_str(), c[0].kind.as_str(), c[0].pairs, c[0].variant_better), ("a", "float", 5, 5));
        assert_eq!((c[0].median_difference, c[0].interval), (0.5, (0.5, 0.5)));
        assert_eq!((c[0].baseline_mean, c[0].variant_mean), (-3.0, -2.5));
        assert_eq!(c[0].p_value, 0.0625, "five of five: the smallest two-sided p at five pairs");
        assert_eq!((c[1].pairs, c[1].variant_better, c[1].median_difference), (1, 0, -1.0));
        assert!(c[0].holm_p >= c[0].p_value && c[1].holm_p >= c[1].p_value);
    }

    #[test]
    fn each_report_gives_its_suites() {
        let dir = std::env::temp_dir().join(format!("acc-paired-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let families = dir.join("families.json");
        std::fs::write(&families, r#"[{"family":"highway","controller":"x/mixed-s0 (float)","avg_reward":-2.5}]"#)
            .unwrap();
        let envelope = dir.join("envelope.json");
        std::fs::write(
            &envelope,
            r#"{"contract":[],"cost":[{"controller":"x","setting":"off","avg_reward":1},{"controller":"x","setting":"deployed","avg_reward":-0.5}]}"#,
        )
        .unwrap();
        let scenarios = dir.join("scenarios.json");
        std::fs::write(
            &scenarios,
            r#"{"scenarios":[],"rows":[{"scenario":"udds","controller":"x","envelope":false,"avg_reward":1},{"scenario":"udds","controller":"x","envelope":true,"avg_reward":-9.5}]}"#,
        )
        .unwrap();
        let got = |p: &Path| scores(p).unwrap();
        assert_eq!(got(&families), [score("highway", "x/mixed-s0 (float)", -2.5)]);
        assert_eq!(got(&envelope), [score("paper held-out", "x", -0.5)]);
        assert_eq!(got(&scenarios), [score("udds (scenario)", "x", -9.5)]);
        let other = dir.join("other.json");
        std::fs::write(&other, r#"{"rows":[]}"#).unwrap();
        let err = scores(&other).unwrap_err().to_string();
        assert!(err.contains("neither families.json, envelope.json nor scenarios.json"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
