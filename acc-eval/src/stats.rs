//! Statistics across seeds, after Agarwal et al. (2021, rliable): mean, median and the
//! interquartile mean of a set of runs, percentile-bootstrap intervals of any of them, and the
//! probability of improvement `P(X > Y)` between two sets of runs with its interval. Every
//! bootstrap draws from a named stream of a fixed seed, so every report is reproducible.

use acc_core::random;

/// The interquartile mean: the mean of the values between the 25th and 75th percentiles, with
/// fractional weights at the edges (rliable's definition, scipy's `trim_mean(x, 0.25)`).
pub fn iqm(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let (lo, hi) = (0.25 * n, 0.75 * n);
    let mut sum = 0.0;
    for (i, x) in v.iter().enumerate() {
        let (a, b) = (i as f64, i as f64 + 1.0);
        let w = (b.min(hi) - a.max(lo)).max(0.0);
        sum += w * x;
    }
    sum / (hi - lo)
}

/// The arithmetic mean (NaN for no values).
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The median: the middle value, or the mean of the two middle values for an even count (NaN
/// for no values).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The `q`-quantile (`0 ≤ q ≤ 1`) by linear interpolation between the sorted values (numpy's
/// default, R's type 7; NaN for no values).
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let h = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, frac) = (h.floor() as usize, h - h.floor());
    if i + 1 < v.len() { v[i] + frac * (v[i + 1] - v[i]) } else { v[i] }
}

/// Tukey's lower fence: the first quartile less 1.5 interquartile ranges. Scores below it are
/// the outliers of a box plot.
pub fn lower_fence(values: &[f64]) -> f64 {
    let (q1, q3) = (quantile(values, 0.25), quantile(values, 0.75));
    q1 - 1.5 * (q3 - q1)
}

/// The 2.5 % and 97.5 % points of sorted bootstrap statistics (nearest rank).
fn interval(mut stats: Vec<f64>) -> (f64, f64) {
    stats.sort_by(f64::total_cmp);
    let n = stats.len();
    let q = |p: f64| stats[((p * (n - 1) as f64).round() as usize).min(n - 1)];
    (q(0.025), q(0.975))
}

/// The 95 % percentile-bootstrap confidence interval of `statistic` (e.g. [`mean`], [`median`],
/// [`iqm`]): `resamples` resamples of `values` with replacement, from stream 0 of `seed`.
///
/// # Panics
/// If `values` is empty or `resamples` is 0.
pub fn bootstrap_ci_of(values: &[f64], statistic: fn(&[f64]) -> f64, resamples: usize, seed: u64) -> (f64, f64) {
    assert!(!values.is_empty() && resamples > 0, "a bootstrap needs values and resamples");
    // Stream 0 of the seed: what `ChaCha8Rng::seed_from_u64(seed)` gives.
    let mut rng = random::stream(seed, 0);
    let n = values.len();
    let mut sample = vec![0.0; n];
    interval(
        (0..resamples)
            .map(|_| {
                sample.iter_mut().for_each(|s| *s = values[random::index(&mut rng, n)]);
                statistic(&sample)
            })
            .collect(),
    )
}

/// The 95 % percentile-bootstrap confidence interval of the mean (see [`bootstrap_ci_of`]).
pub fn bootstrap_ci(values: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    bootstrap_ci_of(values, mean, resamples, seed)
}

/// The probability of improvement `P(X > Y)`: the chance that a run drawn from `x` scores higher
/// than one drawn from `y`, ties counted half (the Mann–Whitney `U / (n·m)`). 0.5 means no
/// difference. NaN when either set is empty.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    let wins: f64 = x
        .iter()
        .map(|a| {
            y.iter()
                .map(|b| match a.total_cmp(b) {
                    std::cmp::Ordering::Greater => 1.0,
                    std::cmp::Ordering::Equal => 0.5,
                    std::cmp::Ordering::Less => 0.0,
                })
                .sum::<f64>()
        })
        .sum();
    wins / (x.len() * y.len()) as f64
}

/// The 95 % stratified-bootstrap interval of [`probability_of_improvement`]: `x` and `y` are
/// resampled independently (each set is its own stratum), from stream 1 of `seed`.
///
/// # Panics
/// If either set is empty or `resamples` is 0.
pub fn probability_of_improvement_ci(x: &[f64], y: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    assert!(!x.is_empty() && !y.is_empty() && resamples > 0, "a bootstrap needs values and resamples");
    let mut rng = random::stream(seed, 1);
    let (mut sx, mut sy) = (vec![0.0; x.len()], vec![0.0; y.len()]);
    interval(
        (0..resamples)
            .map(|_| {
                sx.iter_mut().for_each(|s| *s = x[random::index(&mut rng, x.len())]);
                sy.iter_mut().for_each(|s| *s = y[random::index(&mut rng, y.len())]);
                probability_of_improvement(&sx, &sy)
            })
            .collect(),
    )
}

