//! `firmware-sim` end to end: the integer loop's files agree with each other and carry the
//! golden trace hash, `check` passes within tolerances and fails past them, bad input exits 2.

use acc_host::eval_files::EvalMetrics;
use acc_tests::{assert_bad, fixture, recompute, run, text};

const FIRMWARE_SIM: &str = env!("CARGO_BIN_EXE_firmware-sim");

#[test]
fn firmware_run_files_agree_and_carry_the_golden_hash() {
    let dir = tempfile::tempdir().unwrap();
    let fw = dir.path().join("fw");
    let o = run(
        FIRMWARE_SIM,
        &["run", "--model", fixture("golden-16x16.q8.accp").to_str().unwrap(), "--out", fw.to_str().unwrap()],
    );
    // Behind the envelope (the default): its golden hash; without it, the fixture's own (golden.rs).
    assert!(o.status.success() && text(&o).contains("fde1b287ee4874fb"), "{}", text(&o));
    assert_eq!(EvalMetrics::read(&fw.join("metrics.json")).unwrap(), recompute(&fw.join("trajectory.csv")));
    let bare = dir.path().join("bare");
    let q8 = fixture("golden-16x16.q8.accp");
    let o = run(
        FIRMWARE_SIM,
        &["run", "--model", q8.to_str().unwrap(), "--envelope", "off", "--out", bare.to_str().unwrap()],
    );
    assert!(o.status.success() && text(&o).contains("4d88975f709e8cbd"), "{}", text(&o));
}

#[test]
fn firmware_run_through_a_scene_prints_the_hash_of_the_scenario_loop() {
    use acc_core::{envelope::Envelope, scene};
    use acc_host::{qpolicy::QPolicy, scenario::Scenario};
    let dir = tempfile::tempdir().unwrap();
    let s = Scenario::from_name("cut-out-stopped+noise").unwrap();
    let errors = s.reading_errors();
    let mut csv = String::new();
    scene::write_csv(&mut csv, &s.scene(&errors)).unwrap();
    let file = dir.path().join("scene.csv");
    std::fs::write(&file, &csv).unwrap();
    let q8 = fixture("golden-16x16-wide.q8.accp");
    let expected = QPolicy::load(&q8)
        .unwrap()
        .closed_loop(Some(Envelope::DEFAULT), s.scene(&errors), [s.lead.len(), 0, 0], |_, o| o, |_, _| {})
        .unwrap()
        .hash;
    let out = dir.path().join("fw");
    let (q, f, o) = (q8.to_str().unwrap(), file.to_str().unwrap(), out.to_str().unwrap());
    let run_out = run(FIRMWARE_SIM, &["run", "--model", q, "--scene", f, "--out", o]);
    assert!(run_out.status.success(), "{}", text(&run_out));
    assert!(text(&run_out).contains(&format!("trace hash (FNV-1a 64): {:016x}", expected.0)), "{}", text(&run_out));
    let md = std::fs::read_to_string(out.join("metrics.md")).unwrap();
    assert!(md.contains(&format!("easy profile (steps 0–{})", s.lead.len() - 1)), "{md}");
    // A malformed scene names its file and line; a scene with profiles is refused; nothing is written.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "speed,cut,lead_speed_error,gap_error\n20,,0.1,0.2\n20,-4,0.1,0.2\n").unwrap();
    let none = dir.path().join("none");
    let n = none.to_str().unwrap();
    assert_bad(
        &run(FIRMWARE_SIM, &["run", "--model", q, "--scene", bad.to_str().unwrap(), "--out", n]),
        "bad.csv: line 3: a cut is",
    );
    assert_bad(
        &run(FIRMWARE_SIM, &["run", "--model", q, "--scene", f, "--profile-seed", "3", "--out", n]),
        "cannot be used with",
    );
    assert!(!none.exists(), "no output directory left behind");
}

