//! Collision rate per fault kind and channel: one 15-step fault at 20 start times spread over
//! the test sequence, with the safety envelope on (the deployed default) and off.
//! `cargo run --release -p firmware-sim --example fault_matrix [Q.accp]`.

use acc_core::envelope::Envelope;
use acc_host::profiles::LevelProfiles;
use firmware_sim::{
    QPolicy,
    faults::{Fault, FaultKind, apply},
};

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "tests/fixtures/golden-16x16.q8.accp".into());
    let q = QPolicy::load(std::path::Path::new(&path)).expect("a quantised model");
    let p = LevelProfiles::generate(0);
    let lead = p.test_sequence();
    println!("episodes with a collision, out of 20, per fault kind (15 steps) and channel; envelope on | off");
    println!("{:<10} {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8}", "fault", "v", "v_lead", "d", "v", "v_lead", "d");
    for kind in FaultKind::ALL {
        let mut row = Vec::new();
        for envelope in [Some(Envelope::DEFAULT), None] {
            let cells: Vec<String> = (0..3)
                .map(|channel| {
                    let hit = (100..3500)
                        .step_by(170)
                        .filter(|&start| {
                            let faults = [Fault { channel, kind, start, duration: 15 }];
                            let mut stuck = [None];
                            let s = q
                                .closed_loop(
                                    envelope,
                                    &lead,
                                    p.lengths(),
                                    |k, o| apply(&faults, &mut stuck, k, o),
                                    |_, _| {},
                                )
                                .expect("loop");
                            s.metrics.overall().finish().collisions > 0
                        })
                        .count();
                    format!("{hit:>8}")
                })
                .collect();
            row.push(cells.join(" "));
        }
        println!("{:<10} {}", format!("{kind:?}"), row.join(" | "));
    }
}