/// Relabelings a permutation test enumerates exactly; above this it draws [`PERMUTATION_DRAWS`].
const EXACT_PERMUTATIONS: u64 = 200_000;
/// Random relabelings of a permutation test too large to enumerate.
const PERMUTATION_DRAWS: usize = 20_000;

/// The two-sided permutation p-value of `P(X > Y) = 0.5` (the Mann–Whitney test with ties
/// counted half): the share of the ways of splitting the pooled runs into sets of `x`'s and
/// `y`'s sizes whose [`probability_of_improvement`] lies at least as far from 0.5 as the
/// observed one. Exact (every split) up to 200,000 splits, else 20,000 random splits from stream
/// 2 of `seed`. The bootstrap interval of `P(X > Y)` alone is overconfident on a few runs (three
/// against three that all win gives [1, 1]); this test says how often chance alone would do as
/// well (that case: 2 of 20 splits, p = 0.1).
///
/// # Panics
/// If either set is empty.
pub fn permutation_p_value(x: &[f64], y: &[f64], seed: u64) -> f64 {
    assert!(!x.is_empty() && !y.is_empty(), "a permutation test needs values on both sides");
    let pooled: Vec<f64> = x.iter().chain(y).copied().collect();
    let (n, total) = (x.len(), pooled.len());
    let distance = |p: f64| (p - 0.5).abs();
    let observed = distance(probability_of_improvement(x, y)) - 1e-12;
    let (mut a, mut b) = (Vec::with_capacity(n), Vec::with_capacity(total - n));
    let mut split = |pick: &dyn Fn(usize) -> bool| {
        a.clear();
        b.clear();
        for (i, &v) in pooled.iter().enumerate() {
            if pick(i) { a.push(v) } else { b.push(v) }
        }
        distance(probability_of_improvement(&a, &b)) >= observed
    };
    let splits = (0..n as u64).fold(1u64, |c, k| c.saturating_mul(total as u64 - k) / (k + 1));
    if splits <= EXACT_PERMUTATIONS && total < 64 {
        // Every n-subset of the pooled indices as a bit mask, in increasing order (Gosper's hack).
        let (mut mask, end) = ((1u64 << n) - 1, 1u64 << total);
        let mut extreme = 0u64;
        while mask < end {
            extreme += u64::from(split(&|i| (mask >> i) & 1 == 1));
            let low = mask & mask.wrapping_neg();
            let ripple = mask + low;
            mask = (((ripple ^ mask) >> 2) / low) | ripple;
        }
        extreme as f64 / splits as f64
    } else {
        let mut rng = random::stream(seed, 2);
        let mut order: Vec<usize> = (0..total).collect();
        let mut chosen = vec![false; total];
        let mut extreme = 0usize;
        for _ in 0..PERMUTATION_DRAWS {
            for i in (1..total).rev() {
                order.swap(i, random::index(&mut rng, i + 1));
            }
            chosen.fill(false);
            order[..n].iter().for_each(|&i| chosen[i] = true);
            extreme += usize::from(split(&|i| chosen[i]));
        }
        extreme as f64 / PERMUTATION_DRAWS as f64
    }
}

