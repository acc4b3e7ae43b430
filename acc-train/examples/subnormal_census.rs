//! Where the subnormal floats of a training run are: per optimiser step, the share of subnormal
//! elements in the gradients, Adam's two moments (before the flush) and the parameters, over
//! windows of a run with flushing off (burn's Adam) and on.
//!
//! `cargo run --release -p acc-train --example subnormal_census -- [WIDTH] [STEPS]`
//! (default 256, 20000; windows end at 500, 2,000, 5,000, 10,000, 20,000 ... steps).

use std::sync::Arc;

use acc_train::{
    adam::{Census, FlushingAdam},
    config::{SacConfig, TrainConfig},
    train::{self, Mode, Observer},
};
use burn::tensor::Device;

struct Report {
    census: Arc<Census>,
    marks: Vec<u64>,
    last: u64,
}

impl Observer for Report {
    fn on_step(&mut self, step: u64) {
        if self.marks.contains(&step) {
            let [steps, elements, grad, m1, m2, param] = self.census.take();
            let pct = |x: u64| 100.0 * x as f64 / elements.max(1) as f64;
            println!(
                "steps {:>6}..{:<6} {:>7} tensor steps: subnormal grad {:>7.3} %  moment_1 {:>7.3} %  moment_2 {:>7.3} %  param {:>7.3} %",
                self.last,
                step,
                steps,
                pct(grad),
                pct(m1),
                pct(m2),
                pct(param)
            );
            self.last = step;
        }
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let width: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(256);
    let steps: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let marks: Vec<u64> =
        [500, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000].into_iter().filter(|&m| m <= steps).collect();
    let device = Device::flex().autodiff();
    for flush in [false, true] {
        println!("{width}x{width}, {steps} steps, flushing {}", if flush { "on" } else { "off" });
        let census = Arc::new(Census::default());
        let adam = FlushingAdam { flush, census: Some(census.clone()), ..FlushingAdam::new(1e-8) };
        let cfg = TrainConfig {
            steps,
            checkpoint_every: u64::MAX / 2,
            sac: SacConfig::default().with_hidden(width),
            ..TrainConfig::default()
        };
        let dir = std::env::temp_dir().join(format!("acc-census-{}-{flush}", std::process::id()));
        let mut report = Report { census, marks: marks.clone(), last: 0 };
        let out = train::train_with(&dir, &cfg, Mode::Force, &device, &mut report, &adam).expect("training");
        println!("policy.accp: {} bytes, FNV-1a {:016x}", out.policy.len(), fnv(&out.policy));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}
