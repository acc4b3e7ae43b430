//! How large a difference a set of seeds can see: the minimum detectable effect.

use statrs::distribution::{ContinuousCDF, StudentsT};

use super::describe::robust_sd;

/// The test level of the minimum detectable effect (two-sided).
pub const MDE_ALPHA: f64 = 0.05;
/// The power at which an effect counts as detectable.
pub const MDE_POWER: f64 = 0.8;

/// `t_{df}(p)`, Student's t quantile.
fn t_quantile(df: f64, p: f64) -> f64 {
    StudentsT::new(0.0, 1.0, df).expect("a positive number of degrees of freedom").inverse_cdf(p)
}

/// The smallest shift of the mean paired difference that a two-sided paired t-test at
/// [`MDE_ALPHA`] detects with [`MDE_POWER`] power at `d.len()` seeds:
/// `(t_{n−1}(1 − α/2) + t_{n−1}(power)) · σ / √n`, with `σ` the differences' [`robust_sd`], so
/// that one collapsed run does not set the yardstick (the signed-rank test used for the verdicts
/// has 95.5 % of the t-test's efficiency on normal differences and more on heavy-tailed ones).
/// NaN for fewer than 2 differences.
pub fn minimum_detectable_paired(d: &[f64]) -> f64 {
    let n = d.len() as f64;
    if d.len() < 2 {
        return f64::NAN;
    }
    let df = n - 1.0;
    (t_quantile(df, 1.0 - MDE_ALPHA / 2.0) + t_quantile(df, MDE_POWER)) * robust_sd(d) / n.sqrt()
}

/// The two-sample counterpart of [`minimum_detectable_paired`] for runs that share no seeds:
/// `(t_{df}(1 − α/2) + t_{df}(power)) · σ · √(1/n + 1/m)`, `df = n + m − 2`, `σ` the pooled
/// robust spread `√(((n − 1)σₓ² + (m − 1)σᵧ²) / df)`. NaN unless both sides have 2 values.
pub fn minimum_detectable_unpaired(x: &[f64], y: &[f64]) -> f64 {
    if x.len() < 2 || y.len() < 2 {
        return f64::NAN;
    }
    let (n, m) = (x.len() as f64, y.len() as f64);
    let df = n + m - 2.0;
    let pooled = (((n - 1.0) * robust_sd(x).powi(2) + (m - 1.0) * robust_sd(y).powi(2)) / df).sqrt();
    (t_quantile(df, 1.0 - MDE_ALPHA / 2.0) + t_quantile(df, MDE_POWER)) * pooled * (1.0 / n + 1.0 / m).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_detectable_effects_by_hand() {
        // scipy 1.17.1: t.ppf(0.975, 9) = 2.262157162798205, t.ppf(0.8, 9) = 0.8834038596855346;
        // t.ppf(0.975, 18) = 2.1009220402410382, t.ppf(0.8, 18) = 0.8620486679895989.
        // Ten differences 1..10: median 5.5, absolute deviations 0.5 … 4.5 (each twice), their
        // median 2.5, σ = 1.4826 · 2.5.
        let d: Vec<f64> = (1..=10).map(f64::from).collect();
        let want = (2.262157162798205 + 0.8834038596855346) * 1.4826 * 2.5 / 10f64.sqrt();
        assert!((minimum_detectable_paired(&d) - want).abs() < 1e-9, "{}", minimum_detectable_paired(&d));
        // A collapsed run (1000 in place of 10) moves σ not at all: 1.4826 · 2.5 again.
        let mut collapsed = d.clone();
        collapsed[9] = 1000.0;
        assert!((minimum_detectable_paired(&collapsed) - want).abs() < 1e-9);
        // Two sets of ten with the same spread: σ pooled = 1.4826 · 2.5, √(1/10 + 1/10).
        let want = (2.1009220402410382 + 0.8620486679895989) * 1.4826 * 2.5 * 0.2f64.sqrt();
        assert!((minimum_detectable_unpaired(&d, &d) - want).abs() < 1e-9);
        assert!(minimum_detectable_paired(&[1.0]).is_nan());
    }
}
