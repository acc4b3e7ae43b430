//! Collision counts per fault kind and channel (`firmware_sim::faults::matrix`): one 15-step
//! fault at 20 start times spread over the test sequence, with the safety envelope on (the
//! deployed default) and off.
//! `cargo run --release -p firmware-sim --example fault_matrix [Q.accp]`.

use acc_core::envelope::Envelope;
use acc_host::profiles::LevelProfiles;
use firmware_sim::{
    QPolicy,
    faults::{self, FaultKind},
};

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "tests/fixtures/golden-16x16.q8.accp".into());
    let q = QPolicy::load(std::path::Path::new(&path)).expect("a quantised model");
    let p = LevelProfiles::generate(0);
    let on = faults::matrix(&q, &p, Some(Envelope::DEFAULT)).expect("the loop runs");
    let off = faults::matrix(&q, &p, None).expect("the loop runs");
    println!("episodes with a collision, out of 20, per fault kind (15 steps) and channel; envelope on | off");
    println!("{:<10} {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8}", "fault", "v", "v_lead", "d", "v", "v_lead", "d");
    for (k, kind) in FaultKind::ALL.iter().enumerate() {
        let cells = |m: &[[usize; 3]; 7]| m[k].iter().map(|c| format!("{c:>8}")).collect::<Vec<_>>().join(" ");
        println!("{:<10} {} | {}", format!("{kind:?}"), cells(&on), cells(&off));
    }
}
