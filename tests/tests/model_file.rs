//! The model file rejects every truncation and every single-bit flip of real files.

use acc_core::{Error, model, policy::Actor, quant::QActor};

fn check_all_corruptions(bytes: &[u8], mut decode: impl FnMut(&[u8]) -> Result<(), Error>) {
    decode(bytes).expect("the intact file decodes");
    for n in 0..bytes.len() {
        assert!(decode(&bytes[..n]).is_err(), "truncation to {n} bytes accepted");
    }
    let mut b = bytes.to_vec();
    for i in 0..b.len() {
        for bit in 0..8 {
            b[i] ^= 1 << bit;
            let r = decode(&b);
            assert!(r.is_err(), "flip of bit {bit} of byte {i} accepted");
            b[i] ^= 1 << bit;
        }
    }
    let mut longer = bytes.to_vec();
    longer.push(0);
    assert_eq!(decode(&longer), Err(Error::TrailingBytes(1)));
}

#[test]
fn float_fixture_round_trips_exactly_and_rejects_every_corruption() {
    let bytes = std::fs::read(acc_tests::fixture("golden-16x16.accp")).unwrap();
    let mut m = Box::new(Actor::<16, 16>::zeroed(0.0));
    let header = m.decode_into(&bytes).unwrap();
    let meta = header.metadata;
    assert_eq!(m.to_model_bytes(&meta).unwrap(), bytes, "re-encoding gives the same bytes");
    let mut scratch = Box::new(Actor::<16, 16>::zeroed(0.0));
    check_all_corruptions(&bytes, |b| scratch.decode_into(b).map(|_| ()));
}

#[test]
fn quantised_fixture_round_trips_exactly_and_rejects_every_corruption() {
    let bytes = std::fs::read(acc_tests::fixture("golden-16x16-wide.q8.accp")).unwrap();
    let mut q = Box::new(QActor::<16, 16>::zeroed());
    let meta = q.decode_into(&bytes).unwrap().metadata;
    assert_eq!(q.to_model_bytes(&meta).unwrap(), bytes);
    let mut scratch = Box::new(QActor::<16, 16>::zeroed());
    check_all_corruptions(&bytes, |b| scratch.decode_into(b).map(|_| ()));
}

#[test]
fn a_file_of_the_earlier_q8_format_decodes_to_the_same_integers_and_rejects_every_corruption() {
    // Its first layer's `i8` weights, widened, are the same integers: the policy is unchanged
    // (the golden tests run it to its trace hash); written again it takes the current format.
    let bytes = std::fs::read(acc_tests::fixture("golden-16x16.q8.accp")).unwrap();
    assert_eq!(model::read_header(&bytes).unwrap().number_format, model::NumberFormat::Q8);
    let mut q = Box::new(QActor::<16, 16>::zeroed());
    let meta = q.decode_into(&bytes).unwrap().metadata;
    assert!(q.l1.weight.iter().flatten().all(|w| (-127..=127).contains(w)));
    let rewritten = q.to_model_bytes(&meta).unwrap();
    let mut back = Box::new(QActor::<16, 16>::zeroed());
    back.decode_into(&rewritten).unwrap();
    assert_eq!(back, q);
    let mut scratch = Box::new(QActor::<16, 16>::zeroed());
    check_all_corruptions(&bytes, |b| scratch.decode_into(b).map(|_| ()));
}

#[test]
fn typed_errors_for_each_kind_of_damage() {
    let bytes = std::fs::read(acc_tests::fixture("golden-16x16.accp")).unwrap();
    let mut m = Box::new(Actor::<16, 16>::zeroed(0.0));
    let mut b = bytes.clone();
    b[0] = b'X';
    assert_eq!(m.decode_into(&b), Err(Error::BadMagic));
    let mut b = bytes.clone();
    b[4] = 9;
    assert_eq!(m.decode_into(&b), Err(Error::UnsupportedVersion(9)));
    let mut b = bytes.clone();
    let mid = b.len() / 2;
    b[mid] ^= 0x10;
    assert!(matches!(m.decode_into(&b), Err(Error::BadCrc { .. })));
    assert_eq!(m.decode_into(&bytes[..3]), Err(Error::Truncated));
    let mut wrong = Box::new(Actor::<8, 8>::zeroed(0.0));
    let e = wrong.decode_into(&bytes).unwrap_err();
    assert_eq!(
        e,
        Error::ShapeMismatch { found: model::Shape::new(3, 16, 16, 1), expected: model::Shape::new(3, 8, 8, 1) }
    );
    assert!(e.to_string().contains("3→16→16→1") && e.to_string().contains("3→8→8→1"), "{e}");
}

#[test]
fn a_header_claiming_huge_shapes_is_rejected_without_allocating() {
    // Found by the fuzzer: a sealed payload whose header claims a 2^32-wide layer made the owned
    // decoder allocate the bias before reading it.
    let input = std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/regressions/model_f32/oom-bias-size"),
    )
    .unwrap();
    let sealed = model::seal(&input);
    assert!(acc_core::policy::Weights::from_model_bytes(&sealed).is_err());
}
