//! Holm's correction of a family of p-values.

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
}
