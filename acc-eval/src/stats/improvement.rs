//! The probability of improvement `P(X > Y)` between two sets of runs (rliable's measure), its
//! stratified-bootstrap interval, and the permutation test of `P(X > Y) = 0.5`.

use acc_core::random;

/// The 2.5 % and 97.5 % points of sorted bootstrap statistics (nearest rank).
fn interval(mut stats: Vec<f64>) -> (f64, f64) {
    stats.sort_by(f64::total_cmp);
    let n = stats.len();
    let q = |p: f64| stats[((p * (n - 1) as f64).round() as usize).min(n - 1)];
    (q(0.025), q(0.975))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probability_of_improvement_by_hand() {
        // x = [1, 2, 3] against y = [2, 2]: 1 loses twice, 2 ties twice (2 × ½), 3 wins twice: 3 / 6.
        assert_eq!(probability_of_improvement(&[1.0, 2.0, 3.0], &[2.0, 2.0]), 0.5);
        assert_eq!(probability_of_improvement(&[3.0, 4.0], &[1.0, 2.0]), 1.0);
        assert_eq!(probability_of_improvement(&[1.0, 2.0], &[3.0, 4.0]), 0.0);
        // [1, 5] vs [2, 3, 4]: 1 wins none, 5 wins all three: 3 / 6.
        assert_eq!(probability_of_improvement(&[1.0, 5.0], &[2.0, 3.0, 4.0]), 0.5);
        assert_eq!(probability_of_improvement_ci(&[1.0, 1.0], &[1.0], 500, 3), (0.5, 0.5));
        let (lo, hi) = probability_of_improvement_ci(&[3.0, 4.0, 5.0, 6.0], &[1.0, 2.0, 3.0, 3.5], 2000, 0);
        assert!(lo < 0.9 && hi == 1.0 && lo > 0.3, "({lo}, {hi})");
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
        // scipy 1.17.1: `mannwhitneyu(x, y, method="exact").pvalue` = 0.030303030303030304, the
        // same test (U / (n·m) is P(X > Y)).
        let (x, y) = ([1.5, 2.5, 0.5, 3.0, 2.0], [1.0, 0.0, 0.75, -0.5, 1.25, 0.25]);
        assert!((permutation_p_value(&x, &y, 0) - 0.030303030303030304).abs() < 1e-12);
    }
}
