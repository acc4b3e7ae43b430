//! The rows of the paper's Tables I–IV (and this project's extra rows): what each shows, how it
//! is printed, which value is best. Every table of the project (`metrics.md`, comparisons,
//! REPORT.md, the float-vs-fixed check) reads its rows from here.

use std::fmt::Write as _;

use acc_core::metrics::{Metrics, Segment};

use crate::eval_files::EvalMetrics;

/// A row of the paper's tables: label, unit, how to read it from [`Metrics`], and whether
/// larger is better (`Some(true)`), smaller is better (`Some(false)`), or closest to a target.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    /// Row label as in the paper.
    pub label: &'static str,
    /// Unit suffix.
    pub unit: &'static str,
    /// The value.
    pub get: fn(&Metrics) -> Option<f64>,
    /// How the best value of a row is chosen.
    pub best: Best,
}

/// How the best value of a row is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Best {
    /// The largest.
    Max,
    /// The smallest.
    Min,
    /// The smallest absolute value.
    MinAbs,
    /// No best (descriptive rows such as mean distance).
    None,
}

/// Each row by name: a table that picks rows names them here, so a renamed row fails to
/// compile instead of dropping out of a table at run time.
/// The `Avg. Reward` row.
pub const AVG_REWARD: Row = Row { label: "Avg. Reward", unit: "", get: |m| Some(m.avg_reward), best: Best::Max };
/// The `MAE` row.
pub const MAE: Row = Row { label: "MAE", unit: " m/s", get: |m| Some(m.mae), best: Best::Min };
/// The `RMSE` row.
pub const RMSE: Row = Row { label: "RMSE", unit: " m/s", get: |m| Some(m.rmse), best: Best::Min };
/// The `R2 Score` row.
pub const R2: Row = Row { label: "R2 Score", unit: "", get: |m| m.r2, best: Best::Max };
/// The `Mean Distance` row.
pub const MEAN_DISTANCE: Row =
    Row { label: "Mean Distance", unit: " m", get: |m| Some(m.mean_distance), best: Best::None };
/// The `Safe Zone %` row.
pub const SAFE_ZONE: Row = Row { label: "Safe Zone %", unit: "%", get: |m| Some(m.safe_zone_pct), best: Best::Max };
/// The `Min Distance` row.
pub const MIN_DISTANCE: Row =
    Row { label: "Min Distance", unit: " m", get: |m| Some(m.min_distance), best: Best::None };
/// The `Max Distance` row.
pub const MAX_DISTANCE: Row =
    Row { label: "Max Distance", unit: " m", get: |m| Some(m.max_distance), best: Best::None };
/// The `Mean Jerk` row.
pub const MEAN_JERK: Row = Row { label: "Mean Jerk", unit: " m/s³", get: |m| Some(m.mean_jerk), best: Best::MinAbs };
/// The `Max Jerk` row.
pub const MAX_JERK: Row = Row { label: "Max Jerk", unit: " m/s³", get: |m| Some(m.max_abs_jerk), best: Best::Min };
/// The `Jerk Variance` row.
pub const JERK_VARIANCE: Row =
    Row { label: "Jerk Variance", unit: " m²/s⁶", get: |m| Some(m.jerk_var), best: Best::Min };
/// The `Mean Abs. Jerk` row.
pub const MEAN_ABS_JERK: Row =
    Row { label: "Mean Abs. Jerk", unit: " m/s³", get: |m| Some(m.mean_abs_jerk), best: Best::Min };
/// The `Collisions` row.
pub const COLLISIONS: Row = Row { label: "Collisions", unit: "", get: |m| Some(m.collisions as f64), best: Best::Min };
/// The `Min Time Gap` row.
pub const MIN_TIME_GAP: Row = Row { label: "Min Time Gap", unit: " s", get: |m| m.min_time_gap, best: Best::Max };

/// The rows of the paper's Tables I–IV, then this project's extra rows.
pub const ROWS: &[Row] = &[
    AVG_REWARD,
    MAE,
    RMSE,
    R2,
    MEAN_DISTANCE,
    SAFE_ZONE,
    MIN_DISTANCE,
    MAX_DISTANCE,
    MEAN_JERK,
    MAX_JERK,
    JERK_VARIANCE,
    MEAN_ABS_JERK,
    COLLISIONS,
    MIN_TIME_GAP,
];

/// The paper's table title of a segment.
pub fn table_title(s: Segment) -> &'static str {
    match s {
        Segment::Easy => "Table I: easy profile (steps 0–1199)",
        Segment::Medium => "Table II: medium profile (steps 1200–2399)",
        Segment::Difficult => "Table III: difficult profile (steps 2400–3599)",
        Segment::Overall => "Table IV: overall (all steps)",
    }
}

