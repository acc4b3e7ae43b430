//! `acc-eval` end to end: the files of an evaluation agree with each other, figures exist,
//! `compare` gathers runs, bad input exits 2 with a message and leaves nothing behind.

use acc_host::eval_files::EvalMetrics;
use acc_tests::{assert_bad, fixture, recompute, run, text};

const ACC_EVAL: &str = env!("CARGO_BIN_EXE_acc-eval");

#[test]
fn eval_metrics_equal_metrics_recomputed_from_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let model = fixture("golden-16x16.accp");
    let out = dir.path().join("eval");
    let o = run(ACC_EVAL, &["run", "--model", model.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let header = std::fs::read_to_string(out.join("trajectory.csv")).unwrap().lines().next().unwrap().to_string();
    assert_eq!(header, "step,segment,v_lead,v_ego,distance,accel,jerk,reward");
    let written = EvalMetrics::read(&out.join("metrics.json")).unwrap();
    assert_eq!(written, recompute(&out.join("trajectory.csv")));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    for seg in ["easy", "medium", "difficult", "overall"] {
        for key in [
            "avg_reward",
            "mae",
            "rmse",
            "r2",
            "mean_distance",
            "min_distance",
            "max_distance",
            "safe_zone_pct",
            "mean_jerk",
            "mean_abs_jerk",
            "max_abs_jerk",
            "jerk_var",
            "collisions",
            "min_time_gap",
        ] {
            assert!(json[seg].get(key).is_some(), "{seg}.{key} missing");
        }
    }
    for fig in ["distance", "speed", "speed_difference", "jerk", "profiles"] {
        let png = std::fs::metadata(out.join(format!("{fig}.png"))).map(|m| m.len()).unwrap_or(0);
        assert!(png > 10_000, "{fig}.png is {png} bytes");
        let svg = std::fs::read_to_string(out.join(format!("{fig}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("<polyline") && svg.len() > 10_000, "{fig}.svg looks empty");
    }
    let md = std::fs::read_to_string(out.join("metrics.md")).unwrap();
    assert!(md.contains("Table I") && md.contains("Table IV") && md.contains("Safe Zone %"));
}

#[test]
fn controllers_and_compare() {
    let dir = tempfile::tempdir().unwrap();
    for c in ["idm", "cth", "cth-filtered", "cth-predicted", "oracle"] {
        let out = dir.path().join(c);
        let o = run(ACC_EVAL, &["run", "--controller", c, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
    }
    // A policy of a richer layout evaluates through the same command.
    let rich = dir.path().join("rich");
    let o = run(
        ACC_EVAL,
        &["run", "--model", fixture("golden-16x16-lead4-prev.accp").to_str().unwrap(), "--out", rich.to_str().unwrap()],
    );
    assert!(o.status.success() && text(&o).contains("safe zone"), "{}", text(&o));
    let run_dir = dir.path().join("golden");
    std::fs::create_dir_all(&run_dir).unwrap();
    std::fs::copy(fixture("golden-16x16.accp"), run_dir.join("policy.accp")).unwrap();
    let o = run(
        ACC_EVAL,
        &[
            "run",
            "--model",
            run_dir.join("policy.accp").to_str().unwrap(),
            "--out",
            run_dir.join("eval").to_str().unwrap(),
        ],
    );
    assert!(o.status.success());
    let cmp = dir.path().join("cmp");
    let (idm, cth) = (dir.path().join("idm"), dir.path().join("cth"));
    let args = [
        "compare",
        run_dir.to_str().unwrap(),
        idm.to_str().unwrap(),
        cth.to_str().unwrap(),
        "--out",
        cmp.to_str().unwrap(),
    ];
    let o = run(ACC_EVAL, &args);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(cmp.join("comparison.md")).unwrap();
    for needle in ["Table I", "Table II", "Table III", "Table IV", "curriculum", "idm", "cth", "**"] {
        assert!(md.contains(needle), "{needle} missing from comparison:\n{md}");
    }
    for fig in ["combined_distance", "combined_speed", "combined_speed_difference", "combined_jerk"] {
        assert!(std::fs::metadata(cmp.join(format!("{fig}.png"))).unwrap().len() > 20_000, "{fig}.png");
    }
}

#[test]
fn eval_rejects_bad_input_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let s = out.to_str().unwrap();
    let q8 = fixture("golden-16x16.q8.accp");
    let f32m = fixture("golden-16x16.accp");
    assert_bad(&run(ACC_EVAL, &["run", "--model", "/no/such/model.accp", "--out", s]), "/no/such/model.accp");
    assert_bad(&run(ACC_EVAL, &["run", "--model", q8.to_str().unwrap(), "--out", s]), "int8");
    let corrupt = dir.path().join("corrupt.accp");
    let mut b = std::fs::read(&f32m).unwrap();
    b[100] ^= 1;
    std::fs::write(&corrupt, &b).unwrap();
    assert_bad(&run(ACC_EVAL, &["run", "--model", corrupt.to_str().unwrap(), "--out", s]), "CRC");
    // a shape this build does not support
    let w = serde_json::json!({"layers": [
        {"weight": vec![vec![0.1f32; 3]; 5], "bias": vec![0.0f32; 5], "activation": "relu"},
        {"weight": vec![vec![0.1f32; 5]; 5], "bias": vec![0.0f32; 5], "activation": "relu"},
        {"weight": vec![vec![0.1f32; 5]; 1], "bias": vec![0.0f32; 1], "activation": "tanh"}], "action_scale": 2.0});
    let odd = dir.path().join("odd.accp");
    let weights: acc_core::policy::Weights = serde_json::from_value(w).unwrap();
    std::fs::write(&odd, weights.to_model_bytes(&Default::default()).unwrap()).unwrap();
    assert_bad(&run(ACC_EVAL, &["run", "--model", odd.to_str().unwrap(), "--out", s]), "not supported");
    let pdir = dir.path().join("p");
    std::fs::create_dir_all(&pdir).unwrap();
    assert_bad(
        &run(ACC_EVAL, &["run", "--controller", "idm", "--profiles", pdir.to_str().unwrap(), "--out", s]),
        "profile_easy.csv",
    );
    assert_bad(&run(ACC_EVAL, &["run", "--controller", "pid", "--out", s]), "pid");
    // The oracle needs the noise-free speeds, which profiles read from files do not have.
    acc_host::profiles::LevelProfiles::generate(3).write_dir(&pdir).unwrap();
    assert_bad(
        &run(ACC_EVAL, &["run", "--controller", "oracle", "--profiles", pdir.to_str().unwrap(), "--out", s]),
        "the oracle needs generated profiles",
    );
    assert_bad(&run(ACC_EVAL, &["compare", dir.path().join("nope").to_str().unwrap(), "--out", s]), "metrics.json");
    assert!(!out.exists(), "no output directory left behind by failed commands");
}

#[test]
fn unknown_flags_and_unwritable_output_are_clean_errors() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let under_file = file.join("eval");
    assert_bad(&run(ACC_EVAL, &["run", "--controller", "cth", "--out", under_file.to_str().unwrap()]), "a-file");
    assert_bad(&run(ACC_EVAL, &["run", "--controller", "cth", "--out", "x", "--bogus"]), "--bogus");
    assert_bad(
        &run(ACC_EVAL, &["run", "--controller", "cth", "--out", "x", "--profile-seed", "minus-one"]),
        "minus-one",
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn scenarios_report_rows_figures_and_platoons_and_a_rerun_rewrites_it_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scenarios");
    let (f32_model, q8_model) = (fixture("golden-16x16.accp"), fixture("golden-16x16.q8.accp"));
    let args = [
        "scenarios",
        "--model",
        f32_model.to_str().unwrap(),
        "--model",
        q8_model.to_str().unwrap(),
        "--scenario",
        "brake-20-at-2",
        "--scenario",
        "cut-in-close+noise",
        "--platoon",
        "2",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = run(ACC_EVAL, &args);
    assert!(o.status.success(), "{}", text(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scenarios.json")).unwrap()).unwrap();
    let rows = json["rows"].as_array().unwrap();
    // Two scenarios × (three anchors + the two models) × envelope off and on.
    assert_eq!(rows.len(), 2 * 5 * 2);
    for r in rows.iter().filter(|r| r["scenario"] == "cut-in-close+noise") {
        // A vehicle 5 m ahead, 8 m/s slower, at 20 m/s: no controller can avoid it, and none
        // is charged with it; braking at once reaches at best the least impact speed.
        assert!(r["collision_events"].as_u64().unwrap() >= 1, "{r}");
        assert_eq!(r["avoidable"], 0, "{r}");
        assert!(r["max_impact_speed"].as_f64().unwrap() >= r["least_impact_speed"].as_f64().unwrap() - 1e-6, "{r}");
    }
    let controllers: Vec<&str> = rows.iter().map(|r| r["controller"].as_str().unwrap()).collect();
    assert!(controllers.contains(&"golden-16x16 (float)") && controllers.contains(&"golden-16x16 (int8)"));
    assert_eq!(json["platoons"].as_array().unwrap().len(), 3 * 5 * 2);
    assert_eq!(json["platoons"][0]["closest_gaps"].as_array().unwrap().len(), 2);
    // One figure per lead: the noisy cut-in has no clean twin here, so it is drawn itself.
    for png in ["overview.png", "figures/brake-20-at-2.png", "figures/cut-in-close+noise.png"] {
        let len = std::fs::metadata(out.join(png)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 10_000, "{png} is {len} bytes");
    }
    let md = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(
        md.contains("### cut-in-close+noise")
            && md.contains("## Platoons of 2")
            && md.contains("| cth | classical | on |")
    );
    // Each run family (here one model, one run) against tuned CTH per scenario, behind the envelope.
    assert!(
        md.contains("## Against tuned CTH") && md.contains("| brake-20-at-2 | golden-16x16 (float) | 1 | "),
        "{md}"
    );
    let cth_row = md.lines().find(|l| l.starts_with("| brake-20-at-2 | cth | 1 | ")).unwrap();
    assert!(cth_row.ends_with("| – | – | 1.00 | 0.0 |"), "{cth_row}");
    // The same command again: the same bytes in every file.
    let before: Vec<(std::path::PathBuf, Vec<u8>)> =
        files_under(&out).into_iter().map(|p| (p.clone(), std::fs::read(p).unwrap())).collect();
    let o = run(ACC_EVAL, &args);
    assert!(o.status.success(), "{}", text(&o));
    for (p, bytes) in before {
        assert!(std::fs::read(&p).unwrap() == bytes, "{} changed on a rerun", p.display());
    }
}

fn files_under(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() { out.extend(files_under(&p)) } else { out.push(p) }
    }
    out.sort();
    out
}

#[test]
fn a_platoon_reports_each_follower_and_bad_platoon_or_scenario_input_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("platoon");
    let s = out.to_str().unwrap();
    let o =
        run(ACC_EVAL, &["platoon", "--followers", "3", "--controller", "cth", "--head", "brake-10-at-1", "--out", s]);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(out.join("platoon.md")).unwrap();
    assert_eq!(md.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| follower")).count(), 3, "{md}");
    assert!(std::fs::metadata(out.join("platoon.png")).unwrap().len() > 10_000);
    let bad = dir.path().join("bad");
    let b = bad.to_str().unwrap();
    assert_bad(&run(ACC_EVAL, &["platoon", "--followers", "0", "--controller", "cth", "--out", b]), "--followers");
    assert_bad(&run(ACC_EVAL, &["platoon", "--controller", "oracle", "--out", b]), "noise-free");
    assert_bad(
        &run(ACC_EVAL, &["platoon", "--controller", "cth", "--head", "mars", "--out", b]),
        "unknown scenario \"mars\"",
    );
    assert_bad(
        &run(ACC_EVAL, &["scenarios", "--scenario", "udds", "--scenario", "nope", "--out", b]),
        "unknown scenario \"nope\"",
    );
    assert_bad(&run(ACC_EVAL, &["scenarios", "--model", "/no/such.accp", "--out", b]), "/no/such.accp");
    assert!(!bad.exists(), "no output directory left behind by failed commands");
}

#[test]
fn a_scenario_lead_file_reads_back_as_its_scenario_and_unknown_scenarios_are_refused() {
    use acc_core::scene::SceneBuf;
    use acc_host::scenario::Scenario;
    let dir = tempfile::tempdir().unwrap();
    // Without cuts or noise: a profile CSV, which the profile readers take.
    let file = dir.path().join("udds.csv");
    let o = run(ACC_EVAL, &["scenario-lead", "--scenario", "udds", "--out", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let text_in = std::fs::read_to_string(&file).unwrap();
    let mut lead = vec![0.0f32; text_in.lines().count()];
    let n = acc_core::profile::parse_csv(&text_in, &mut lead).unwrap();
    assert_eq!(lead[..n], Scenario::from_name("udds").unwrap().lead[..]);
    // With cuts and reading noise: a scene CSV holding them, bit for bit.
    for name in ["cut-in+noise", "cut-out-stopped", "udds+noise"] {
        let file = dir.path().join(format!("{name}.csv"));
        let o = run(ACC_EVAL, &["scenario-lead", "--scenario", name, "--out", file.to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let read = SceneBuf::parse_csv(&std::fs::read_to_string(&file).unwrap()).unwrap();
        let s = Scenario::from_name(name).unwrap();
        let errors = s.reading_errors();
        assert_eq!(read.scene(), s.scene(&errors), "{name}");
        assert_eq!((read.cuts.is_empty(), read.errors.is_empty()), (s.cuts.is_empty(), s.noise.is_none()), "{name}");
    }
    let bad = dir.path().join("bad.csv");
    let b = bad.to_str().unwrap();
    assert_bad(&run(ACC_EVAL, &["scenario-lead", "--scenario", "mars", "--out", b]), "unknown scenario \"mars\"");
    assert_bad(&run(ACC_EVAL, &["scenario-lead", "--scenario", "udds"]), "--out");
    assert_bad(&run(ACC_EVAL, &["scenario-lead", "--list", "--out", b]), "cannot be used with");
    assert!(!bad.exists(), "no file left behind by a refused scenario");
    let listed = run(ACC_EVAL, &["scenario-lead", "--list"]);
    let names: Vec<String> = acc_host::scenario::suite().into_iter().map(|s| s.name).collect();
    assert!(listed.status.success(), "{}", text(&listed));
    assert_eq!(String::from_utf8_lossy(&listed.stdout).lines().collect::<Vec<_>>(), names, "one name per line");
}

#[test]
fn a_family_lead_file_reads_back_as_the_episode_the_report_runs_and_unknown_families_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fast-sines.csv");
    let o =
        run(ACC_EVAL, &["family-lead", "--family", "fast-sines", "--seed", "1002", "--out", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let text_in = std::fs::read_to_string(&file).unwrap();
    let mut lead = vec![0.0f32; text_in.lines().count()];
    let n = acc_core::profile::parse_csv(&text_in, &mut lead).unwrap();
    assert_eq!(lead[..n], acc_eval::families::lead("fast-sines", 1002, 1_200).unwrap()[..]);
    assert_ne!(
        lead[..n],
        acc_eval::families::lead("fast-sines", 1001, 1_200).unwrap()[..],
        "the seed draws the episode"
    );
    let bad = dir.path().join("bad.csv");
    assert_bad(
        &run(ACC_EVAL, &["family-lead", "--family", "moon", "--out", bad.to_str().unwrap()]),
        "unknown family \"moon\"; the families are fast-sines, highway, long-stops, sines, drive, stop-and-go",
    );
    assert!(!bad.exists(), "no file left behind by an unknown family");
}

#[test]
fn the_envelope_cost_report_names_every_setting_and_a_rerun_rewrites_it_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("envelope");
    let s = out.to_str().unwrap();
    let o = run(ACC_EVAL, &["envelope-cost", "--out", s]);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(out.join("ENVELOPE.md")).unwrap();
    for setting in [
        "| cth | off |",
        "| cth | J = 0 |",
        "| cth | window 0 |",
        "| cth | window 2 |",
        "| cth | window 1 |",
        "| cth | deployed |",
        "| oracle | deployed |",
        "| difficult | 0.5 |",
    ] {
        assert!(md.contains(setting), "{setting} missing from\n{md}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("envelope.json")).unwrap()).unwrap();
    let cost = json["cost"].as_array().unwrap();
    assert_eq!(cost.len(), 4 * 6, "three anchors and the oracle, six settings");
    // The oracle drives on the noise-free lead speed, which no causal controller reads: it is
    // ahead of tuned CTH behind the deployed envelope.
    let deployed = |c: &str| {
        cost.iter().find(|r| r["controller"] == c && r["setting"] == "deployed").unwrap()["avg_reward"]
            .as_f64()
            .unwrap()
    };
    assert!(deployed("oracle") > deployed("cth"), "{} against {}", deployed("oracle"), deployed("cth"));
    let first = std::fs::read(out.join("ENVELOPE.md")).unwrap();
    assert!(run(ACC_EVAL, &["envelope-cost", "--out", s]).status.success());
    assert_eq!(std::fs::read(out.join("ENVELOPE.md")).unwrap(), first);
    let bad = dir.path().join("bad");
    assert_bad(
        &run(ACC_EVAL, &["envelope-cost", "--model", "/no/such.accp", "--out", bad.to_str().unwrap()]),
        "/no/such.accp",
    );
    assert!(!bad.exists(), "no output directory left behind");
}

#[test]
fn the_families_report_runs_every_controller_on_every_family_and_a_rerun_rewrites_it_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("families");
    let s = out.to_str().unwrap();
    let model = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures/golden-16x16-filters-prev.accp");
    let o = run(ACC_EVAL, &["families", "--model", model, "--out", s]);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(out.join("FAMILIES.md")).unwrap();
    for heading in [
        "## fast-sines (held out)",
        "## highway (held out)",
        "## long-stops (held out)",
        "## stop-and-go (a training family)",
    ] {
        assert!(md.contains(heading), "{heading} missing from\n{md}");
    }
    assert!(
        md.contains("behind the deployed envelope") && md.contains("| golden-16x16-filters-prev (float) | 1 |"),
        "{md}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("families.json")).unwrap()).unwrap();
    let rows = json.as_array().unwrap();
    assert_eq!(rows.len(), 5 * 6, "three anchors, the oracle and the model, six families");
    // The oracle knows the noise-free lead speed: on the long standstills it beats tuned CTH.
    let reward = |c: &str| {
        rows.iter().find(|r| r["family"] == "long-stops" && r["controller"] == c).unwrap()["avg_reward"]
            .as_f64()
            .unwrap()
    };
    assert!(reward("oracle") > reward("cth"), "{} vs {}", reward("oracle"), reward("cth"));
    let first = std::fs::read(out.join("FAMILIES.md")).unwrap();
    assert!(run(ACC_EVAL, &["families", "--model", model, "--out", s]).status.success());
    assert_eq!(std::fs::read(out.join("FAMILIES.md")).unwrap(), first);
    let off = dir.path().join("off");
    assert!(run(ACC_EVAL, &["families", "--envelope", "off", "--out", off.to_str().unwrap()]).status.success());
    assert!(std::fs::read_to_string(off.join("FAMILIES.md")).unwrap().contains("without the envelope"));
    let bad = dir.path().join("bad");
    assert_bad(
        &run(ACC_EVAL, &["families", "--model", "/no/such.accp", "--out", bad.to_str().unwrap()]),
        "/no/such.accp",
    );
    assert!(!bad.exists(), "no output directory left behind");
}

#[test]
fn paired_compares_two_run_families_seed_by_seed_and_refuses_a_pair_it_cannot_find() {
    let dir = tempfile::tempdir().unwrap();
    let mut rows = Vec::new();
    for s in 0..5 {
        rows.push(format!(
            r#"{{"family":"highway","controller":"a/mixed-s{s} (float)","avg_reward":{}}}"#,
            -2.0 - f64::from(s)
        ));
        rows.push(format!(
            r#"{{"family":"highway","controller":"b/mixed-s{s} (float)","avg_reward":{}}}"#,
            -1.5 - f64::from(s)
        ));
    }
    let report = dir.path().join("families.json");
    std::fs::write(&report, format!("[{}]", rows.join(","))).unwrap();
    let out = dir.path().join("paired");
    let (r, o) = (report.to_str().unwrap(), out.to_str().unwrap());
    let ok = run(ACC_EVAL, &["paired", "--report", r, "--pair", "a=b", "--out", o]);
    assert!(ok.status.success(), "{}", text(&ok));
    let md = std::fs::read_to_string(out.join("PAIRED.md")).unwrap();
    assert!(
        md.contains("## b against a") && md.contains("| highway | float | 5 | -4.0000 | -3.5000 | +0.5000 |"),
        "{md}"
    );
    assert!(md.contains("| 5 of 5 | 0.0625 |"), "{md}");
    let none = dir.path().join("none");
    let o = run(ACC_EVAL, &["paired", "--report", r, "--pair", "a=c", "--out", none.to_str().unwrap()]);
    assert_bad(&o, "--pair a=c: no run of the two families shares a seed");
    assert!(!none.exists(), "no output directory left behind");
    let o = run(ACC_EVAL, &["paired", "--report", r, "--pair", "a", "--out", none.to_str().unwrap()]);
    assert_bad(&o, "expected BASELINE=VARIANT");
}
