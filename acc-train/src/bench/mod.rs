//! `acc-train bench`: training throughput (environment step + one SAC update) over a whole
//! run at several network sizes, in windows (the loop's speed changes as training goes on), and
//! beside it a reference timed in the same run: the update's matrix products alone on
//! preallocated buffers with the `gemm` crate's kernels. The sustained figure is the median of
//! the late windows.

use std::{path::PathBuf, time::Instant};

use acc_host::machine::cpu_model;

pub mod floor;

use self::floor::{FMA_CHAINS, Gemm, fma_peak, kernel_rate, time_gemms, update_gemms};
use crate::{
    Result,
    config::{Engine, NetworkConfig, TrainConfig},
    progress::Observer,
    run::Mode,
    train,
};

/// What `acc-train bench` measures.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    /// Environment steps of each run (one per width), from a fresh agent.
    pub steps: u64,
    /// Steps per timing window.
    pub window: u64,
    /// Hidden widths (actor and critics alike).
    pub sizes: Vec<usize>,
    /// The engines to time, each at every width.
    pub engines: Vec<Engine>,
}

/// One width's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRow {
    /// The engine.
    pub engine: Engine,
    /// The hidden width.
    pub width: usize,
    /// Steps/s of each window, in order (`(last step of the window, steps/s)`).
    pub windows: Vec<(u64, f64)>,
    /// The median steps/s of the windows in the second half of the run (all windows when there
    /// are fewer than two).
    pub sustained: f64,
    /// Multiply-accumulates of the update's matrix products.
    pub macs: u64,
    /// Seconds the update's matrix products take alone, on preallocated buffers.
    pub reference_secs: f64,
}

/// Times `cfg.steps` steps at each width in windows of `cfg.window` steps, and the reference.
pub fn measure(cfg: &BenchConfig) -> Result<Vec<BenchRow>> {
    let mut rows = Vec::new();
    for (&h, &engine) in cfg.sizes.iter().flat_map(|h| cfg.engines.iter().map(move |e| (h, e))) {
        let dir = tempdir()?;
        let run = TrainConfig {
            steps: cfg.steps,
            checkpoint_every: u64::MAX / 2,
            engine,
            network: NetworkConfig::default().with_hidden(h),
            ..TrainConfig::default()
        };
        struct Windows {
            window: u64,
            last: Instant,
            rates: Vec<(u64, f64)>,
        }
        impl Observer for Windows {
            fn on_step(&mut self, step: u64) {
                if step.is_multiple_of(self.window) {
                    let now = Instant::now();
                    self.rates.push((step, self.window as f64 / (now - self.last).as_secs_f64()));
                    self.last = now;
                }
            }
        }
        let mut w = Windows { window: cfg.window.max(1), last: Instant::now(), rates: Vec::new() };
        train::train(&dir, &run, Mode::Force, &mut w)?;
        let _ = std::fs::remove_dir_all(&dir);
        let late: Vec<f64> = w.rates.iter().skip(w.rates.len() / 2).map(|r| r.1).collect();
        let gemms = update_gemms(&run.network, &run.sac);
        rows.push(BenchRow {
            engine,
            width: h,
            sustained: median(&late),
            windows: w.rates,
            macs: gemms.iter().map(Gemm::macs).sum(),
            reference_secs: time_gemms(&gemms, 50),
        });
    }
    Ok(rows)
}

/// Runs [`measure`] and prints every window, then a summary row per width: the sustained
/// steps/s beside the reference's updates/s, with the CPU model.
pub fn run(cfg: &BenchConfig) -> Result<()> {
    println!("CPU: {} ({})", cpu_model(), acc_host::machine::caches());
    println!(
        "training throughput (env step + one SAC update, batch 256), 1 thread, {} steps per width and engine in windows of {}",
        cfg.steps, cfg.window
    );
    let rows = measure(cfg)?;
    for r in &rows {
        let cells: Vec<String> = r.windows.iter().map(|(s, v)| format!("{s}: {v:.0}")).collect();
        println!(
            "{:>8} {:>6} windows (last step: steps/s): {}",
            format!("{0}x{0}", r.width),
            r.engine,
            cells.join(", ")
        );
    }
    println!(
        "reference, timed in this run: the update's matrix products alone on preallocated buffers (faer -> gemm crate)"
    );
    let peak = fma_peak();
    for &w in &cfg.sizes {
        let rate = kernel_rate(w, 200);
        println!(
            "one {w}x{w}x{w} product on hot buffers: {:.1} GMAC/s ({:.0} % of the core's FMA peak)",
            rate / 1e9,
            100.0 * rate / peak
        );
    }
    println!(
        "the core's FMA peak ({FMA_CHAINS} chains of fused multiply-adds on registers): {:.1} GMAC/s; \
         peak/s below: updates/s if every product ran at it",
        peak / 1e9
    );
    let head = [
        ("hidden", 8),
        ("engine", 6),
        ("steps", 7),
        ("sustained", 10),
        ("first", 10),
        ("GEMM MACs", 10),
        ("GEMM ms", 9),
        ("GMAC/s", 8),
        ("reference/s", 12),
        ("of ref.", 9),
        ("peak/s", 9),
    ];
    println!("{}", head.map(|(h, w)| format!("{h:>w$}")).join(" "));
    for r in &rows {
        println!(
            "{:>8} {:>6} {:>7} {:>10.1} {:>10.1} {:>9.1}M {:>9.2} {:>8.1} {:>12.1} {:>8.0}% {:>9.1}",
            format!("{0}x{0}", r.width),
            r.engine,
            cfg.steps,
            r.sustained,
            r.windows.first().map_or(f64::NAN, |w| w.1),
            r.macs as f64 / 1e6,
            1e3 * r.reference_secs,
            r.macs as f64 / r.reference_secs / 1e9,
            1.0 / r.reference_secs,
            100.0 * r.sustained * r.reference_secs,
            peak / r.macs as f64,
        );
    }
    Ok(())
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

fn tempdir() -> Result<PathBuf> {
    let d = std::env::temp_dir().join(format!("acc-train-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    Ok(d)
}