/// Holm's step-down adjustment of `p_values` for the number of tests: sorted ascending, the
/// k-th smallest (from 0) becomes `(m − k)·p`, raised to the largest adjusted value before it
/// and capped at 1; returned in the input order. A test is significant at level α after
/// correction when its adjusted p is below α. Holm controls the chance of any false verdict
/// among the `m` at α, and is never less powerful than Bonferroni.
pub fn holm(p_values: &[f64]) -> Vec<f64> {
    let m = p_values.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p_values[a].total_cmp(&p_values[b]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0_f64;
    for (k, &i) in order.iter().enumerate() {
        running = running.max(((m - k) as f64 * p_values[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holm_by_hand() {
        // Sorted 0.01, 0.03, 0.04: 3 × 0.01 = 0.03, 2 × 0.03 = 0.06, 1 × 0.04 = 0.04 raised to
        // 0.06; back in the input order.
        let a = holm(&[0.01, 0.04, 0.03]);
        let want = [0.03, 0.06, 0.06];
        assert!(a.iter().zip(want).all(|(x, w)| (x - w).abs() < 1e-12), "{a:?}");
        // Capped at 1, and one test is its own adjustment.
        assert_eq!(holm(&[0.6, 0.7]), vec![1.0, 1.0]);
        assert_eq!(holm(&[0.02]), vec![0.02]);
        assert!(holm(&[]).is_empty());
    }

    #[test]
    fn quantiles_and_the_fence_by_hand() {
        let v = [4.0, 1.0, 3.0, 2.0, 10.0];
        // Sorted 1 2 3 4 10: q = 0.25 at h = 1 (2.0), q = 0.75 at h = 3 (4.0), the median 3.0,
        // q = 0.1 at h = 0.4 (1.4); the fence 2 - 1.5 * 2 = -1.
        assert_eq!([quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75)], [2.0, 3.0, 4.0]);
        assert!((quantile(&v, 0.1) - 1.4).abs() < 1e-12);
        assert_eq!((quantile(&v, 0.0), quantile(&v, 1.0)), (1.0, 10.0));
        assert_eq!(lower_fence(&v), -1.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn iqm_matches_trimmed_mean() {
        // scipy.stats.trim_mean([1..8], 0.25) = mean(3, 4, 5, 6) = 4.5
        assert_eq!(iqm(&[8.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]), 4.5);
        // n = 5: weights 0.75·x2 + x3 + 0.75·x4 over 2.5 → with 1..5: (1.5 + 3 + 3) / 2.5 = 3
        assert!((iqm(&[1.0, 2.0, 3.0, 4.0, 5.0]) - 3.0).abs() < 1e-12);
        assert_eq!(iqm(&[7.0]), 7.0);
    }

    #[test]
    fn mean_median_and_probability_of_improvement_by_hand() {
        assert_eq!(mean(&[1.0, 2.0, 6.0]), 3.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[5.0, 1.0, 3.0]), 3.0);
        assert!(median(&[]).is_nan());
        // x = [1, 2, 3] against y = [2, 2]: 1 loses twice, 2 ties twice (2 × ½), 3 wins twice: 3 / 6.
        assert_eq!(probability_of_improvement(&[1.0, 2.0, 3.0], &[2.0, 2.0]), 0.5);
        assert_eq!(probability_of_improvement(&[3.0, 4.0], &[1.0, 2.0]), 1.0);
        assert_eq!(probability_of_improvement(&[1.0, 2.0], &[3.0, 4.0]), 0.0);
        // [1, 5] vs [2, 3, 4]: 1 wins none, 5 wins all three: 3 / 6.
        assert_eq!(probability_of_improvement(&[1.0, 5.0], &[2.0, 3.0, 4.0]), 0.5);
        assert_eq!(probability_of_improvement_ci(&[1.0, 1.0], &[1.0], 500, 3), (0.5, 0.5));
        let (lo, hi) = probability_of_improvement_ci(&[3.0, 4.0, 5.0, 6.0], &[1.0, 2.0, 3.0, 3.5], 2000, 0);
        assert!(lo < 0.9 && hi == 1.0 && lo > 0.3, "({lo}, {hi})");
        // The generic interval of the mean is the mean's interval, resample for resample.
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(bootstrap_ci_of(&v, mean, 1000, 9), bootstrap_ci(&v, 1000, 9));
        let (lo, hi) = bootstrap_ci_of(&v, median, 1000, 9);
        assert!(lo >= 1.0 && hi <= 10.0 && lo <= 3.0 && 3.0 <= hi);
    }

    #[test]
    fn permutation_p_values_by_hand() {
        // {3, 4} vs {1, 2}: of the 6 splits of {1, 2, 3, 4} into pairs, only {3, 4} | {1, 2} and
        // {1, 2} | {3, 4} are as extreme (P = 1 and P = 0): p = 2 / 6.
        assert!((permutation_p_value(&[3.0, 4.0], &[1.0, 2.0], 0) - 2.0 / 6.0).abs() < 1e-12);
        // Three against three that all win: 2 of C(6, 3) = 20 splits.
        assert!((permutation_p_value(&[4.0, 5.0, 6.0], &[1.0, 2.0, 3.0], 0) - 0.1).abs() < 1e-12);
        // Five against five that all win: 2 / 252.
        let (x, y) = ([6.0, 7.0, 8.0, 9.0, 10.0], [1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!((permutation_p_value(&x, &y, 0) - 2.0 / 252.0).abs() < 1e-12);
        // All tied: every split is as extreme as P = 0.5 itself.
        assert_eq!(permutation_p_value(&[1.0, 1.0], &[1.0, 1.0], 0), 1.0);
        // Too many splits to enumerate (C(40, 20)): random splits, and all-win stays rare.
        let x: Vec<f64> = (20..40).map(f64::from).collect();
        let y: Vec<f64> = (0..20).map(f64::from).collect();
        assert!(permutation_p_value(&x, &y, 0) < 1e-3);
        let mixed: Vec<f64> = (0..20).map(|i| f64::from(2 * i)).collect();
        let other: Vec<f64> = (0..20).map(|i| f64::from(2 * i + 1)).collect();
        assert!(permutation_p_value(&mixed, &other, 0) > 0.5);
    }

    #[test]
    fn bootstrap_brackets_the_mean() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        let (lo, hi) = bootstrap_ci(&v, 2000, 0);
        assert!(lo < 4.0 && 4.0 < hi && lo >= 1.0 && hi <= 10.0);
        assert_eq!(bootstrap_ci(&[5.0, 5.0], 100, 1), (5.0, 5.0));
    }
}
