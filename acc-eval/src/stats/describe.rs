//! One number for a set of runs: mean, median, rliable's interquartile mean, quantiles and
//! Tukey's lower fence.

/// The interquartile mean as rliable's `aggregate_iqm` computes it, `scipy.stats.trim_mean(x,
/// 0.25)`: sorted, ⌊n/4⌋ values dropped at each end, the rest averaged (at n = 10 the middle 6).
/// NaN for no values.
pub fn iqm(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    mean(&v[cut..v.len() - cut])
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
    median_of_sorted(&v)
}

/// [`median`] of values already sorted ascending.
pub(crate) fn median_of_sorted(v: &[f64]) -> f64 {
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
    quantile_of_sorted(&v, q)
}

/// [`quantile`] of values already sorted ascending.
pub(crate) fn quantile_of_sorted(v: &[f64], q: f64) -> f64 {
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

/// The median absolute deviation from the median, scaled by 1.4826 so that it estimates the
/// standard deviation of normal data; a single collapsed run barely moves it (NaN for no values).
pub fn robust_sd(values: &[f64]) -> f64 {
    let m = median(values);
    let deviations: Vec<f64> = values.iter().map(|v| (v - m).abs()).collect();
    1.4826 * median(&deviations)
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn iqm_is_scipys_trim_mean_at_a_quarter() {
        // Reference values from scipy 1.17.1, `scipy.stats.trim_mean(x, 0.25)`:
        // n = 10 drops 2 at each end (the middle 6: 1, 2, 3, 4, 5.5, 6) → 3.5833333333333335;
        let ten = [3.0, -1.0, 7.5, 2.0, 10.0, 4.0, -3.0, 6.0, 5.5, 1.0];
        assert_eq!(iqm(&ten), 3.5833333333333335);
        // n = 5 drops 1 (2, 3, 4) → 3.0; n = 7 drops 1 (2 … 6) → 4.0; n = 8 drops 2 (3 … 6).
        assert_eq!(iqm(&[1.0, 2.0, 3.0, 4.0, 5.0]), 3.0);
        assert_eq!(iqm(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]), 4.0);
        assert_eq!(iqm(&[8.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]), 4.5);
        // Fewer than 4 values drop nothing.
        assert_eq!(iqm(&[7.0]), 7.0);
        assert_eq!(iqm(&[1.0, 2.0, 6.0]), 3.0);
        assert!(iqm(&[]).is_nan());
    }

    #[test]
    fn mean_median_and_spread_by_hand() {
        assert_eq!(mean(&[1.0, 2.0, 6.0]), 3.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[5.0, 1.0, 3.0]), 3.0);
        assert!(median(&[]).is_nan());
        // Median 3, deviations 2 1 0 1 97 → their median 1 → 1.4826: the 100 does not count.
        assert_eq!(robust_sd(&[1.0, 2.0, 3.0, 4.0, 100.0]), 1.4826);
    }
}
