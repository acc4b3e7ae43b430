//! Bit-exact regression of the quantised policy: a committed float model, its committed
//! quantised twin, and golden values. Any change in a bit fails here.
//!
//! Each float fixture has two quantised twins: `*-wide.q8.accp`, what `firmware-sim quantize`
//! writes (the `Q8Wide` format: `i16` first-layer weights), and `*.q8.accp`, what it writes with
//! `--first-layer int8` (the `Q8` format, `i8` throughout: the earlier quantiser's bytes), which
//! must keep decoding to the same integers: its trace hashes are the ones it has always had.

use acc_core::{model::NumberFormat, quant::QActor};
use acc_host::{policy::HostPolicy, profiles::LevelProfiles};
use firmware_sim::{FirstLayerWeights, Options, QPolicy, run_firmware};

/// FNV-1a over (action i32, v f32, d f32) of all 3600 steps of the seed-0 test sequence, the
/// `Q8` twin.
const GOLDEN_TRACE_HASH: u64 = 0x4d88_975f_709e_8cbd;
/// Its first five actions (mm/s²).
const GOLDEN_FIRST_ACTIONS: [i32; 5] = [1300, -1423, 546, -534, 494];
/// The same of the `Q8Wide` twin.
const WIDE_TRACE_HASH: u64 = 0xc92b_5152_ab50_8b9e;
/// Its first five actions (mm/s²).
const WIDE_FIRST_ACTIONS: [i32; 5] = [1299, -1422, 547, -535, 495];

#[test]
fn quantising_the_float_fixture_gives_the_committed_bytes() {
    let fpath = acc_tests::fixture("golden-16x16.accp");
    let bytes = std::fs::read(&fpath).unwrap();
    let float = HostPolicy::decode(&fpath, &bytes).unwrap();
    let meta = acc_core::model::read_header(&bytes).unwrap().metadata;
    let (q, _) = firmware_sim::quantize_policy(&float, &LevelProfiles::generate(0), &meta).unwrap();
    assert_eq!(q, std::fs::read(acc_tests::fixture("golden-16x16-wide.q8.accp")).unwrap());
    assert_eq!(acc_core::model::read_header(&q).unwrap().number_format, NumberFormat::Q8Wide);
    // With an int8 first layer the quantiser writes the earlier quantiser's file, byte for byte.
    let (q8, _) = firmware_sim::quantize_policy_with(
        &float,
        &LevelProfiles::generate(0),
        &meta,
        Options { first_layer: FirstLayerWeights::Int8, ..Options::default() },
    )
    .unwrap();
    assert_eq!(q8, std::fs::read(acc_tests::fixture("golden-16x16.q8.accp")).unwrap());
}

#[test]
fn trace_hash_and_first_actions_are_golden_in_both_formats() {
    for (file, format, first, hash) in [
        ("golden-16x16-wide.q8.accp", NumberFormat::Q8Wide, WIDE_FIRST_ACTIONS, WIDE_TRACE_HASH),
        ("golden-16x16.q8.accp", NumberFormat::Q8, GOLDEN_FIRST_ACTIONS, GOLDEN_TRACE_HASH),
    ] {
        let path = acc_tests::fixture(file);
        assert_eq!(acc_core::model::read_header(&std::fs::read(&path).unwrap()).unwrap().number_format, format);
        let run = run_firmware(&QPolicy::load(&path).unwrap(), &LevelProfiles::generate(0), None).unwrap();
        assert_eq!(run.actions_mm[..5], first, "{file}");
        assert_eq!(run.summary.hash.0, hash, "{file}: trace hash {:016x}", run.summary.hash.0);
        assert_eq!(run.summary.steps, 3600);
    }
}

#[test]
fn direct_forward_pass_matches_the_loop() {
    let bytes = std::fs::read(acc_tests::fixture("golden-16x16-wide.q8.accp")).unwrap();
    let mut q = Box::new(QActor::<16, 16>::zeroed());
    q.decode_into(&bytes).unwrap();
    // the first observation of the test sequence: [v_L[0], v_L[0], 17.5]
    let v0 = acc_core::profile::generate(acc_core::profile::Level::Easy, 0)[0];
    let f = acc_core::guard::frame_of(&[v0, v0, 17.5]);
    assert_eq!(q.forward(&[f.v, f.v_lead, f.d])[0], WIDE_FIRST_ACTIONS[0]);
}

