//! The sensor-fault campaign as a test: a reduced campaign (fixed seed) on the committed fixture
//! and on committed trained policies, with the safety envelope on as deployed, has no collision,
//! no panic and no non-finite command; and the same check, run on a policy known to collide,
//! fails, so that a zero here is a measurement and not an unreachable branch. The full campaign
//! is `cargo run --release -p firmware-sim --example campaign_tables` (docs/results/faults).

use acc_core::envelope::Envelope;
use acc_host::profiles::LevelProfiles;
use firmware_sim::{
    QPolicy,
    faults::{self, CampaignReport},
};

/// The campaign's seed: the full campaign's (so these episodes are its first ones).
const SEED: u64 = 1;

fn campaign(q: &QPolicy, envelope: Option<Envelope>, episodes: usize) -> CampaignReport {
    faults::campaign(q, &LevelProfiles::generate(0), envelope, episodes, SEED).unwrap()
}

/// What the deployment claims of a campaign: nothing panics, every command is finite, nothing
/// collides, on the faulted episodes and on the clean run.
fn claims_hold(r: &CampaignReport) -> bool {
    r.panics == 0 && r.non_finite_actions == 0 && r.episodes_with_collision == 0 && r.clean.collisions == 0
}

#[test]
fn the_fixture_survives_800_faulted_episodes_because_of_the_envelope() {
    // Episode 782 of seed 1 collides without the envelope (the full campaign's one collision
    // of the fixture, docs/results/faults/CAMPAIGN.md): the same 800 episodes, envelope on and off.
    let q = QPolicy::load(&acc_tests::fixture("golden-16x16.q8.accp")).unwrap();
    let on = campaign(&q, Some(Envelope::DEFAULT), 800);
    assert!(claims_hold(&on), "{on:?}");
    // The faults were there: the guard held, rejected and saturated readings.
    assert!(on.faults > 2_000 && on.held > 0 && on.implausible > 0 && on.saturated > 0, "{on:?}");
    let off = campaign(&q, None, 800);
    assert!(!claims_hold(&off) && off.episodes_with_collision == 1, "{off:?}");
}

#[test]
fn committed_trained_policies_survive_faulted_episodes() {
    let profiles = LevelProfiles::generate(0);
    for (path, episodes) in
        [("docs/results/policy-64x64/policy.accp", 200), ("docs/results/sweep/curriculum-s0/policy.accp", 20)]
    {
        let q = firmware_sim::quantise_file(&acc_tests::repo_file(path), &profiles).unwrap();
        let r = campaign(&q, Some(Envelope::DEFAULT), episodes);
        assert!(claims_hold(&r), "{path}: {r:?}");
    }
}

#[test]
fn the_check_fails_on_a_policy_that_collides_and_the_envelope_keeps_it_from_colliding() {
    // anti-s7 collapsed at the end of training and collides on the clean test sequence without
    // the envelope (docs/results/REPORT.md): the same check must reject it. Behind the envelope it
    // does not collide, clean or faulted (the difficult level's lead breaks the envelope's contract
    // on a few % of its steps, ENVELOPE.md, never by enough here), though the envelope overrides
    // it on more than a quarter of the steps.
    let q = firmware_sim::quantise_file(
        &acc_tests::repo_file("docs/results/sweep/anti-s7/policy.accp"),
        &LevelProfiles::generate(0),
    )
    .unwrap();
    let bare = campaign(&q, None, 5);
    assert!(!claims_hold(&bare) && bare.episodes_with_collision > 0 && bare.clean.collisions > 0, "{bare:?}");
    let guarded = campaign(&q, Some(Envelope::DEFAULT), 5);
    assert!(claims_hold(&guarded), "{guarded:?}");
    assert!(guarded.envelope_steps > 5 * 3_600 / 4, "{guarded:?}");
}