/// [`table_title`] for segments of the given lengths (steps): the paper's title when they are
/// the paper's 1,200 steps each, else the level's table over the steps it has (a scene's run is
/// one segment, the easy one).
pub fn segment_title(s: Segment, lengths: [u64; 3]) -> String {
    let paper = acc_core::profile::PROFILE_LEN as u64;
    let Some(i) = Segment::ALL[..3].iter().position(|&x| x == s) else {
        return table_title(s).into();
    };
    if lengths == [paper; 3] {
        return table_title(s).into();
    }
    let (start, n) = (lengths[..i].iter().sum::<u64>(), lengths[i]);
    let (number, level) = (["I", "II", "III"][i], s.name());
    match n {
        0 => format!("Table {number}: {level} profile (no steps)"),
        _ => format!("Table {number}: {level} profile (steps {start}–{})", start + n - 1),
    }
}

/// Formats a value of a row with its unit (3 decimals; 2 for percentages; a count as an
/// integer, or with 2 decimals when it is a mean over runs that is not one: 7 collisions in 9
/// runs print 0.78, not 1).
pub fn format_value(row: &Row, v: Option<f64>) -> String {
    match v {
        None => "n/a".into(),
        // `+ 0.0` turns −0 (a zero gap) into 0.
        Some(v) if row.label == COLLISIONS.label && v.fract() == 0.0 => format!("{:.0}", v + 0.0),
        Some(v) if row.label == COLLISIONS.label => format!("{v:.2}"),
        Some(v) if row.unit == "%" => format!("{v:.2}%"),
        Some(v) => format!("{v:.3}{}", row.unit),
    }
}

/// The indices of the best values of a row: the best and every value that ties with it at the
/// precision the tables print (so equal-looking cells are marked alike). Empty when the row has
/// no best or no value.
pub fn best_indices(row: &Row, values: &[Option<f64>]) -> Vec<usize> {
    let key = |v: f64| match row.best {
        Best::Max => -v,
        Best::Min => v,
        Best::MinAbs => v.abs(),
        Best::None => 0.0,
    };
    if row.best == Best::None {
        return Vec::new();
    }
    let keys: Vec<(usize, f64)> = values.iter().enumerate().filter_map(|(i, v)| v.map(|v| (i, key(v)))).collect();
    let Some(best) = keys.iter().map(|k| k.1).min_by(f64::total_cmp) else { return Vec::new() };
    let precision = if row.unit == "%" { 0.005 } else { 0.0005 };
    keys.into_iter().filter(|(_, k)| (k - best).abs() < precision).map(|(i, _)| i).collect()
}

/// `metrics.md` of one policy: the four tables with one value column.
pub fn metrics_md(title: &str, m: &EvalMetrics) -> String {
    let mut s = format!("# {title}\n");
    let lengths = [Segment::Easy, Segment::Medium, Segment::Difficult].map(|seg| m.get(seg).steps);
    for seg in Segment::ALL {
        let _ = writeln!(s, "\n## {}\n\n| metric | value |\n|---|---|", segment_title(seg, lengths));
        for row in ROWS {
            let _ = writeln!(s, "| {} | {} |", row.label, format_value(row, (row.get)(m.get(seg))));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_are_titled_by_the_steps_their_segments_hold() {
        assert_eq!(segment_title(Segment::Medium, [1200; 3]), table_title(Segment::Medium));
        assert_eq!(segment_title(Segment::Easy, [265, 0, 0]), "Table I: easy profile (steps 0–264)");
        assert_eq!(segment_title(Segment::Difficult, [265, 0, 0]), "Table III: difficult profile (no steps)");
        assert_eq!(segment_title(Segment::Medium, [10, 20, 30]), "Table II: medium profile (steps 10–29)");
        assert_eq!(segment_title(Segment::Overall, [265, 0, 0]), table_title(Segment::Overall));
    }

    #[test]
    fn best_marks_every_tie_at_printed_precision() {
        let safe = ROWS.iter().find(|r| r.label == "Safe Zone %").unwrap();
        assert_eq!(best_indices(safe, &[Some(99.19), Some(100.0), Some(100.0), None]), vec![1, 2]);
        let jerk = ROWS.iter().find(|r| r.label == "Mean Jerk").unwrap();
        assert_eq!(best_indices(jerk, &[Some(0.0001), Some(-0.0002), Some(0.01)]), vec![0, 1]);
        let mae = ROWS.iter().find(|r| r.label == "MAE").unwrap();
        assert_eq!(best_indices(mae, &[Some(0.534), Some(0.518)]), vec![1]);
        let dist = ROWS.iter().find(|r| r.label == "Mean Distance").unwrap();
        assert!(best_indices(dist, &[Some(1.0)]).is_empty());
    }

    #[test]
    fn a_count_prints_as_an_integer_and_a_mean_count_keeps_its_fraction() {
        let collisions = ROWS.iter().find(|r| r.label == "Collisions").unwrap();
        assert_eq!(format_value(collisions, Some(7.0)), "7");
        assert_eq!(format_value(collisions, Some(-0.0)), "0");
        assert_eq!(format_value(collisions, Some(7.0 / 9.0)), "0.78");
        assert_eq!(format_value(collisions, Some(-1.0 / 9.0)), "-0.11");
    }
}
