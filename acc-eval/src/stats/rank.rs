//! Rank tests and the shift estimates that go with them: the Wilcoxon signed-rank test of paired
//! differences (runs of two schedules that share a seed) and their median with the sign test's
//! distribution-free interval; for two independent samples, the Hodges–Lehmann shift with its
//! exact interval, as R's `wilcox.test(x, y, conf.int = TRUE, exact = TRUE)` computes it.

use super::describe::median_of_sorted;

/// The signed-rank test of a set of paired differences.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedRank {
    /// Differences that are not zero (zeros are dropped, scipy's `zero_method="wilcox"`).
    pub n: usize,
    /// The sum of the ranks of the positive differences (ties share the mean of their ranks).
    pub w_plus: f64,
    /// The two-sided p-value of "the differences are symmetric about 0": `2·min(P(W ≤ w),
    /// P(W ≥ w))` capped at 1, under the exact distribution of `W` over the `2ⁿ` equally likely
    /// signs of these ranks (exact also with ties: the distribution is of the tied ranks).
    pub p_value: f64,
}

/// The Wilcoxon signed-rank test of `d` (scipy's `wilcoxon(d)` when no `|d|` tie; with ties the
/// exact conditional test, where scipy would switch to its normal approximation). No nonzero
/// difference gives `p = 1`.
pub fn signed_rank(d: &[f64]) -> SignedRank {
    let nonzero: Vec<f64> = d.iter().copied().filter(|&x| x != 0.0).collect();
    let n = nonzero.len();
    let ranks = ranks_of_magnitudes(&nonzero);
    // Twice the (possibly half-integer) ranks are integers: the distribution of twice W.
    let doubled: Vec<usize> = ranks.iter().map(|&r| (2.0 * r).round() as usize).collect();
    let counts = subset_sum_counts(&doubled);
    let total: f64 = counts.iter().sum();
    let observed: usize = nonzero.iter().zip(&doubled).filter(|&(&x, _)| x > 0.0).map(|(_, &r)| r).sum();
    let at_most = counts[..=observed].iter().sum::<f64>() / total;
    let at_least = counts[observed..].iter().sum::<f64>() / total;
    SignedRank { n, w_plus: observed as f64 / 2.0, p_value: (2.0 * at_most.min(at_least)).min(1.0) }
}

/// The ranks 1..n of `|x|`, ties given the mean of the ranks they span.
fn ranks_of_magnitudes(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].abs().total_cmp(&x[b].abs()));
    let mut ranks = vec![0.0; x.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && x[order[j + 1]].abs() == x[order[i]].abs() {
            j += 1;
        }
        let shared = (i + j) as f64 / 2.0 + 1.0;
        order[i..=j].iter().for_each(|&k| ranks[k] = shared);
        i = j + 1;
    }
    ranks
}

/// `counts[s]`: how many subsets of `items` sum to `s` (each subset a sign pattern).
fn subset_sum_counts(items: &[usize]) -> Vec<f64> {
    let mut counts = vec![0.0; items.iter().sum::<usize>() + 1];
    counts[0] = 1.0;
    let mut reach = 0;
    for &r in items {
        reach += r;
        for s in (r..=reach).rev() {
            counts[s] += counts[s - r];
        }
    }
    counts
}

/// A shift estimate with its distribution-free interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shift {
    /// The Hodges–Lehmann estimate.
    pub estimate: f64,
    /// The interval's ends, in the data's units.
    pub ci: (f64, f64),
    /// The interval's exact coverage (at least the level asked for when there are enough runs;
    /// e.g. 0.979 for the median of 10 differences at 0.95, 0.9375 for 5, the most 5 allow).
    pub coverage: f64,
}

/// The median of paired differences `d` and its distribution-free interval: the `k`-th smallest
/// to the `k`-th largest difference, `k` the `(1 − level)/2` quantile of Binomial(n, ½) (at least
/// 1), the interval a sign test inverts. It assumes nothing of the differences' shape (the
/// signed-rank interval assumes symmetry), so one collapsed seed moves only the end it is beyond:
/// at n = 10 the interval is the 2nd to the 9th difference, coverage 97.85 %.
///
/// # Panics
/// If `d` is empty.
pub fn median_difference(d: &[f64], level: f64) -> Shift {
    assert!(!d.is_empty(), "a shift needs differences");
    let mut sorted = d.to_vec();
    sorted.sort_by(f64::total_cmp);
    // Binomial(n, ½) counts: C(n, i), the sign patterns with i differences above the median.
    let ones = vec![1; d.len()];
    interval_from(sorted, &subset_sum_counts(&ones), level)
}

