//! Bootstrap intervals over seeds: bias-corrected and accelerated (BCa, Efron & Tibshirani 1993,
//! §14.3), as `scipy.stats.bootstrap(method="BCa")` computes them. At ten seeds with an outlier
//! the plain percentile interval under-covers on the outlier's side; BCa moves its ends by the
//! bootstrap distribution's bias (`z₀`) and skew (the jackknife's acceleration `a`).

use acc_core::random;
use statrs::distribution::{ContinuousCDF, Normal};

use super::describe::{mean, quantile_of_sorted};

/// Resamples of the reports' BCa intervals. At ten seeds with one collapsed run the corrected
/// lower level is near 0.1 %, in the sparse tail of resamples that drew the outlier four or five
/// times: for the sweep's anti mean reward, eight sets of 10,000 resamples (numpy) put the lower
/// end anywhere from −1.64 to −1.87; eight sets of 100,000 (scipy's `bootstrap`) from −1.863 to
/// −1.852.
pub const RESAMPLES: usize = 100_000;

/// The 95 % BCa bootstrap interval of `statistic` (e.g. [`mean`](super::mean()),
/// [`median`](super::median()), [`iqm`](super::iqm())) over `values`: `resamples` resamples with
/// replacement from stream 0 of `seed`, the bias and acceleration as in [`bca_interval`]. One
/// value gives the interval `[v, v]`.
///
/// # Panics
/// If `values` is empty or `resamples` is 0.
pub fn bca_ci_of(values: &[f64], statistic: fn(&[f64]) -> f64, resamples: usize, seed: u64) -> (f64, f64) {
    assert!(!values.is_empty() && resamples > 0, "a bootstrap needs values and resamples");
    let theta = statistic(values);
    if values.len() == 1 {
        return (theta, theta);
    }
    // Stream 0 of the seed: what `ChaCha8Rng::seed_from_u64(seed)` gives.
    let mut rng = random::stream(seed, 0);
    let n = values.len();
    let mut sample = vec![0.0; n];
    let boot: Vec<f64> = (0..resamples)
        .map(|_| {
            sample.iter_mut().for_each(|s| *s = values[random::index(&mut rng, n)]);
            statistic(&sample)
        })
        .collect();
    let jackknife: Vec<f64> = (0..n)
        .map(|i| {
            let rest: Vec<f64> = values.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &v)| v).collect();
            statistic(&rest)
        })
        .collect();
    bca_interval(theta, boot, &jackknife, 0.95)
}

/// The 95 % BCa bootstrap interval of the mean (see [`bca_ci_of`]).
pub fn bca_ci(values: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    bca_ci_of(values, mean, resamples, seed)
}

/// The BCa interval at `level` (e.g. 0.95) of a statistic whose value on the data is `theta`,
/// given its values on the bootstrap resamples (`boot`) and on the leave-one-out jackknife
/// samples: `z₀ = Φ⁻¹(share of boot below θ, ties half)`, `a = Σ(θ̄ − θᵢ)³ / (6 (Σ(θ̄ − θᵢ)²)^{3/2})`,
/// the ends the boot quantiles (linear interpolation) at `Φ(z₀ + (z₀ + z)/(1 − a (z₀ + z)))` for
/// `z = ±Φ⁻¹((1 + level)/2)`. A jackknife without spread gives `a = 0`; a bias the boot values
/// cannot carry (θ beyond all of them) gives the plain percentile interval.
pub fn bca_interval(theta: f64, mut boot: Vec<f64>, jackknife: &[f64], level: f64) -> (f64, f64) {
    let normal = Normal::standard();
    let b = boot.len() as f64;
    let below = boot.iter().filter(|&&t| t < theta).count() as f64;
    let at_or_below = boot.iter().filter(|&&t| t <= theta).count() as f64;
    let z0 = normal.inverse_cdf((below + at_or_below) / (2.0 * b));
    let centre = mean(jackknife);
    let (cubes, squares) =
        jackknife.iter().fold((0.0, 0.0), |(c, s), t| (c + (centre - t).powi(3), s + (centre - t).powi(2)));
    let a = if squares > 0.0 { cubes / (6.0 * squares.powf(1.5)) } else { 0.0 };
    let z = normal.inverse_cdf((1.0 - level) / 2.0);
    let corrected = |zq: f64| normal.cdf(z0 + (z0 + zq) / (1.0 - a * (z0 + zq)));
    let (mut lo, mut hi) = (corrected(z), corrected(-z));
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = ((1.0 - level) / 2.0, (1.0 + level) / 2.0);
    }
    boot.sort_by(f64::total_cmp);
    (quantile_of_sorted(&boot, lo), quantile_of_sorted(&boot, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Data, resample means and the expected values: scipy 1.17.1,
    /// `scipy.stats._resampling._bca_interval((data,), mean, -1, 0.025, boot, None, numpy)` for the
    /// corrected levels and `numpy.percentile(boot, 100·level)` for the ends; `boot` is 40 means
    /// of `numpy.random.default_rng(7).choice(data, 10)`.
    #[test]
    fn bca_matches_scipy_on_given_resamples() {
        let data = [1.0, 2.0, 3.0, 4.0, 10.0, 2.5, 3.5, 0.5, 6.0, -2.0];
        let boot = vec![
            2.8, 3.85, 4.1, 1.8, 4.45, 3.85, 2.35, 3.95, 2.2, 3.05, 3.05, 3.6, 4.55, 3.4, 3.45, 2.7, 2.15, 2.55, 3.5,
            2.4, 4.35, 2.8, 1.45, 4.3, 2.1, 2.4, 1.65, 3.1, 4.0, 1.85, 2.7, 1.7, 3.45, 3.4, 3.5, 3.9, 2.45, 2.75, 1.5,
            3.05,
        ];
        let jackknife: Vec<f64> = (0..data.len())
            .map(|i| mean(&data.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &v)| v).collect::<Vec<_>>()))
            .collect();
        let (lo, hi) = bca_interval(mean(&data), boot, &jackknife, 0.95);
        // scipy: levels 0.03841772738436379 and 0.9853817561844097, a = 0.03683939607688517.
        assert!((lo - 1.574743705198528).abs() < 1e-9, "{lo}");
        assert!((hi - 4.4929888491191985).abs() < 1e-9, "{hi}");
    }

    #[test]
    fn degenerate_samples_give_a_point() {
        assert_eq!(bca_ci(&[5.0, 5.0], 100, 1), (5.0, 5.0));
        assert_eq!(bca_ci(&[7.0], 100, 1), (7.0, 7.0));
    }

    #[test]
    fn bca_leans_toward_the_outlier_where_percentile_does_not() {
        // Nine runs near 0 and one collapsed: the mean's BCa interval reaches further toward the
        // outlier than the symmetric-looking percentile interval of the same resamples.
        let v = [0.0, 0.1, -0.1, 0.05, -0.05, 0.02, -0.02, 0.08, -0.08, -3.0];
        let (lo, hi) = bca_ci(&v, 10_000, 0);
        let percentile_lo = {
            let mut rng = random::stream(0, 0);
            let mut m: Vec<f64> = (0..10_000)
                .map(|_| mean(&(0..10).map(|_| v[random::index(&mut rng, 10)]).collect::<Vec<_>>()))
                .collect();
            m.sort_by(f64::total_cmp);
            quantile_of_sorted(&m, 0.025)
        };
        assert!(lo < percentile_lo && lo >= -3.0 && hi <= 0.1 && lo < mean(&v) && mean(&v) < hi, "{lo} {hi}");
    }
}
