//! The envelope's guarantee, held by a test that can fail: behind the deployed envelope, no
//! controller of the committed scenario report (the anchors, the deployed DAgger policies of
//! seed 0 at both sizes and the sweep's seed-0 policy of every schedule, each float and int8)
//! collides where it could have avoided it, on any scenario whose lead stays within the contract
//! (braking at most 2 m/s²; the cycles, stop-and-go, the 2 m/s² stops, the cut-ins and cut-outs,
//! each with and without reading noise) and on the paper's test sequence, nor in a platoon of 8 behind the cycles and behind
//! profile seed 0 (docs/SEMANTICS.md §8 and §13).

use acc_eval::scenarios::{self, Contender};
use acc_host::scenario;

#[test]
fn no_avoidable_collision_behind_the_envelope_within_the_contract() {
    let mut contenders: Vec<Contender> = scenarios::ANCHORS.into_iter().map(Contender::Anchor).collect();
    let mut models = Vec::new();
    for size in ["64x64", "256x256"] {
        let run = format!("docs/results/deploy/dagger-{size}/mixed-s0");
        models.extend([format!("{run}/policy.accp"), format!("{run}/policy.q8.accp")]);
    }
    for schedule in ["curriculum", "anti", "baseline", "mixed", "adaptive"] {
        models.push(format!("docs/results/sweep/{schedule}-s0/policy.accp"));
        models.push(format!("docs/results/scenarios/policies/sweep/{schedule}-s0/policy.q8.accp"));
    }
    for m in &models {
        contenders.push(Contender::load(&acc_tests::repo_file(m)).unwrap());
    }
    // The paper's own lead breaks the per-step bound (its noise, docs/SEMANTICS.md §8) and is held
    // to the same here.
    let within: Vec<_> = scenario::suite()
        .into_iter()
        .filter(|s| s.brakes_within_contract() || s.name.starts_with("paper-seed-0"))
        .collect();
    assert_eq!(within.len(), 28, "the suite's 40 less the 3 and 6 m/s² stops");
    let result = scenarios::evaluate(within, &contenders, 8).unwrap();
    let avoidable: Vec<String> = result
        .rows
        .iter()
        .filter(|r| r.envelope && r.avoidable > 0)
        .map(|r| format!("{} behind {}: {}", r.controller, r.scenario, r.avoidable))
        .collect();
    assert!(avoidable.is_empty(), "{avoidable:#?}");
    let platoons: Vec<String> = result
        .platoons
        .iter()
        .filter(|p| p.envelope && p.avoidable.iter().any(|&n| n > 0))
        .map(|p| format!("{} behind {}: {:?}", p.controller, p.head, p.avoidable))
        .collect();
    assert!(platoons.is_empty(), "{platoons:#?}");
    // The test can fail: without the envelope the same controllers collide where they need not.
    assert!(result.rows.iter().any(|r| !r.envelope && r.avoidable > 0));
}
