//! Grid search of the classical controllers' parameters on a *tuning* profile seed (not the test
//! seed), maximising the overall average reward of the test sequence, so that the baselines in
//! reports are fair: `cargo run --release -p acc-eval --example tune_controllers [SEED]`.

use acc_core::{
    classical::{Cth, FilteredCth, Idm, OracleCth, PredictedCth},
    dynamics::Observation,
    profile,
};
use acc_eval::anchors::fit_predictor;
use acc_host::{profiles::LevelProfiles, rollout};

fn score(p: &LevelProfiles, f: impl FnMut(Observation) -> f32) -> (f64, f64, u64) {
    let r = rollout::run(&p.test_sequence(), p.lengths(), f).expect("rollout");
    let o = r.metrics.overall().finish();
    (o.avg_reward, o.safe_zone_pct, o.collisions)
}

fn main() {
    let seed: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let p = LevelProfiles::generate(seed);
    let mut best = (f64::NEG_INFINITY, Cth::default());
    for k_gap in [0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4] {
        for k_speed in [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0] {
            for h in [0.8, 1.0, 1.2, 1.5] {
                let c = Cth { k_gap, k_speed, time_headway: h, standstill_gap: 17.5 - 10.0 * h };
                let (r, _, _) = score(&p, |o| c.accel(o));
                if r > best.0 {
                    best = (r, c);
                }
            }
        }
    }
    let (r, s, n) = score(&p, |o| best.1.accel(o));
    println!("CTH best on seed {seed}: {:?} -> reward {r:.4}, safe zone {s:.2}%, collisions {n}", best.1);
    let mut best_idm = (f64::NEG_INFINITY, Idm::default());
    for t in [0.6, 0.8, 1.0, 1.2, 1.5] {
        for s0 in [1.0, 2.0, 3.0, 4.0, 5.0] {
            for b in [1.0, 1.5, 2.0, 3.0] {
                for v0 in [15.0, 20.0, 30.0] {
                    let c = Idm { time_headway: t, min_gap: s0, comfort_decel: b, desired_speed: v0, ..Idm::default() };
                    let (r, _, _) = score(&p, |o| c.accel(o));
                    if r > best_idm.0 {
                        best_idm = (r, c);
                    }
                }
            }
        }
    }
    let (r, s, n) = score(&p, |o| best_idm.1.accel(o));
    println!("IDM best on seed {seed}: {:?} -> reward {r:.4}, safe zone {s:.2}%, collisions {n}", best_idm.1);
    // The same law on a filtered lead speed, and on the noise-free one (the oracle).
    let laws = || {
        [0.05, 0.1, 0.15, 0.2].into_iter().flat_map(|k_gap| {
            [0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0].into_iter().flat_map(move |k_speed| {
                [1.0, 1.2, 1.5].into_iter().map(move |h| Cth {
                    k_gap,
                    k_speed,
                    time_headway: h,
                    standstill_gap: 17.5 - 10.0 * h,
                })
            })
        })
    };
    let filtered = |c: FilteredCth| {
        let mut c = c;
        score(&p, move |o| c.accel(o))
    };
    let mut best_f = (f64::NEG_INFINITY, FilteredCth::default());
    for cth in laws() {
        for beta in [0.1, 0.2, 0.3, 0.5, 0.7] {
            let c = FilteredCth::new(cth, beta);
            let (r, _, _) = filtered(c);
            if r > best_f.0 {
                best_f = (r, c);
            }
        }
    }
    let (r, s, n) = filtered(best_f.1);
    println!("filtered CTH best on seed {seed}: {:?} -> reward {r:.4}, safe zone {s:.2}%, collisions {n}", best_f.1);
    // The law on a predicted lead speed: the predictor fitted on this seed, then the law's gains.
    let predictor = fit_predictor(&p).expect("generated profiles determine the predictor");
    println!("predictor fitted on seed {seed}: {predictor:?}");
    let predicted = |c: PredictedCth| {
        let mut c = c;
        score(&p, move |o| c.accel(o))
    };
    let mut best_p = (f64::NEG_INFINITY, PredictedCth::default());
    for cth in laws() {
        let c = PredictedCth::new(cth, predictor);
        let (r, _, _) = predicted(c);
        if r > best_p.0 {
            best_p = (r, c);
        }
    }
    let (r, s, n) = predicted(best_p.1);
    println!(
        "predicted CTH best on seed {seed}: {:?} -> reward {r:.4}, safe zone {s:.2}%, collisions {n}",
        best_p.1.cth
    );
    let mean: Vec<f32> = profile::noise_free_test_sequence().collect();
    let oracle = |c: OracleCth| {
        let mut k = 0;
        score(&p, |o| {
            k += 1;
            c.accel(o, mean[k - 1])
        })
    };
    let mut best_o = (f64::NEG_INFINITY, OracleCth::default());
    for cth in laws() {
        let c = OracleCth { cth };
        let (r, _, _) = oracle(c);
        if r > best_o.0 {
            best_o = (r, c);
        }
    }
    let (r, s, n) = oracle(best_o.1);
    println!("oracle CTH best on seed {seed}: {:?} -> reward {r:.4}, safe zone {s:.2}%, collisions {n}", best_o.1);
    for (name, d) in [
        ("CTH default", score(&p, |o| Cth::default().accel(o))),
        ("IDM default", score(&p, |o| Idm::default().accel(o))),
        ("filtered CTH default", filtered(FilteredCth::default())),
        ("predicted CTH default", predicted(PredictedCth::default())),
        ("oracle CTH default", oracle(OracleCth::default())),
    ] {
        println!("{name} on seed {seed}: reward {:.4}, safe zone {:.2}%, collisions {}", d.0, d.1, d.2);
    }
}
