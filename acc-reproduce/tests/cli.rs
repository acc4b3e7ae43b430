//! `acc-reproduce` end to end on tiny runs: a shard trains its slice, the gathering call keeps
//! what exists and writes every file of the report; bad training arguments are refused before
//! anything trains.

use acc_tests::{assert_bad, run, text};

const ACC_REPRODUCE: &str = env!("CARGO_BIN_EXE_acc-reproduce");

/// Small networks, so that a run of a few hundred steps takes a second.
const TINY: &[&str] = &["--actor-hidden", "8,8", "--critic-hidden", "16,16", "--batch-size", "32"];

#[test]
fn reproduce_end_to_end_on_tiny_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let mut args = vec![
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "200",
        "--schedules",
        "curriculum,anti",
        "--seeds",
        "0..2",
        "--",
    ];
    args.extend_from_slice(TINY);
    // a shard trains only its slice and writes no report
    let o = run(ACC_REPRODUCE, &[&args[..4], &["--shard", "0/2"], &args[4..]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.join("curriculum-s0/policy.accp").exists() && !out.join("curriculum-s1/policy.accp").exists());
    assert!(!out.join("REPORT.md").exists());
    // the unsharded call trains the rest, keeps what exists, and reports
    let o = run(ACC_REPRODUCE, &args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("already trained, kept"), "{}", text(&o));
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    for needle in [
        "Table I",
        "Table IV",
        "Beside the paper",
        "Float vs fixed",
        "Reading",
        "IQM",
        "Probability of improvement",
        "What the runs say",
        "Planned contrasts on the overall average reward, training profiles (paired by seed, 2 seeds; Holm over the 1 \
         contrast): curriculum vs anti: better on ",
        "Aggregates over seeds, held-out profiles",
        "Avg. Reward · median",
        "Held-out profiles",
        "gap",
        "cth",
        "idm",
        "combined_distance.png",
    ] {
        assert!(report.contains(needle), "{needle} missing from REPORT.md");
    }
    // 200 steps leave every policy colliding: none is deployed, and the report says why.
    assert!(report.contains("not quantised: the float policy collides:"), "{report}");
    assert!(!out.join("anti-s0/policy.q8.accp").exists() && !out.join("anti-s0/firmware").exists());
    for needle in [
        "## Anchors",
        "oracle: CTH on the noise-free lead speed",
        "CTH on a filtered lead speed",
        "CTH on a predicted lead speed",
        "## Against the deployment targets",
        "Of 4: 0 beat CTH",
    ] {
        assert!(report.contains(needle), "{needle} missing from REPORT.md");
    }
    // Forced, they are quantised and checked.
    let forced = [&args[..4], &["--deploy-colliding"], &args[4..]].concat();
    let o = run(ACC_REPRODUCE, &forced);
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "curriculum-s1/eval/metrics.json",
        "anti-s0/policy.q8.accp",
        "anti-s0/firmware/metrics.json",
        "anti-s0/eval-heldout/seed-1001/metrics.json",
        "curriculum-s1/eval-heldout/seed-1005/metrics.json",
        "anti-s0/eval/distance.png",
        "anti-s0/eval/training_reward.png",
        "combined_distance.png",
        "performance_profile.png",
        "performance_profile.svg",
        "seeds_strip.svg",
        "profiles/profile_easy.csv",
        "controllers/cth/eval/metrics.json",
        "controllers/oracle/eval-heldout/seed-1003/metrics.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
}

/// A run on its own profile seed (`--profile-seed run`) is quantised on that seed's profiles, as
/// `firmware-sim quantize` quantises its model file by default: the deployed bytes are the ones a
/// user gets from the file alone (the test sequence it is checked on is profile seed 0's).
#[test]
fn reproduce_deploys_the_bytes_firmware_sim_quantize_writes() {
    use acc_host::{policy::HostPolicy, profiles::LevelProfiles};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("own");
    let mut args = vec![
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "200",
        "--schedules",
        "baseline",
        "--seeds",
        "3..4",
        "--profile-seed",
        "run",
        "--deploy-colliding",
        "--",
    ];
    args.extend_from_slice(TINY);
    let o = run(ACC_REPRODUCE, &args);
    assert!(o.status.success(), "{}", text(&o));
    let run_dir = out.join("baseline-s3");
    let path = run_dir.join("policy.accp");
    let bytes = std::fs::read(&path).unwrap();
    let (float, header) = HostPolicy::decode_with_header(&path, &bytes).unwrap();
    assert_eq!(header.metadata.profile_seed, 3);
    let own = LevelProfiles::generate(3);
    let (expected, _) = firmware_sim::quantize_policy(&float, &own, &header.metadata).unwrap();
    assert_eq!(std::fs::read(run_dir.join("policy.q8.accp")).unwrap(), expected);
    // and the shared test profiles would have calibrated it otherwise
    let (shared, _) = firmware_sim::quantize_policy(&float, &LevelProfiles::generate(0), &header.metadata).unwrap();
    assert_ne!(shared, expected, "the test cannot tell the two calibrations apart");
}

#[test]
fn reproduce_rejects_bad_training_arguments_before_training() {
    let dir = tempfile::tempdir().unwrap();
    // reproduce reads its training arguments before it trains anything.
    let rep = dir.path().join("rep");
    let reproduce = |extra: &[&str]| {
        let mut args = vec!["--out", rep.to_str().unwrap(), "--steps", "150", "--"];
        args.extend_from_slice(extra);
        run(ACC_REPRODUCE, &args)
    };
    assert_bad(
        &reproduce(&["--actor-hidden", "100,100"]),
        "actor 3→100→100→1 cannot be evaluated or deployed (supported: 3…11→256→256→1",
    );
    assert_bad(&reproduce(&["--tau", "7"]), "tau");
    assert_bad(&reproduce(&["--actor-hiden", "64,64"]), "--actor-hiden");
    assert!(!rep.exists(), "reproduce wrote {} before rejecting its arguments", rep.display());
    assert!(text(&run(ACC_REPRODUCE, &["--help"])).contains("--seeds"));
}