#[test]
fn the_check_names_the_worst_step_and_counts_the_steps_over() {
    use firmware_sim::check::{self, Tolerances};
    let fpath = acc_tests::fixture("golden-16x16.accp");
    let float = HostPolicy::decode(&fpath, &std::fs::read(&fpath).unwrap()).unwrap();
    let q = QPolicy::load(&acc_tests::fixture("golden-16x16-wide.q8.accp")).unwrap();
    let profiles = LevelProfiles::generate(0);
    // A tolerance of one mm/s² fails, so the report must say where and how often.
    let tol = Tolerances { action: 0.001, ..Tolerances::default() };
    let (report, float_run, _) = check::check(&float, &q, &profiles, None, tol).unwrap();
    let diffs: Vec<f64> = check::action_differences(&float, &q, None, &float_run).collect();
    assert_eq!(diffs.len(), 3600);
    assert_eq!(report.max_action_diff, diffs[report.max_action_step]);
    assert!(diffs.iter().all(|&d| d <= report.max_action_diff));
    assert_eq!(report.max_action_obs, float_run.observations[report.max_action_step]);
    assert_eq!(report.steps_over_action_tol, diffs.iter().filter(|&&d| d > 0.001).count());
    assert!(report.steps_over_action_tol > 0 && !report.passed());
    assert!(
        report.failures.iter().any(|f| f.contains(&format!("at step {}", report.max_action_step))),
        "{:?}",
        report.failures
    );
}

/// The richer-layout fixture (`lead4+prev`: the reading, three older lead speeds and the previous
/// command, 16 × 16; 20,000 steps of `acc-train train --seed 0 --actor-hidden 16,16
/// --critic-hidden 16,16 --observation lead4+prev`, then `firmware-sim quantize`): the trace
/// hashes of its two twins behind the envelope (`Q8Wide`, `Q8`), which the Cortex-M images and
/// the C library must also print (`.ci/run`).
const LEAD4_PREV_TRACE_HASHES: [u64; 2] = [0x7489_4e1c_feab_fffe, 0x1114_62b9_c42b_bbde];

/// Checks a 16 × 16 fixture of a 7-input layout, `golden-16x16-{stem}.accp` and its quantised
/// twins: the file's format version and layout, that quantising it gives the committed
/// `-wide` twin, each twin's trace hash behind the envelope (`[wide, q8]`), and the first command
/// of the wide one: at reset the window holds the first reading, its lead speed in the three
/// inputs after it (older readings or filters alike) and no command. Returns the float file's and
/// the wide twin's bytes.
fn check_seven_input_fixture(
    stem: &str,
    version: u8,
    layout: acc_core::observation::Layout,
    trace_hashes: [u64; 2],
) -> (Vec<u8>, Vec<u8>) {
    use acc_core::{envelope::Envelope, model};
    let fpath = acc_tests::fixture(&format!("golden-16x16-{stem}.accp"));
    let bytes = std::fs::read(&fpath).unwrap();
    let header = model::read_header(&bytes).unwrap();
    assert_eq!((bytes[4], header.observation, header.shape.input), (version, layout, 7));
    let float = HostPolicy::decode(&fpath, &bytes).unwrap();
    let (q8, _) = firmware_sim::quantize_policy(&float, &LevelProfiles::generate(0), &header.metadata).unwrap();
    assert_eq!(q8, std::fs::read(acc_tests::fixture(&format!("golden-16x16-{stem}-wide.q8.accp"))).unwrap());
    let int8 = Options { first_layer: FirstLayerWeights::Int8, ..Options::default() };
    let (old, _) =
        firmware_sim::quantize_policy_with(&float, &LevelProfiles::generate(0), &header.metadata, int8).unwrap();
    assert_eq!(old, std::fs::read(acc_tests::fixture(&format!("golden-16x16-{stem}.q8.accp"))).unwrap());
    for (twin, hash) in [format!("{stem}-wide"), stem.to_string()].iter().zip(trace_hashes) {
        let q = QPolicy::load(&acc_tests::fixture(&format!("golden-16x16-{twin}.q8.accp"))).unwrap();
        let run = run_firmware(&q, &LevelProfiles::generate(0), Some(Envelope::DEFAULT)).unwrap();
        assert_eq!(run.summary.hash.0, hash, "{twin}: trace hash {:016x}", run.summary.hash.0);
    }
    let mut direct = Box::new(QActor::<16, 16, 7>::zeroed());
    direct.decode_into(&q8).unwrap();
    let v0 = acc_core::profile::generate(acc_core::profile::Level::Easy, 0)[0];
    let f = acc_core::guard::frame_of(&[v0, v0, 17.5]);
    let a = direct.forward(&[f.v, f.v_lead, f.d, f.v_lead, f.v_lead, f.v_lead, 0])[0];
    let q = QPolicy::decode(&fpath, &q8).unwrap();
    let bare = run_firmware(&q, &LevelProfiles::generate(0), None).unwrap();
    assert_eq!(bare.actions_mm[0], a.clamp(-2000, 2000));
    (bytes, q8)
}