/// The two-sample Hodges–Lehmann shift of `x` over `y`: the median of the `n·m` differences
/// `xᵢ − yⱼ`, and the interval between the `k`-th smallest and `k`-th largest of them, `k` the
/// Mann–Whitney statistic's `(1 − level)/2` quantile (at least 1), as R's `wilcox.test(x, y,
/// conf.int = TRUE, exact = TRUE)` gives it.
///
/// # Panics
/// If either set is empty.
pub fn hodges_lehmann(x: &[f64], y: &[f64], level: f64) -> Shift {
    assert!(!x.is_empty() && !y.is_empty(), "a shift needs values on both sides");
    let mut diffs: Vec<f64> = x.iter().flat_map(|a| y.iter().map(move |b| a - b)).collect();
    diffs.sort_by(f64::total_cmp);
    interval_from(diffs, &mann_whitney_counts(x.len(), y.len()), level)
}

/// `counts[u]`: the arrangements of `m` against `n` values (no ties) in which `u` pairs have the
/// first above the second, by the recursion on the largest value.
fn mann_whitney_counts(m: usize, n: usize) -> Vec<f64> {
    // table[i][j][u] for i of the first set and j of the second, built up in i.
    let mut prev: Vec<Vec<f64>> = (0..=n).map(|_| vec![1.0]).collect();
    for i in 1..=m {
        let mut row: Vec<Vec<f64>> = Vec::with_capacity(n + 1);
        row.push(vec![1.0]);
        for j in 1..=n {
            // The largest of the i + j values is one of the first set (it beats all j) or of
            // the second (it beats none of the first).
            let mut c = vec![0.0; i * j + 1];
            for (u, &v) in prev[j].iter().enumerate() {
                c[u + j] += v;
            }
            for (u, &v) in row[j - 1].iter().enumerate() {
                c[u] += v;
            }
            row.push(c);
        }
        prev = row;
    }
    prev.swap_remove(n)
}

