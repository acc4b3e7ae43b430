//! The floor of an update's cost, what no engine can beat: the matrix products one SAC update
//! needs ([`update_gemms`]), timed alone on preallocated buffers with the `gemm` crate's kernels
//! (the reference of the bench's steps/s), and two checks on that reference from other sides:
//! one square product on hot buffers ([`kernel_rate`]) and the core's peak rate of fused
//! multiply-adds ([`fma_peak`]), which no product can exceed.

use std::time::Instant;

use crate::config::{NetworkConfig, SacConfig};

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

/// Every matrix product that one SAC update needs: the forward passes of the actor, the critics
/// and the target critics, and the backward passes (weight gradients of the networks it trains,
/// input gradients only where a gradient must flow further down; in the actor's step each
/// sample's gradient through the one critic that gave `min(Q1, Q2)`, so one critic's worth of
/// rows in all). The fused engine does exactly these; burn's update does one more critic
/// backward (both critics on every row). No update can do less matrix work, so their time
/// alone is the floor of an update's cost: the bench times them as the reference for its steps/s.
pub fn update_gemms(c: &NetworkConfig, sac: &SacConfig) -> Vec<Gemm> {
    let b = sac.batch_size;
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
    //    (down to the action; each row through one critic), then the actor's weights and inputs
    //    above its first layer.
    v.extend(actor.iter().chain(&critic).chain(&critic));
    v.extend(critic.iter().map(dx));
    for (i, l) in actor.iter().enumerate() {
        v.push(dw(l));
        v.extend((i > 0).then(|| dx(l)));
    }
    v
}

/// Seconds per pass over `gemms`, each product written into a preallocated output by faer's
/// matmul (the `gemm` crate's kernels, one thread), averaged over `reps` passes after one
/// warm-up pass. Products of the same shape share one set of buffers, as the update shares its
/// weights and activations between passes: with a buffer set per product the pass touches
/// ≈ 35 MB at 256×256 and times the memory, not the kernels (the fused loop then ran at 102 %
/// of that "reference").
pub fn time_gemms(gemms: &[Gemm], reps: u64) -> f64 {
    use faer::{Accum, Mat, Par, linalg::matmul::matmul};
    let operand = |rows: usize, cols: usize| {
        Mat::<f32>::from_fn(rows, cols, |i, j| ((i * 31 + j * 7) % 1000) as f32 * 1e-3 - 0.5)
    };
    let mut shapes: Vec<Gemm> = gemms.to_vec();
    shapes.sort_by_key(|g| (g.m, g.k, g.n));
    shapes.dedup();
    let mut bufs: Vec<_> =
        shapes.iter().map(|g| (operand(g.m, g.k), operand(g.k, g.n), Mat::<f32>::zeros(g.m, g.n))).collect();
    let order: Vec<usize> = gemms
        .iter()
        .map(|g| shapes.binary_search_by_key(&(g.m, g.k, g.n), |s| (s.m, s.k, s.n)).expect("a listed shape"))
        .collect();
    let mut pass = || {
        for &i in &order {
            let (a, b, c) = &mut bufs[i];
            matmul(c.as_mut(), Accum::Replace, a.as_ref(), b.as_ref(), 1.0, Par::Seq);
        }
        std::hint::black_box(&bufs);
    };
    pass();
    let start = Instant::now();
    for _ in 0..reps {
        pass();
    }
    start.elapsed().as_secs_f64() / reps as f64
}

/// Independent chains of fused multiply-adds kept in registers.
pub const FMA_CHAINS: usize = 12;

/// `iters` rounds of [`FMA_CHAINS`] fused multiply-adds at the widest vectors the core has.
#[derive(Debug, Clone, Copy)]
struct FmaChains {
    iters: u64,
}

impl pulp::WithSimd for FmaChains {
    /// (f32 lanes per vector, a checksum that keeps the chains alive).
    type Output = (usize, f32);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        // x ← 0.999999 x + 1e-7 converges to 0.1: no overflow, no subnormal.
        let (a, b) = (simd.splat_f32s(0.999_999), simd.splat_f32s(1e-7));
        let mut acc = [simd.splat_f32s(1.0); FMA_CHAINS];
        for _ in 0..std::hint::black_box(self.iters) {
            for x in &mut acc {
                *x = simd.mul_add_f32s(*x, a, b);
            }
        }
        (S::F32_LANES, acc.iter().map(|&x| simd.reduce_sum_f32s(x)).sum())
    }
}

/// The core's peak rate of f32 multiply-accumulates, in MACs per second: [`FMA_CHAINS`]
/// independent chains of fused multiply-adds on registers (enough to cover the FMA units'
/// latency), at the widest SIMD the core offers (`pulp`'s run-time dispatch: AVX2+FMA or
/// AVX-512 on x86-64), best of five repeats. No matrix product can run faster, so it checks the
/// reference from above: a reference near or over it would be mismeasured.
pub fn fma_peak() -> f64 {
    let arch = pulp::Arch::new();
    let iters = 20_000_000;
    (0..5)
        .map(|_| {
            let start = Instant::now();
            let (lanes, sum) = arch.dispatch(FmaChains { iters });
            std::hint::black_box(sum);
            (iters * (FMA_CHAINS * lanes) as u64) as f64 / start.elapsed().as_secs_f64()
        })
        .fold(0.0, f64::max)
}

/// A second method for the floor: one `w × w × w` product, repeated on the same hot buffers, in
/// multiply-accumulates per second (the kernel's best rate on this core).
pub fn kernel_rate(w: usize, reps: u64) -> f64 {
    let g = Gemm { m: w, k: w, n: w };
    g.macs() as f64 / time_gemms(&[g], reps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fma_chains_compute_what_they_time() {
        // One round: every lane of every chain is fma(1, 0.999999, 1e-7), rounded once.
        let (lanes, sum) = pulp::Arch::new().dispatch(FmaChains { iters: 1 });
        let one = 1.0f32.mul_add(0.999_999, 1e-7);
        assert!(lanes >= 1);
        // The checksum adds the lanes in a tree, not in a row: equal to within rounding.
        let expected = (FMA_CHAINS * lanes) as f32 * one;
        assert!((sum - expected).abs() <= 1e-5 * expected, "{sum} vs {expected}");
    }

    #[test]
    fn update_gemms_count_the_papers_update_by_hand() {
        // Per sample at 256×256: a forward pass is 3·256 + 256² + 2·256 MACs (actor) or
        // 4·256 + 256² + 256 (critic); the critic loss's backward adds 256² + 256 over each forward,
        // the actor's: one critic's input gradients (fc) and its own 2·256² + 7·256.
        let (h, fa, fc) = (256u64, 3 * 256 + 256 * 256 + 2 * 256, 4 * 256 + 256 * 256 + 256);
        let per_sample = (fa + 2 * fc) + (2 * fc + 2 * (fc + h * h + h)) + (fa + 2 * fc + fc + 2 * h * h + 7 * h);
        let gemms = update_gemms(&NetworkConfig::default(), &SacConfig::default());
        assert_eq!(gemms.len(), 46);
        assert_eq!(gemms.iter().map(Gemm::macs).sum::<u64>(), 256 * per_sample);
        assert_eq!(256 * per_sample, 255_852_544);
    }
}