#[test]
fn firmware_rejects_bad_input_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("out");
    let s = s.to_str().unwrap();
    let q8 = fixture("golden-16x16.q8.accp");
    let f32m = fixture("golden-16x16.accp");
    let corrupt = dir.path().join("corrupt.accp");
    let mut b = std::fs::read(&q8).unwrap();
    b[100] ^= 1;
    std::fs::write(&corrupt, &b).unwrap();
    assert_bad(&run(FIRMWARE_SIM, &["run", "--model", f32m.to_str().unwrap(), "--out", s]), "expected int8");
    assert_bad(
        &run(
            FIRMWARE_SIM,
            &["quantize", "--model", q8.to_str().unwrap(), "--out", dir.path().join("q.accp").to_str().unwrap()],
        ),
        "expected f32",
    );
    assert!(!dir.path().join("q.accp").exists());
    assert_bad(&run(FIRMWARE_SIM, &["export-c", "--model", corrupt.to_str().unwrap()]), "CRC");
}

#[test]
fn firmware_check_passes_within_tolerance_and_fails_past_it() {
    let f = fixture("golden-16x16.accp");
    let q = fixture("golden-16x16.q8.accp");
    let o = run(FIRMWARE_SIM, &["check", "--float", f.to_str().unwrap(), "--quant", q.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("largest per-step action difference"));
    let o = run(
        FIRMWARE_SIM,
        &["check", "--float", f.to_str().unwrap(), "--quant", q.to_str().unwrap(), "--action-tol", "0.0001"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = run(FIRMWARE_SIM, &["export-c", "--model", q.to_str().unwrap()]);
    assert!(o.status.success());
    let h = String::from_utf8(o.stdout).unwrap();
    assert!(
        h.contains("ACC_L1_weight[16][3]") && h.contains("#define ACC_HIDDEN1 16") && h.contains("ACC_TANH_Q15[257]")
    );
}

#[test]
fn unknown_flags_and_unwritable_output_are_clean_errors() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let q8 = fixture("golden-16x16.q8.accp");
    let f32m = fixture("golden-16x16.accp");
    let under_file = file.join("out");
    assert_bad(
        &run(FIRMWARE_SIM, &["run", "--model", q8.to_str().unwrap(), "--out", under_file.to_str().unwrap()]),
        "a-file",
    );
    assert_bad(
        &run(FIRMWARE_SIM, &["quantize", "--model", f32m.to_str().unwrap(), "--out", under_file.to_str().unwrap()]),
        "a-file",
    );
    assert_bad(
        &run(FIRMWARE_SIM, &["check", "--float", f32m.to_str().unwrap(), "--quant", q8.to_str().unwrap(), "--bogus"]),
        "--bogus",
    );
    assert_bad(
        &run(
            FIRMWARE_SIM,
            &["check", "--float", f32m.to_str().unwrap(), "--quant", q8.to_str().unwrap(), "--mae-tol", "lots"],
        ),
        "lots",
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    // `firmware-sim export-c … | head -0`: the pipe's reader is gone before the program starts.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = std::process::Command::new(FIRMWARE_SIM)
        .args(["export-c", "--model", fixture("golden-16x16.q8.accp").to_str().unwrap()])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(i32::from(acc_host::cli::EXIT_STDOUT_CLOSED)), "{}", text(&o));
    assert!(o.stderr.is_empty(), "no panic message: {}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn quantize_with_error_feedback_writes_the_golden_bytes_and_refuses_an_unknown_rounding() {
    let dir = tempfile::tempdir().unwrap();
    let (model, out) = (fixture("golden-16x16-filters-prev.accp"), dir.path().join("q.accp"));
    let (m, o) = (model.to_str().unwrap(), out.to_str().unwrap());
    let ok = run(FIRMWARE_SIM, &["quantize", "--model", m, "--out", o, "--rounding", "feedback"]);
    assert!(ok.status.success(), "{}", text(&ok));
    assert_eq!(
        std::fs::read(&out).unwrap(),
        std::fs::read(fixture("golden-16x16-filters-prev-feedback.q8.accp")).unwrap()
    );
    let other = dir.path().join("other.accp");
    let bad =
        run(FIRMWARE_SIM, &["quantize", "--model", m, "--out", other.to_str().unwrap(), "--rounding", "stochastic"]);
    assert_bad(&bad, "stochastic");
    assert!(!other.exists());
}
