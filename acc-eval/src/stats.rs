//! Statistics across seeds: the interquartile mean and the percentile-bootstrap interval of the
//! mean (a fixed generator, so every report is reproducible).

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

/// The 95% percentile-bootstrap confidence interval of the mean.
pub fn bootstrap_ci(values: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    // Stream 0 of the seed: what `ChaCha8Rng::seed_from_u64(seed)` gives.
    let mut rng = random::stream(seed, 0);
    let n = values.len();
    let mut means: Vec<f64> =
        (0..resamples).map(|_| (0..n).map(|_| values[random::index(&mut rng, n)]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    let q = |p: f64| means[((p * (resamples - 1) as f64).round() as usize).min(resamples - 1)];
    (q(0.025), q(0.975))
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
    fn bootstrap_brackets_the_mean() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        let (lo, hi) = bootstrap_ci(&v, 2000, 0);
        assert!(lo < 4.0 && 4.0 < hi && lo >= 1.0 && hi <= 10.0);
        assert_eq!(bootstrap_ci(&[5.0, 5.0], 100, 1), (5.0, 5.0));
    }
}
