//! The command-line tools end to end: training writes every file, is reproducible, survives
//! SIGKILL; evaluation files agree with each other; bad input exits 2 with a message naming the
//! problem and leaves no half-written output.

use std::{path::Path, process::Command, thread, time::Duration};

use acc_core::{dynamics::StepRecord, metrics::SegmentedMetrics};
use acc_eval::report::SegmentMetrics;
use acc_tests::{bin, run, text};

/// A tiny, fast configuration: a few hundred steps of small networks.
const TINY: &[&str] = &["--actor-hidden", "8,8", "--critic-hidden", "16,16", "--batch-size", "32", "-q"];

fn train(out: &Path, steps: &str, extra: &[&str]) -> std::process::Output {
    let mut args =
        vec!["train", "--seed", "3", "--steps", steps, "--checkpoint-every", "100", "--out", out.to_str().unwrap()];
    args.extend_from_slice(TINY);
    args.extend_from_slice(extra);
    run("acc-train", &args)
}

fn assert_bad(o: &std::process::Output, needle: &str) {
    let t = text(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2 for bad input, got {:?}: {t}", o.status);
    assert!(t.contains(needle), "message should mention `{needle}`: {t}");
    assert!(!t.contains("panicked"), "panic text: {t}");
}

#[test]
fn train_writes_every_file_and_is_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let o = train(&a, "300", &["--schedule", "easy:0.5,difficult:0.5"]);
    assert!(o.status.success(), "{}", text(&o));
    for f in ["policy.accp", "config.toml", "training_log.csv"] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    assert!(!acc_train_checkpoints(&a).is_empty(), "no checkpoint written");
    let log = std::fs::read_to_string(a.join("training_log.csv")).unwrap();
    let mut lines = log.lines();
    assert_eq!(lines.next(), Some("step,episode,level,episode_return,mean_reward,critic_loss,actor_loss,ent_coef"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 3);
    assert!(rows[0].starts_with("100,0,easy,") && rows[2].starts_with("300,2,difficult,"), "{rows:?}");
    let config = std::fs::read_to_string(a.join("config.toml")).unwrap();
    assert!(config.contains("schedule = \"easy:0.5,difficult:0.5\"") && config.contains("batch_size = 32"), "{config}");

    let b = dir.path().join("b");
    assert!(train(&b, "300", &["--schedule", "easy:0.5,difficult:0.5"]).status.success());
    assert_eq!(
        std::fs::read(a.join("policy.accp")).unwrap(),
        std::fs::read(b.join("policy.accp")).unwrap(),
        "same seed, same bytes"
    );

    // JSON export and import round trip the weights exactly
    let json = dir.path().join("w.json");
    let o = run(
        "acc-train",
        &["export", "--run", a.to_str().unwrap(), "--format", "json", "--out", json.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o));
    let back = dir.path().join("back.accp");
    let o = run("acc-train", &["import", "--json", json.to_str().unwrap(), "--out", back.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let w = |p: &Path| acc_core::policy::Weights::from_model_bytes(&std::fs::read(p).unwrap()).unwrap().0;
    assert_eq!(w(&a.join("policy.accp")), w(&back));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["layers"][0]["weight"].as_array().unwrap().len(), 8, "weight is [out][in]");
    assert_eq!(v["layers"][0]["weight"][0].as_array().unwrap().len(), 3);
    assert_eq!(v["layers"][2]["activation"], "tanh");
    assert_eq!(v["action_scale"], 2.0);
}

fn acc_train_checkpoints(run: &Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> =
        std::fs::read_dir(run.join("checkpoints")).into_iter().flatten().flatten().map(|e| e.path()).collect();
    v.sort();
    v
}

#[test]
fn sigkilled_and_resumed_run_ends_with_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let steps = "700";
    let clean = dir.path().join("clean");
    assert!(train(&clean, steps, &["--schedule", "curriculum"]).status.success());

    let killed = dir.path().join("killed");
    let mut args: Vec<String> =
        ["train", "--seed", "3", "--steps", steps, "--checkpoint-every", "100", "--schedule", "curriculum", "--out"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    args.push(killed.to_str().unwrap().into());
    args.extend(TINY.iter().map(|s| s.to_string()));
    // Kill it three times at different points (just after a checkpoint appears, and at once),
    // resuming each time, then let it finish.
    let mut kills = 0;
    for delay_ms in [0u64, 5, 30] {
        let mut child = Command::new(bin("acc-train")).args(&args).spawn().unwrap();
        let before = acc_train_checkpoints(&killed).len();
        for _ in 0..4000 {
            if acc_train_checkpoints(&killed).len() > before || child.try_wait().unwrap().is_some() {
                break;
            }
            thread::sleep(Duration::from_millis(1));
        }
        thread::sleep(Duration::from_millis(delay_ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
        if args.iter().all(|a| a != "--resume") {
            args.push("--resume".into());
        }
    }
    let o = Command::new(bin("acc-train")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(kills >= 1, "the run finished before it could be killed");
    assert_eq!(std::fs::read(clean.join("policy.accp")).unwrap(), std::fs::read(killed.join("policy.accp")).unwrap());
    assert_eq!(
        std::fs::read(clean.join("training_log.csv")).unwrap(),
        std::fs::read(killed.join("training_log.csv")).unwrap()
    );
}

#[test]
fn damaged_last_checkpoint_falls_back_to_the_previous_one() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    assert!(train(&a, "400", &["--schedule", "baseline"]).status.success());
    let cks = acc_train_checkpoints(&a);
    assert_eq!(cks.len(), 2, "the two newest are kept: {cks:?}");
    let policy = std::fs::read(a.join("policy.accp")).unwrap();
    let newest = cks.last().unwrap();
    let mut b = std::fs::read(newest).unwrap();
    let n = b.len() / 2;
    b[n] ^= 0xff;
    std::fs::write(newest, b).unwrap();
    let o = run("acc-train", &["train", "--resume", a.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("falling back"), "{}", text(&o));
    assert_eq!(std::fs::read(a.join("policy.accp")).unwrap(), policy);
}

#[test]
fn acc_train_rejects_bad_input_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let s = out.to_str().unwrap();
    assert_bad(&run("acc-train", &["train", "--schedule", "sideways", "--out", s]), "unknown schedule");
    assert_bad(&run("acc-train", &["train", "--schedule", "easy:0.5,medium:0.3", "--out", s]), "sum to");
    assert_bad(&run("acc-train", &["train", "--profiles", "/nonexistent/pdir", "--out", s]), "/nonexistent/pdir");
    assert_bad(&run("acc-train", &["train", "--steps", "ten", "--out", s]), "ten");
    assert_bad(&run("acc-train", &["train", "--out", s, "--bogus-flag"]), "--bogus-flag");
    assert_bad(&run("acc-train", &["train", "--out", s, "--actor-hidden", "8"]), "two widths");
    assert!(!out.join("policy.accp").exists());
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "keep me").unwrap();
    assert_bad(&run("acc-train", &["train", "--out", s]), "already exists");
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "keep me");
    assert_bad(
        &run("acc-train", &["train", "--resume", dir.path().join("none").to_str().unwrap()]),
        "no usable checkpoint",
    );
    let bad_cfg = dir.path().join("c.toml");
    std::fs::write(&bad_cfg, "seed = \"zero\"\n").unwrap();
    assert_bad(
        &run(
            "acc-train",
            &["train", "--config", bad_cfg.to_str().unwrap(), "--out", dir.path().join("x").to_str().unwrap()],
        ),
        "c.toml",
    );
    let bad_json = dir.path().join("w.json");
    std::fs::write(&bad_json, r#"{"layers": [], "action_scale": 2.0}"#).unwrap();
    let m = dir.path().join("m.accp");
    assert_bad(
        &run("acc-train", &["import", "--json", bad_json.to_str().unwrap(), "--out", m.to_str().unwrap()]),
        "three layers",
    );
    assert!(!m.exists());
}

fn recompute(trajectory: &Path) -> SegmentMetrics {
    let mut r = csv::Reader::from_path(trajectory).unwrap();
    let mut m = SegmentedMetrics::new();
    for row in r.records() {
        let row = row.unwrap();
        let f = |i: usize| row[i].parse::<f32>().unwrap();
        m.push(StepRecord { v_lead: f(2), v: f(3), d: f(4), a: f(5), jerk: f(6), reward: f(7) });
    }
    let [(_, easy), (_, medium), (_, difficult), (_, overall)] = m.finish();
    SegmentMetrics { easy, medium, difficult, overall }
}

#[test]
fn eval_metrics_equal_metrics_recomputed_from_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let model = acc_tests::fixture("golden-16x16.accp");
    let out = dir.path().join("eval");
    let o = run("acc-eval", &["run", "--model", model.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let header = std::fs::read_to_string(out.join("trajectory.csv")).unwrap().lines().next().unwrap().to_string();
    assert_eq!(header, "step,segment,v_lead,v_ego,distance,accel,jerk,reward");
    let written = SegmentMetrics::read(&out.join("metrics.json")).unwrap();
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
    let md = std::fs::read_to_string(out.join("metrics.md")).unwrap();
    assert!(md.contains("Table I") && md.contains("Table IV") && md.contains("Safe Zone %"));

    // the firmware loop writes the same kind of files, and they agree with each other too
    let fw = dir.path().join("fw");
    let o = run(
        "firmware-sim",
        &[
            "run",
            "--model",
            acc_tests::fixture("golden-16x16.q8.accp").to_str().unwrap(),
            "--out",
            fw.to_str().unwrap(),
        ],
    );
    assert!(o.status.success() && text(&o).contains("3b21f1cd81a6f1c5"), "{}", text(&o));
    assert_eq!(SegmentMetrics::read(&fw.join("metrics.json")).unwrap(), recompute(&fw.join("trajectory.csv")));
}

#[test]
fn controllers_and_compare() {
    let dir = tempfile::tempdir().unwrap();
    for c in ["idm", "cth"] {
        let out = dir.path().join(c);
        let o = run("acc-eval", &["run", "--controller", c, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let run_dir = dir.path().join("golden");
    std::fs::create_dir_all(&run_dir).unwrap();
    std::fs::copy(acc_tests::fixture("golden-16x16.accp"), run_dir.join("policy.accp")).unwrap();
    let o = run(
        "acc-eval",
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
    let o = run("acc-eval", &args);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(cmp.join("comparison.md")).unwrap();
    for needle in ["Table I", "Table II", "Table III", "Table IV", "curriculum", "idm", "cth", "**"] {
        assert!(md.contains(needle), "{needle} missing from comparison:\n{md}");
    }
}

#[test]
fn eval_and_firmware_reject_bad_input_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let s = out.to_str().unwrap();
    let q8 = acc_tests::fixture("golden-16x16.q8.accp");
    let f32m = acc_tests::fixture("golden-16x16.accp");
    assert_bad(&run("acc-eval", &["run", "--model", "/no/such/model.accp", "--out", s]), "/no/such/model.accp");
    assert_bad(&run("acc-eval", &["run", "--model", q8.to_str().unwrap(), "--out", s]), "int8");
    let corrupt = dir.path().join("corrupt.accp");
    let mut b = std::fs::read(&f32m).unwrap();
    b[100] ^= 1;
    std::fs::write(&corrupt, &b).unwrap();
    assert_bad(&run("acc-eval", &["run", "--model", corrupt.to_str().unwrap(), "--out", s]), "CRC");
    // a shape this build does not support
    let w = serde_json::json!({"layers": [
        {"weight": vec![vec![0.1f32; 3]; 5], "bias": vec![0.0f32; 5], "activation": "relu"},
        {"weight": vec![vec![0.1f32; 5]; 5], "bias": vec![0.0f32; 5], "activation": "relu"},
        {"weight": vec![vec![0.1f32; 5]; 1], "bias": vec![0.0f32; 1], "activation": "tanh"}], "action_scale": 2.0});
    let json = dir.path().join("w.json");
    std::fs::write(&json, w.to_string()).unwrap();
    let odd = dir.path().join("odd.accp");
    assert!(
        run("acc-train", &["import", "--json", json.to_str().unwrap(), "--out", odd.to_str().unwrap()])
            .status
            .success()
    );
    assert_bad(&run("acc-eval", &["run", "--model", odd.to_str().unwrap(), "--out", s]), "not supported");
    let pdir = dir.path().join("p");
    std::fs::create_dir_all(&pdir).unwrap();
    assert_bad(
        &run("acc-eval", &["run", "--controller", "idm", "--profiles", pdir.to_str().unwrap(), "--out", s]),
        "profile_easy.csv",
    );
    assert_bad(&run("acc-eval", &["run", "--controller", "pid", "--out", s]), "pid");
    assert_bad(&run("acc-eval", &["compare", dir.path().join("nope").to_str().unwrap(), "--out", s]), "metrics.json");
    assert!(!out.exists(), "no output directory left behind by failed commands");

    assert_bad(&run("firmware-sim", &["run", "--model", f32m.to_str().unwrap(), "--out", s]), "expected int8");
    assert_bad(
        &run(
            "firmware-sim",
            &["quantize", "--model", q8.to_str().unwrap(), "--out", dir.path().join("q.accp").to_str().unwrap()],
        ),
        "expected f32",
    );
    assert!(!dir.path().join("q.accp").exists());
    assert_bad(&run("firmware-sim", &["export-c", "--model", corrupt.to_str().unwrap()]), "CRC");
}

#[test]
fn firmware_check_passes_within_tolerance_and_fails_past_it() {
    let f = acc_tests::fixture("golden-16x16.accp");
    let q = acc_tests::fixture("golden-16x16.q8.accp");
    let o = run("firmware-sim", &["check", "--float", f.to_str().unwrap(), "--quant", q.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("largest per-step action difference"));
    let o = run(
        "firmware-sim",
        &["check", "--float", f.to_str().unwrap(), "--quant", q.to_str().unwrap(), "--action-tol", "0.0001"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = run("firmware-sim", &["export-c", "--model", q.to_str().unwrap()]);
    assert!(o.status.success());
    let h = String::from_utf8(o.stdout).unwrap();
    assert!(
        h.contains("ACC_L1_weight[16][3]") && h.contains("#define ACC_HIDDEN1 16") && h.contains("ACC_TANH_Q15[257]")
    );
}
