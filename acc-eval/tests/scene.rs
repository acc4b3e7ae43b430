//! What a target image built from a scene runs is what the scenario report measures: for every
//! scenario of the suite (cuts and reading noise included), the quantised controller as the
//! report drives it (`acc_host::scenario_run::run`) and acc-core's firmware closed loop through
//! the scenario's scene (what the Cortex-M images and the C library's test program run, and
//! `firmware-sim run --scene` hashes) step through the same records, bit for bit.

use acc_core::{dynamics::StepRecord, envelope::Envelope};
use acc_eval::scenarios::Contender;
use acc_host::{
    qpolicy::QPolicy,
    scenario::{self, Scenario},
    scenario_run,
};

#[test]
fn the_firmware_loop_through_a_scene_is_the_scenario_run() {
    let models = [
        "tests/fixtures/golden-16x16-filters-prev-wide.q8.accp",
        "docs/results/deploy/dagger-64x64/mixed-s0/policy.q8.accp",
    ];
    let suite = scenario::suite();
    assert!(suite.iter().any(|s| !s.cuts.is_empty() && s.noise.is_some()), "the suite has cuts with noise");
    for model in models {
        let contender = Contender::load(&acc_tests::repo_file(model)).unwrap();
        let Contender::Quant { policy, .. } = &contender else { panic!("{model}: a quantised model") };
        for envelope in [None, Some(Envelope::DEFAULT)] {
            for s in &suite {
                let report = scenario_run::run(s, contender.driver(envelope)).unwrap();
                let firmware = firmware_records(policy, s, envelope);
                let differs = report.records.iter().zip(&firmware).position(|(a, b)| a != b);
                assert!(
                    differs.is_none() && report.records.len() == firmware.len(),
                    "{model} on {} (envelope {}): the records differ from step {differs:?} ({} and {} steps)",
                    s.name,
                    envelope.is_some(),
                    report.records.len(),
                    firmware.len()
                );
            }
        }
    }
}

/// The records of acc-core's firmware loop (the portable kernel) through `s`'s scene.
fn firmware_records(policy: &QPolicy, s: &Scenario, envelope: Option<Envelope>) -> Vec<StepRecord> {
    let errors = s.reading_errors();
    let mut records = Vec::new();
    policy.closed_loop(envelope, s.scene(&errors), [s.lead.len(), 0, 0], |_, o| o, |r, _| records.push(*r)).unwrap();
    records
}