#[test]
fn the_richer_layout_fixture_is_golden_and_its_first_input_is_the_window_at_reset() {
    let layout = acc_core::observation::Layout::new(4, false, true).unwrap();
    let (_, q8) = check_seven_input_fixture("lead4-prev", 2, layout, LEAD4_PREV_TRACE_HASHES);
    // A reader of the paper's shape refuses it by its shape, not by feeding it three inputs.
    assert!(matches!(QActor::<16, 16>::zeroed().decode_into(&q8), Err(acc_core::Error::ShapeMismatch { .. })));
}

/// The filters fixture (`filters+prev`: the reading, the three lead-speed filters and the previous
/// command, 16 × 16; trained by the dagger learner on the portable engine, whose test in
/// acc-train retrains it bit for bit, then `firmware-sim quantize`): the trace hashes of its two
/// twins behind the envelope (`Q8Wide`, `Q8`), which the Cortex-M images and the C library must
/// also print (`.ci/run`).
const FILTERS_PREV_TRACE_HASHES: [u64; 2] = [0x8e60_ed26_0490_9011, 0xa609_fb53_28b5_0482];

#[test]
fn the_filters_fixture_is_golden_and_its_filters_start_at_the_first_reading() {
    use acc_core::model;
    let layout = acc_core::observation::Layout::new(1, true, true).unwrap();
    let (bytes, _) = check_seven_input_fixture("filters-prev", 3, layout, FILTERS_PREV_TRACE_HASHES);
    // A version-2 reader would refuse the file by its version; this one reads the layout.
    assert!(
        model::read_header(&model::seal_version(2, &bytes[model::PREFIX_LEN..bytes.len() - model::CRC_LEN])).is_err()
    );
}

/// `firmware-sim quantize --rounding feedback` of the filters fixture: the committed bytes (its
/// arithmetic is IEEE-754 `f64` in a fixed order, so every machine writes them), and on the
/// fixture's own float trajectory behind the envelope a smaller action error than rounding to
/// nearest, the largest and the mean square alike.
#[test]
fn error_feedback_rounding_is_golden_and_errs_less_than_rounding_to_nearest() {
    use acc_core::envelope::Envelope;
    use firmware_sim::{Rounding, check::action_differences};
    let fpath = acc_tests::fixture("golden-16x16-filters-prev.accp");
    let bytes = std::fs::read(&fpath).unwrap();
    let meta = acc_core::model::read_header(&bytes).unwrap().metadata;
    let float = HostPolicy::decode(&fpath, &bytes).unwrap();
    let profiles = LevelProfiles::generate(0);
    let options = Options { rounding: Rounding::Feedback, ..Options::default() };
    let (fb, _) = firmware_sim::quantize_policy_with(&float, &profiles, &meta, options).unwrap();
    assert_eq!(fb, std::fs::read(acc_tests::fixture("golden-16x16-filters-prev-feedback.q8.accp")).unwrap());
    let (nearest, _) = firmware_sim::quantize_policy(&float, &profiles, &meta).unwrap();
    let run = float.rollout(&profiles.test_sequence(), profiles.lengths(), Some(Envelope::DEFAULT)).unwrap();
    let errors = |q: &[u8]| -> (f64, f64) {
        let q = QPolicy::decode(&fpath, q).unwrap();
        let d: Vec<f64> = action_differences(&float, &q, Some(Envelope::DEFAULT), &run).collect();
        (d.iter().copied().fold(0.0, f64::max), d.iter().map(|e| e * e).sum::<f64>() / d.len() as f64)
    };
    let ((fb_max, fb_ms), (near_max, near_ms)) = (errors(&fb), errors(&nearest));
    assert!(fb_max < near_max && fb_ms < near_ms, "feedback {fb_max} / {fb_ms}, nearest {near_max} / {near_ms}");
}
