//! `acc-train bench`: training throughput (environment step + one SAC update) at several
//! network sizes, beside a reference timed in the same run: the update's matrix products alone.

use std::{path::PathBuf, time::Instant};

use burn::tensor::{Device, Tensor, TensorData};

use crate::{
    Result,
    config::{SacConfig, TrainConfig},
    train::{self, Mode},
};

/// One matrix product `[m, k] × [k, n]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gemm {
    /// Rows of the left factor and of the product.
    pub m: usize,
    /// The summed dimension.
    pub k: usize,
    /// Columns of the right factor and of the product.
    pub n: usize,
}

impl Gemm {
    /// Multiply-accumulates of the product, `m·k·n`.
    pub fn macs(&self) -> u64 {
        (self.m * self.k * self.n) as u64
    }
}

/// Every matrix product of one [`crate::sac::Sac::update`]: the forward passes of the actor, the critics and
/// the target critics, and the backward passes that the update needs (weight gradients of the
/// networks it trains, input gradients only where a gradient must flow further down). No
/// update can do less matrix work, so their time alone is the floor of an update's cost:
/// the bench times them as the reference for its steps/s.
pub fn update_gemms(c: &SacConfig) -> Vec<Gemm> {
    let b = c.batch_size;
    let (obs, act) = (acc_core::OBS_DIM, acc_core::ACT_DIM);
    let g = |m, k, n| Gemm { m, k, n };
    let (a1, a2, c1, c2) = (c.actor_hidden1, c.actor_hidden2, c.critic_hidden1, c.critic_hidden2);
    let actor = [g(b, obs, a1), g(b, a1, a2), g(b, a2, act), g(b, a2, act)];
    let critic = [g(b, obs + act, c1), g(b, c1, c2), g(b, c2, 1)];
    // The backward of `y = x W`: `dW = xᵀ dy` is `[in, b] × [b, out]`, `dx = dy Wᵀ` is `[b, out] × [out, in]`.
    let dw = |l: &Gemm| g(l.k, b, l.n);
    let dx = |l: &Gemm| g(b, l.n, l.k);
    let mut v = Vec::new();
    // 1. Target: the actor and both target critics, forward only.
    v.extend(actor.iter().chain(&critic).chain(&critic));
    // 2. Critic loss: both critics forward; back: every weight, every input but the first layer's.
    v.extend(critic.iter().chain(&critic));
    for _ in 0..2 {
        for (i, l) in critic.iter().enumerate() {
            v.push(dw(l));
            v.extend((i > 0).then(|| dx(l)));
        }
    }
    // 3. Actor loss: the actor and both frozen critics forward; back: the critics' inputs only
    //    (down to the action), then the actor's weights and inputs above its first layer.
    v.extend(actor.iter().chain(&critic).chain(&critic));
    v.extend(critic.iter().chain(&critic).map(dx));
    for (i, l) in actor.iter().enumerate() {
        v.push(dw(l));
        v.extend((i > 0).then(|| dx(l)));
    }
    v
}

/// Steps/s of the training loop at each hidden width, single thread, in this process, beside its
/// reference measured in the same run: the time of the update's matrix products alone
/// ([`update_gemms`]) on the same backend, which no update on that backend can beat.
pub fn run(steps: u64, sizes: &[usize], device: &Device) -> Result<()> {
    println!("training throughput (env step + one SAC update, batch 256), burn flex CPU, 1 thread");
    println!("reference, timed in this run: the update's matrix products alone on the same backend (ceiling/s)");
    println!(
        "{:>8} {:>7} {:>9} {:>9} {:>10} {:>9} {:>8} {:>10} {:>8}",
        "hidden", "steps", "steps/s", "ms/step", "GEMM MACs", "GEMM ms", "GMAC/s", "ceiling/s", "reached"
    );
    for &h in sizes {
        let dir = tempdir()?;
        let mut cfg = TrainConfig { steps: 2 * steps + 100, checkpoint_every: u64::MAX / 2, ..TrainConfig::default() };
        cfg.sac = SacConfig::default().with_hidden(h);
        struct Timer {
            warm: u64,
            started: Option<Instant>,
        }
        impl train::Observer for Timer {
            fn on_step(&mut self, step: u64) {
                if step == self.warm {
                    self.started = Some(Instant::now());
                }
            }
        }
        let mut t = Timer { warm: steps + 100, started: None };
        train::train(&dir, &cfg, Mode::Force, device, &mut t)?;
        let secs = t.started.map(|s| s.elapsed().as_secs_f64()).unwrap_or(f64::NAN);
        let _ = std::fs::remove_dir_all(&dir);
        let gemms = update_gemms(&cfg.sac);
        let macs: u64 = gemms.iter().map(Gemm::macs).sum();
        let gemm_secs = time_gemms(&gemms, steps.clamp(1, 200));
        println!(
            "{:>8} {:>7} {:>9.1} {:>9.2} {:>9.1}M {:>9.2} {:>8.1} {:>10.1} {:>7.0}%",
            format!("{h}x{h}"),
            steps,
            steps as f64 / secs,
            1e3 * secs / steps as f64,
            macs as f64 / 1e6,
            1e3 * gemm_secs,
            macs as f64 / gemm_secs / 1e9,
            1.0 / gemm_secs,
            100.0 * gemm_secs / (secs / steps as f64),
        );
    }
    Ok(())
}

/// Seconds per pass over `gemms` on burn's flex backend (no autodiff), averaged over `reps` passes
/// after one warm-up pass.
fn time_gemms(gemms: &[Gemm], reps: u64) -> f64 {
    let device = Device::flex();
    let operand = |rows: usize, cols: usize| {
        let values = (0..rows * cols).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5).collect::<Vec<_>>();
        Tensor::<2>::from_data(TensorData::new(values, [rows, cols]), &device)
    };
    let operands: Vec<_> = gemms.iter().map(|g| (operand(g.m, g.k), operand(g.k, g.n))).collect();
    let pass = || {
        for (a, b) in &operands {
            std::hint::black_box(a.clone().matmul(b.clone()));
        }
    };
    pass();
    let start = Instant::now();
    for _ in 0..reps {
        pass();
    }
    start.elapsed().as_secs_f64() / reps as f64
}

fn tempdir() -> Result<PathBuf> {
    let d = std::env::temp_dir().join(format!("acc-train-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn update_gemms_count_the_papers_update_by_hand() {
        // Per sample at 256×256: a forward pass is 3·256 + 256² + 2·256 MACs (actor) or
        // 4·256 + 256² + 256 (critic); the critic loss's backward adds 256² + 256 over each forward,
        // the actor's backward 2·256² + 7·256.
        let (h, fa, fc) = (256u64, 3 * 256 + 256 * 256 + 2 * 256, 4 * 256 + 256 * 256 + 256);
        let per_sample = (fa + 2 * fc) + (2 * fc + 2 * (fc + h * h + h)) + (fa + 2 * fc + 2 * fc + 2 * h * h + 7 * h);
        let gemms = update_gemms(&SacConfig::default());
        assert_eq!(gemms.len(), 49);
        assert_eq!(gemms.iter().map(Gemm::macs).sum::<u64>(), 256 * per_sample);
        assert_eq!(256 * per_sample, 272_957_440);
    }
}
