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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn bootstrap_brackets_the_mean() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        let (lo, hi) = bootstrap_ci(&v, 2000, 0);
        assert!(lo < 4.0 && 4.0 < hi && lo >= 1.0 && hi <= 10.0);
        assert_eq!(bootstrap_ci(&[5.0, 5.0], 100, 1), (5.0, 5.0));
    }
}
