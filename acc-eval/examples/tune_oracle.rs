//! Grid search of the oracle's law (CTH on the noise-free lead speed) on the broad training
//! families (docs/SEMANTICS.md §14) behind the deployed envelope: is the oracle tuned on profile
//! seed 1 (around 10 m/s) still the right teacher at 30 m/s? `cargo run --release -p acc-eval
//! --example tune_oracle` prints the best law on each family and on all three together, beside
//! the default's score. Tuning episodes: seeds 0–9 of each family (no validation or held-out
//! seed), 1,200 steps each.

use acc_core::{
    classical::{Cth, OracleCth},
    envelope::Envelope,
};
use acc_eval::anchors::Anchor;
use acc_host::{families, rollout};

fn main() {
    let episodes: Vec<(usize, Vec<f32>, Vec<f32>)> = families::BROAD
        .iter()
        .enumerate()
        .flat_map(|(i, f)| {
            (0..10).map(move |seed| {
                let (clean, noisy) = families::episode(&f.family, seed, i as u64, 1_200);
                (i, clean, noisy)
            })
        })
        .collect();
    let score = |c: OracleCth, family: Option<usize>| -> f64 {
        let mut sum = 0.0;
        let mut n = 0;
        for (_, clean, noisy) in episodes.iter().filter(|(i, _, _)| family.is_none_or(|f| f == *i)) {
            let mut driver = Anchor::oracle_driver(c, Some(Envelope::DEFAULT), clean);
            let r = rollout::run_with_previous(noisy, [400; 3], |o, a_prev| driver(o, a_prev).0).expect("rollout");
            sum += r.metrics.overall().finish().avg_reward;
            n += 1;
        }
        sum / f64::from(n)
    };
    let laws = || {
        [0.05, 0.1, 0.15, 0.2].into_iter().flat_map(|k_gap| {
            [0.3, 0.6, 1.0].into_iter().flat_map(move |k_speed| {
                [0.1, 0.2, 0.3, 0.5, 1.0].into_iter().flat_map(move |h| {
                    [5.0, 7.5, 10.0, 12.5, 15.0]
                        .into_iter()
                        .map(move |s0| OracleCth { cth: Cth { k_gap, k_speed, standstill_gap: s0, time_headway: h } })
                })
            })
        })
    };
    for family in [None, Some(0), Some(1), Some(2)] {
        let name = family.map_or("all three", |f| families::BROAD[f].name);
        let best = laws().map(|c| (score(c, family), c)).max_by(|a, b| a.0.total_cmp(&b.0)).expect("a grid");
        let default = score(OracleCth::default(), family);
        println!("{name}: best {:.4} {:?}; default {default:.4}", best.0, best.1.cth);
    }
}
