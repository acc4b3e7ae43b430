//! A decoded quantised policy as Rust source: `pub const H1`, `pub const H2`, `pub const IN` and
//! `pub static POLICY: QActor<H1, H2, IN>`, for a build script to write into `OUT_DIR` and a
//! `no_std` crate to `include!`. As a `static` the weights stay in flash (nothing is decoded
//! into RAM at run time); the decoder has already checked every value.
#![deny(missing_docs)]

use std::fmt::Write as _;

use acc_core::quant::{QActor, QDense, Requant, Weight};

fn list<T: ToString>(items: impl IntoIterator<Item = T>) -> String {
    items.into_iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",")
}

fn requants(r: &[Requant]) -> String {
    let items: Vec<String> =
        r.iter().map(|r| format!("Requant {{ multiplier: {}, shift: {} }}", r.multiplier, r.shift)).collect();
    format!("[{}]", items.join(", "))
}

fn dense<const I: usize, const O: usize, W: Weight + std::fmt::Display>(d: &QDense<I, O, W>) -> String {
    let rows: Vec<String> = d.weight.iter().map(|r| format!("[{}]", list(r))).collect();
    format!(
        "QDense {{ weight: [{}], bias: [{}], multiplier: [{}], shift: [{}] }}",
        rows.join(",\n"),
        list(d.bias),
        list(d.multiplier),
        list(d.shift)
    )
}

/// The source of `H1`, `H2`, `IN`, `W1` (the first layer's weight type) and `POLICY` for `q`
/// (the including module must have `acc_core::quant::{QActor, QDense, QMlp, Requant}` in scope).
pub fn policy_static<const H1: usize, const H2: usize, const IN: usize, W1: Weight + std::fmt::Display>(
    q: &QActor<H1, H2, IN, W1>,
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "/// First hidden width of the baked policy.\npub const H1: usize = {H1};");
    let _ = writeln!(out, "/// Second hidden width of the baked policy.\npub const H2: usize = {H2};");
    let _ = writeln!(
        out,
        "/// Input width of the baked policy (its layout's, `{}`).\npub const IN: usize = {IN};",
        q.observation
    );
    let l = q.observation;
    let _ = writeln!(
        out,
        "/// The first layer's weight type of the baked policy (its file's number format's).\npub type W1 = {};\n\
         /// The baked policy (flash).\npub static POLICY: QActor<H1, H2, IN, W1> = QMlp {{ input: {}, l1: {}, l2: {}, l3: {}, action_scale_mm: {}, \
         observation: acc_core::observation::Layout::expect_valid({}, {}, {}) }};",
        W1::NAME,
        requants(&q.input),
        dense(&q.l1),
        dense(&q.l2),
        dense(&q.l3),
        q.action_scale_mm,
        l.lead_history(),
        l.filters(),
        l.previous_command()
    );
    out
}
