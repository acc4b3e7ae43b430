//! `acc-train` end to end: training writes every file, is reproducible and survives SIGKILL;
//! bad input exits 2 with a message and leaves nothing half-written.

use std::{path::Path, process::Command, thread, time::Duration};

use acc_tests::{assert_bad, run, text};

const ACC_TRAIN: &str = env!("CARGO_BIN_EXE_acc-train");

/// A tiny, fast configuration: a few hundred steps of small networks.
const TINY: &[&str] = &["--actor-hidden", "8,8", "--critic-hidden", "16,16", "--batch-size", "32", "-q"];

fn train(out: &Path, steps: &str, extra: &[&str]) -> std::process::Output {
    let mut args =
        vec!["train", "--seed", "3", "--steps", steps, "--checkpoint-every", "100", "--out", out.to_str().unwrap()];
    args.extend_from_slice(TINY);
    args.extend_from_slice(extra);
    run(ACC_TRAIN, &args)
}

fn checkpoints(run: &Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> =
        std::fs::read_dir(run.join("checkpoints")).into_iter().flatten().flatten().map(|e| e.path()).collect();
    v.sort();
    v
}

#[test]
fn train_writes_every_file_and_is_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let o = train(&a, "300", &["--schedule", "easy:0.5,difficult:0.5"]);
    assert!(o.status.success(), "{}", text(&o));
    for f in ["policy.accp", "config.toml", "training_log.csv", "machine.txt"] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    let machine = std::fs::read_to_string(a.join("machine.txt")).unwrap();
    assert!(machine.starts_with("from step 0: ") && machine.contains("engine fused"), "{machine}");
    assert!(!checkpoints(&a).is_empty(), "no checkpoint written");
    let log = std::fs::read_to_string(a.join("training_log.csv")).unwrap();
    let mut lines = log.lines();
    assert_eq!(lines.next(), Some("step,episode,level,episode_return,mean_reward,critic_loss,actor_loss,ent_coef"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 3);
    assert!(rows[0].starts_with("100,0,easy,") && rows[2].starts_with("300,2,difficult,"), "{rows:?}");
    let config = std::fs::read_to_string(a.join("config.toml")).unwrap();
    assert!(config.contains("schedule = \"easy:0.5,difficult:0.5\"") && config.contains("batch_size = 32"), "{config}");

    let b = dir.path().join("b");
    // A repeated setting takes its last value.
    assert!(train(&b, "300", &["--schedule", "baseline", "--schedule", "easy:0.5,difficult:0.5"]).status.success());
    assert_eq!(
        std::fs::read(a.join("policy.accp")).unwrap(),
        std::fs::read(b.join("policy.accp")).unwrap(),
        "same seed, same bytes"
    );

    // JSON export and import round trip the weights exactly
    let json = dir.path().join("w.json");
    let o =
        run(ACC_TRAIN, &["export", "--run", a.to_str().unwrap(), "--format", "json", "--out", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let back = dir.path().join("back.accp");
    let o = run(ACC_TRAIN, &["import", "--json", json.to_str().unwrap(), "--out", back.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let w = |p: &Path| acc_core::policy::Weights::from_model_bytes(&std::fs::read(p).unwrap()).unwrap().0;
    assert_eq!(w(&a.join("policy.accp")), w(&back));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["layers"][0]["weight"].as_array().unwrap().len(), 8, "weight is [out][in]");
    assert_eq!(v["layers"][0]["weight"][0].as_array().unwrap().len(), 3);
    assert_eq!(v["layers"][2]["activation"], "tanh");
    assert_eq!(v["action_scale"], 2.0);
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
        let mut child = Command::new(ACC_TRAIN).args(&args).spawn().unwrap();
        let before = checkpoints(&killed).len();
        for _ in 0..4000 {
            if checkpoints(&killed).len() > before || child.try_wait().unwrap().is_some() {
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
    let o = Command::new(ACC_TRAIN).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    // Each kill lands at most 30 ms after a checkpoint, with at least 400 steps still to run.
    assert_eq!(kills, 3, "the run finished before it could be killed three times");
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
    let cks = checkpoints(&a);
    assert_eq!(cks.len(), 2, "the two newest are kept: {cks:?}");
    let policy = std::fs::read(a.join("policy.accp")).unwrap();
    let newest = cks.last().unwrap();
    let mut b = std::fs::read(newest).unwrap();
    let n = b.len() / 2;
    b[n] ^= 0xff;
    std::fs::write(newest, b).unwrap();
    let o = run(ACC_TRAIN, &["train", "--resume", a.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("falling back"), "{}", text(&o));
    assert_eq!(std::fs::read(a.join("policy.accp")).unwrap(), policy);
}

#[test]
fn acc_train_rejects_bad_input_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let s = out.to_str().unwrap();
    assert_bad(&run(ACC_TRAIN, &["train", "--schedule", "sideways", "--out", s]), "unknown schedule");
    assert_bad(&run(ACC_TRAIN, &["train", "--schedule", "easy:0.5,medium:0.3", "--out", s]), "sum to");
    assert_bad(&run(ACC_TRAIN, &["train", "--profiles", "/nonexistent/pdir", "--out", s]), "/nonexistent/pdir");
    assert_bad(&run(ACC_TRAIN, &["train", "--steps", "ten", "--out", s]), "ten");
    assert_bad(&run(ACC_TRAIN, &["train", "--out", s, "--bogus-flag"]), "--bogus-flag");
    assert_bad(&run(ACC_TRAIN, &["train", "--out", s, "--actor-hidden", "8"]), "two widths");
    assert_bad(&run(ACC_TRAIN, &["train", "--out", s, "--engine", "tch"]), "engine `tch`");
    assert_bad(
        &run(ACC_TRAIN, &["train", "--out", s, "--observation", "lead9"]),
        "observation `lead9`: bad observation layout",
    );
    assert_bad(&run(ACC_TRAIN, &["train", "--out", s, "--select", "best"]), "select = best needs validate_every > 0");
    assert_bad(
        &run(ACC_TRAIN, &["train", "--out", s, "--preset", "fast"]),
        "preset `fast`: expected one of `paper`, `deploy`",
    );
    assert_bad(
        &run(ACC_TRAIN, &["train", "--out", s, "--dagger-rounds", "3"]),
        "dagger_rounds set, but only learner = dagger reads them",
    );
    assert_bad(
        &run(ACC_TRAIN, &["train", "--out", s, "--observation", "lead4+prev", "--actor-hidden", "32,32"]),
        "an actor 7→32→32→1 cannot be evaluated or deployed",
    );
    // A width no evaluation or firmware build supports is refused before anything trains.
    assert_bad(
        &run(ACC_TRAIN, &["train", "--out", s, "--actor-hidden", "100,100"]),
        "actor 3→100→100→1 cannot be evaluated or deployed (supported: 3…11→256→256→1, 3→128→128→1",
    );
    assert!(!out.exists(), "train wrote {} before refusing the width", out.display());
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "keep me").unwrap();
    assert_bad(&run(ACC_TRAIN, &["train", "--out", s]), "already exists");
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "keep me");
    assert_bad(
        &run(ACC_TRAIN, &["train", "--resume", dir.path().join("none").to_str().unwrap()]),
        "no usable checkpoint",
    );
    let bad_cfg = dir.path().join("c.toml");
    std::fs::write(&bad_cfg, "seed = \"zero\"\n").unwrap();
    assert_bad(
        &run(
            ACC_TRAIN,
            &["train", "--config", bad_cfg.to_str().unwrap(), "--out", dir.path().join("x").to_str().unwrap()],
        ),
        "c.toml",
    );
    let bad_json = dir.path().join("w.json");
    std::fs::write(&bad_json, r#"{"layers": [], "action_scale": 2.0}"#).unwrap();
    let m = dir.path().join("m.accp");
    assert_bad(
        &run(ACC_TRAIN, &["import", "--json", bad_json.to_str().unwrap(), "--out", m.to_str().unwrap()]),
        "three layers",
    );
    assert!(!m.exists());
}

#[test]
fn a_preset_is_the_base_that_a_config_file_and_the_flags_override() {
    let resolve = |args: &[&str]| {
        acc_train::cli::resolve_train_args(&args.iter().map(|a| a.to_string()).collect::<Vec<_>>()).unwrap()
    };
    let deploy = acc_train::preset::Preset::Deploy.config();
    assert_eq!(resolve(&["--preset", "deploy"]), deploy);
    let big = resolve(&["--preset", "deploy", "--actor-hidden", "256,256", "--dagger-jerk-weight", "0"]);
    assert_eq!((big.network.actor_hidden1, big.dagger.jerk_weight, big.learner), (256, 0.0, deploy.learner));
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("c.toml");
    std::fs::write(&file, "seed = 7\ndagger_batch_size = 128\n[sac]\nnormalise_inputs = false\n").unwrap();
    let over = resolve(&["--preset", "deploy", "--config", file.to_str().unwrap(), "--seed", "8"]);
    let kept = (over.seed, over.dagger.batch_size, over.network.normalise_inputs, over.network.actor_hidden1);
    assert_eq!(kept, (8, 128, false, 64));
    assert_eq!(resolve(&["--preset", "paper"]), resolve(&[]));
}

/// The newest completed checkpoint's name (`ckpt-<step>.bin`, the step zero-padded).
fn newest_checkpoint(run: &Path) -> Option<String> {
    checkpoints(run)
        .iter()
        .filter_map(|p| p.file_name()?.to_str().map(String::from))
        .filter(|n| n.starts_with("ckpt-"))
        .max()
}

/// Whether a checkpoint is being written (its temporary file exists).
fn writing_checkpoint(run: &Path) -> bool {
    checkpoints(run).iter().any(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.contains(".tmp-")))
}

#[test]
fn killed_at_random_points_including_checkpoint_writes_ends_with_the_same_bytes() {
    // A large replay buffer makes every checkpoint a multi-megabyte fsynced write. Twelve kills,
    // each at a pseudo-random choice of moment: as soon as a checkpoint's temporary file appears
    // (inside a write; five of the twelve), or 0–20 ms after a new checkpoint is complete (between
    // writes; seven). An attempt of the second kind gets at most two checkpoints further, one of
    // the first at most one (a write completing unseen between two polls), so at most 19 of the
    // run's 20 checkpoints are passed: every kill lands on a running trainer on any machine.
    let dir = tempfile::tempdir().unwrap();
    let big = ["--buffer-size", "200000"];
    let clean = dir.path().join("clean");
    assert!(train(&clean, "2000", &big).status.success());
    let killed = dir.path().join("killed");
    let mut args: Vec<String> =
        ["train", "--seed", "3", "--steps", "2000", "--checkpoint-every", "100", "--out", killed.to_str().unwrap()]
            .iter()
            .map(|s| s.to_string())
            .collect();
    args.extend(TINY.iter().chain(big.iter()).map(|s| s.to_string()));
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let (mut kills, mut inside) = (0, 0);
    for _ in 0..12 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let inside_a_write = state.is_multiple_of(2);
        let after_ms = state / 2 % 21;
        let mut child = Command::new(ACC_TRAIN).args(&args).stderr(std::process::Stdio::null()).spawn().unwrap();
        let before = newest_checkpoint(&killed);
        let start = std::time::Instant::now();
        while child.try_wait().unwrap().is_none() && start.elapsed() < Duration::from_secs(60) {
            if inside_a_write && writing_checkpoint(&killed) {
                break;
            }
            if !inside_a_write && newest_checkpoint(&killed) != before {
                thread::sleep(Duration::from_millis(after_ms));
                break;
            }
            thread::sleep(Duration::from_micros(200));
        }
        if child.try_wait().unwrap().is_none() {
            inside += usize::from(writing_checkpoint(&killed));
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
        if !args.iter().any(|a| a == "--resume") && killed.join("config.toml").exists() {
            args.push("--resume".into());
        }
    }
    assert!(!killed.join("policy.accp").exists(), "the run finished before its twelfth kill");
    let o = Command::new(ACC_TRAIN).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    eprintln!("killed {kills} times, {inside} while a checkpoint was being written");
    assert_eq!(kills, 12);
    assert_eq!(std::fs::read(clean.join("policy.accp")).unwrap(), std::fs::read(killed.join("policy.accp")).unwrap());
    // the temporary files of interrupted writes are removed on resume: none is left behind
    assert!(!writing_checkpoint(&killed), "interrupted writes left behind: {:?}", checkpoints(&killed));
}

#[test]
fn unwritable_output_is_a_clean_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let out = file.join("run");
    assert_bad(&run(ACC_TRAIN, &["train", "--steps", "10", "--out", out.to_str().unwrap()]), "a-file");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a directory");
}

#[test]
fn resume_removes_interrupted_checkpoint_writes() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    assert!(train(&a, "200", &[]).status.success());
    let stale = a.join("checkpoints/.ckpt-000000300.bin.tmp-99999");
    std::fs::write(&stale, b"half a checkpoint").unwrap();
    let o = run(ACC_TRAIN, &["train", "--resume", a.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!stale.exists(), "the interrupted write is still there");
}

#[test]
fn bench_prints_windows_and_the_sustained_rate_beside_its_gemm_reference() {
    let o = run(ACC_TRAIN, &["bench", "--steps", "300", "--window", "100", "--sizes", "8", "--engine", "fused,burn"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("CPU: ") && out.contains("reference/s") && out.contains("the core's FMA peak"), "{out}");
    let windows = out.lines().find(|l| l.contains("windows (last step")).unwrap_or_else(|| panic!("no windows: {out}"));
    assert_eq!(windows.matches("steps/s").count(), 1, "{windows}");
    assert_eq!(windows.split(", ").count(), 3, "{windows}");
    for engine in ["fused", "burn"] {
        let row = out
            .lines()
            .find(|l| l.split_whitespace().take(2).eq(["8x8", engine]) && !l.contains("windows"))
            .unwrap_or_else(|| panic!("no 8x8 {engine} row: {out}"));
        let numbers: Vec<f64> =
            row.split_whitespace().skip(2).map(|f| f.trim_end_matches(['M', '%']).parse().unwrap()).collect();
        assert_eq!(numbers.len(), 9, "{row}");
        assert!(numbers.iter().all(|v| v.is_finite() && *v > 0.0), "{row}");
        // The MACs of one update at 8×8, batch 256, as bench::floor::update_gemms counts them.
        assert_eq!(numbers[3], 0.4, "{row}");
    }
    assert_bad(&run(ACC_TRAIN, &["bench", "--engine", "tch"]), "engine `tch`");
}