/// The median of the sorted `values` and R's exact interval for a rank statistic whose null
/// distribution is `counts` (`counts[q]`: the arrangements giving `q`): the `k`-th smallest to
/// the `k`-th largest value, `k` the smallest `q` with `P(≤ q) ≥ (1 − level)/2`, at least 1.
fn interval_from(values: Vec<f64>, counts: &[f64], level: f64) -> Shift {
    let total: f64 = counts.iter().sum();
    let tail = (1.0 - level) / 2.0;
    let mut cumulative = 0.0;
    let mut k = counts.len() - 1;
    for (q, &c) in counts.iter().enumerate() {
        cumulative += c / total;
        if cumulative >= tail - 1e-12 {
            k = q;
            break;
        }
    }
    let k = k.max(1);
    let below: f64 = counts[..k].iter().sum::<f64>() / total;
    let m = values.len();
    Shift { estimate: median_of_sorted(&values), ci: (values[k - 1], values[m - k]), coverage: 1.0 - 2.0 * below }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_rank_matches_scipy() {
        // Darwin's plant heights, scipy's `wilcoxon` doc example (scipy 1.17.1): W⁻ = 24, exact
        // two-sided p = 0.041259765625.
        let d = [6.0, 8.0, 14.0, 16.0, 23.0, 24.0, 28.0, 29.0, 41.0, -48.0, 49.0, 56.0, 60.0, -67.0, 75.0];
        let r = signed_rank(&d);
        assert_eq!((r.n, r.w_plus), (15, 120.0 - 24.0));
        assert_eq!(r.p_value, 0.041259765625);
        // Ten differences, three negative (ranks 2, 5 and 1 of 0.1 … 1.5): scipy gives W⁻ = 9 and
        // p = 0.064453125 (66 of the 1,024 sign patterns as extreme).
        let d = [0.8, -0.3, 1.2, 0.5, -0.1, 0.9, 1.5, 0.2, -0.6, 1.1];
        assert_eq!(signed_rank(&d).p_value, 0.064453125);
    }

    #[test]
    fn signed_rank_by_hand() {
        // All 10 positive: only all-plus and all-minus are as extreme, 2 / 1024.
        let up: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(signed_rank(&up).p_value, 2.0 / 1024.0);
        // Zeros are dropped: three positive of three, 2 / 8.
        assert_eq!(signed_rank(&[0.0, 1.0, 2.0, 3.0, 0.0]), SignedRank { n: 3, w_plus: 6.0, p_value: 0.25 });
        // Ties: |d| = 1, 1, 2 rank 1.5, 1.5, 3. Signs (+, −, +) give W⁺ = 4.5; the 8 patterns give
        // W⁺ = 0, 1.5, 1.5, 3, 3, 4.5, 4.5, 6: ≤ 4.5 in 7, ≥ 4.5 in 3, so p = 2 · 3/8.
        assert_eq!(signed_rank(&[1.0, -1.0, 2.0]).p_value, 0.75);
        // (+, +, +): W⁺ = 6, as extreme in 2 of 8 → 0.25, whatever the tie.
        assert_eq!(signed_rank(&[1.0, 1.0, 2.0]).p_value, 0.25);
        assert_eq!(signed_rank(&[0.0, 0.0]).p_value, 1.0);
    }

    #[test]
    fn median_difference_by_hand_and_against_scipy() {
        // n = 10: P(B ≤ 1) = 11/1024 < 0.025 ≤ P(B ≤ 2) = 56/1024, so k = 2: the 2nd smallest and
        // 2nd largest, coverage 1 − 2·11/1024 = 0.978515625 (scipy 1.17.1: 1 − 2·binom.cdf(1, 10,
        // ½)). The collapsed 100 moves nothing but the end beyond it.
        let d = [0.8, -0.3, 1.2, 0.5, -0.1, 0.9, 1.5, 0.2, -0.6, 100.0];
        let s = median_difference(&d, 0.95);
        assert_eq!((s.estimate, s.ci, s.coverage), (0.65, (-0.3, 1.5), 0.978515625));
        // n = 20: k = 6, coverage 1 − 2·binom.cdf(5, 20, ½) = 0.9586105346679688 (scipy).
        let d: Vec<f64> = (1..=20).map(f64::from).collect();
        let s = median_difference(&d, 0.95);
        assert_eq!((s.estimate, s.ci), (10.5, (6.0, 15.0)));
        assert!((s.coverage - 0.9586105346679688).abs() < 1e-15);
        // n = 5 cannot reach 95 %: k = 1, the extremes, coverage 1 − 2/32.
        assert_eq!(
            median_difference(&[3.0, 1.0, 4.0, 1.5, 5.0], 0.95),
            Shift { estimate: 3.0, ci: (1.0, 5.0), coverage: 0.9375 }
        );
    }

    #[test]
    fn unpaired_shift_matches_an_enumeration_and_hand_counts() {
        // 5 against 6: enumerating the C(11, 5) = 462 splits (Python, itertools) gives k = 4, the
        // 4th smallest and 4th largest of the 30 differences (0.25, 2.75), coverage
        // 0.9696969696969697, median difference 1.5.
        let (x, y) = ([1.5, 2.5, 0.5, 3.0, 2.0], [1.0, 0.0, 0.75, -0.5, 1.25, 0.25]);
        let s = hodges_lehmann(&x, &y, 0.95);
        assert_eq!((s.estimate, s.ci), (1.5, (0.25, 2.75)));
        assert!((s.coverage - 0.9696969696969697).abs() < 1e-12);
        // 3 against 3: P(U = 0) = 1/20 ≥ 0.025, k = 1, coverage 0.9; 4 against 4: P(U ≤ 0) =
        // 1/70, P(U ≤ 1) = 2/70 ≥ 0.025, k = 1, coverage 1 − 2/70.
        assert_eq!(hodges_lehmann(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0], 0.95).coverage, 0.9);
        assert!((hodges_lehmann(&[1.0; 4], &[0.0; 4], 0.95).coverage - (1.0 - 2.0 / 70.0)).abs() < 1e-12);
        assert_eq!(mann_whitney_counts(2, 2), vec![1.0, 1.0, 2.0, 1.0, 1.0]);
    }
}
