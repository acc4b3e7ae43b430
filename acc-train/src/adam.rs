//! Adam as burn's own (the same state type, the same operations in the same order), except that
//! every [`FLUSH_EVERY`] updates the moments whose magnitude fell below the smallest normal `f32`
//! are set to zero.
//!
//! Why: a parameter whose gradient is exactly zero (a dead ReLU unit) keeps its moments, which
//! decay by `β₁ = 0.9` and `β₂ = 0.999` per step and cross into the subnormal range after about
//! 800 (first moment) and tens of thousands (second moment) of steps. Arithmetic on subnormal
//! `f32` is many times slower on some CPUs (Intel's microcode assists), and it grows with the
//! run: the loop slowed by half after ~1,000 steps. Flushing them at the source removes the tax
//! without touching the CPU's floating-point mode (no `unsafe`).
//!
//! Why the results do not change: a subnormal first moment `m < 1.2·10⁻³⁸` moves a parameter by
//! `lr · m̂ / (√v̂ + ε) < 3·10⁻⁴ · 10⁻³⁷ / 10⁻⁸`, below `10⁻³²`, which rounds away against any
//! parameter larger than `10⁻²⁵`; a subnormal second moment adds `√v < 1.1·10⁻¹⁹` to a denominator
//! that holds `ε = 10⁻⁸`, below half its unit in the last place (`≈ 8·10⁻¹⁶`). docs/SEMANTICS.md §7
//! states the rule; the engine test checks bit-identity with burn's Adam.
//!
//! The state is burn's `AdamState`, so checkpoints are the same files whichever of the two
//! trained.

use std::sync::{
    Arc,
    atomic::{AtomicU64, Ordering::Relaxed},
};

use burn::{
    optim::{AdamState, AdaptiveMomentumState, LearningRate, Optimizer},
    tensor::{Device, Tensor},
};

/// Magnitudes below this (the smallest normal `f32`) are flushed to zero in the moments.
pub const FLUSH_BELOW: f32 = f32::MIN_POSITIVE;

/// The flush runs on every `FLUSH_EVERY`-th step of a parameter (its Adam time). A moment that
/// decays without a gradient spends about 150 steps in the subnormal range before it underflows
/// to 0 by itself; flushing every 8th step cuts that to at most 8, at an eighth of the flush's
/// cost (three elementwise passes per moment, ≈ 4 % of a 256×256 step when run every step).
pub const FLUSH_EVERY: usize = 8;

/// Counts of subnormal values that [`FlushingAdam`] saw, summed over its steps (copied to the
/// host each step: for measurements only, never in a run that is timed).
#[derive(Debug, Default)]
pub struct Census {
    /// Parameter tensors stepped.
    pub steps: AtomicU64,
    /// Elements stepped.
    pub elements: AtomicU64,
    /// Subnormal gradient elements.
    pub grad: AtomicU64,
    /// Subnormal first-moment elements (before any flush).
    pub moment_1: AtomicU64,
    /// Subnormal second-moment elements (before any flush).
    pub moment_2: AtomicU64,
    /// Subnormal parameter elements (after the step).
    pub param: AtomicU64,
}

impl Census {
    /// The counts, in field order, and resets them.
    pub fn take(&self) -> [u64; 6] {
        [&self.steps, &self.elements, &self.grad, &self.moment_1, &self.moment_2, &self.param]
            .map(|c| c.swap(0, Relaxed))
    }
}

/// Adam without weight decay or AMSGrad, flushing subnormal moments (see the module docs).
#[derive(Debug, Clone)]
pub struct FlushingAdam {
    /// Decay of the first moment.
    pub beta_1: f32,
    /// Decay of the second moment.
    pub beta_2: f32,
    /// Added to `√v̂` in the denominator.
    pub epsilon: f32,
    /// Whether to flush (off: exactly burn's `Adam`, for the comparison and the census).
    pub flush: bool,
    /// Where to count subnormals, when measuring.
    pub census: Option<Arc<Census>>,
}

impl FlushingAdam {
    /// PyTorch's and burn's betas, the given epsilon, flushing on.
    pub fn new(epsilon: f32) -> Self {
        FlushingAdam { beta_1: 0.9, beta_2: 0.999, epsilon, flush: true, census: None }
    }
}

fn flushed<const D: usize>(t: Tensor<D>) -> Tensor<D> {
    let tiny = t.clone().abs().lower_elem(FLUSH_BELOW);
    t.mask_fill(tiny, 0.0)
}

impl Optimizer for FlushingAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        let grad_seen = self.census.as_ref().map(|_| grad.clone());
        // burn's AdaptiveMomentum::transform, operation for operation.
        let mut m = match state {
            Some(AdamState { momentum: mut s }) => {
                s.moment_1 = s.moment_1.mul_scalar(self.beta_1).add(grad.clone().mul_scalar(1.0 - self.beta_1));
                s.moment_2 = s.moment_2.mul_scalar(self.beta_2).add(grad.square().mul_scalar(1.0 - self.beta_2));
                s.time += 1;
                s
            }
            None => AdaptiveMomentumState {
                time: 1,
                moment_1: grad.clone().mul_scalar(1.0 - self.beta_1),
                moment_2: grad.square().mul_scalar(1.0 - self.beta_2),
                max_moment_2: None,
            },
        };
        if let (Some(c), Some(grad_seen)) = (&self.census, &grad_seen) {
            let (g, n) = subnormals(grad_seen);
            c.steps.fetch_add(1, Relaxed);
            c.elements.fetch_add(n as u64, Relaxed);
            c.grad.fetch_add(g as u64, Relaxed);
            c.moment_1.fetch_add(subnormals(&m.moment_1).0 as u64, Relaxed);
            c.moment_2.fetch_add(subnormals(&m.moment_2).0 as u64, Relaxed);
        }
        if self.flush && m.time.is_multiple_of(FLUSH_EVERY) {
            m.moment_1 = flushed(m.moment_1);
            m.moment_2 = flushed(m.moment_2);
        }
        let time = m.time as i32;
        let bias_correction2_sqrt = (1.0 - self.beta_2.powi(time)).sqrt();
        let combined_factor = bias_correction2_sqrt / (1.0 - self.beta_1.powi(time));
        let step = m
            .moment_1
            .clone()
            .mul_scalar(combined_factor)
            .div(m.moment_2.clone().sqrt().add_scalar(self.epsilon * bias_correction2_sqrt));
        let next = tensor - step.mul_scalar(lr);
        if let Some(c) = &self.census {
            c.param.fetch_add(subnormals(&next).0 as u64, Relaxed);
        }
        (next, Some(AdamState::new(m)))
    }

    fn to_device<const D: usize>(state: Self::State<D>, device: &Device) -> Self::State<D> {
        AdamState::new(state.momentum.to_device(device))
    }
}

/// How many elements of `t` are subnormal (nonzero and below [`FLUSH_BELOW`] in magnitude), and
/// how many it has. For measurements, not for the hot path (it copies the tensor to the host).
pub fn subnormals<const D: usize>(t: &Tensor<D>) -> (usize, usize) {
    let v = t.clone().into_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default();
    (v.iter().filter(|x| x.is_subnormal()).count(), v.len())
}

#[cfg(test)]
mod tests {
    use burn::optim::AdamConfig;
    use rand_core::SeedableRng;

    use super::*;
    use crate::{
        checkpoint::params_of,
        config::{SacConfig, TrainConfig},
        replay::Batch,
        sac::Sac,
        train::{self, Mode, Silent},
    };

    fn params(s: &Sac) -> Vec<Vec<f32>> {
        [params_of(&s.actor), params_of(&s.critic), params_of(&s.critic_target), params_of(&s.ent)].concat()
    }

    #[test]
    fn without_flushing_it_is_burns_adam_bit_for_bit() {
        let device = Device::flex().autodiff();
        let cfg = SacConfig { batch_size: 16, ..SacConfig::default().with_hidden(8) };
        let rng = || rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let ours = FlushingAdam { flush: false, ..FlushingAdam::new(cfg.adam_epsilon) };
        let mut a = cfg.init_with(&device, &mut rng(), ours);
        let mut b = cfg.init_with(&device, &mut rng(), FlushingAdam::new(cfg.adam_epsilon));
        let burns = AdamConfig::new().with_epsilon(cfg.adam_epsilon);
        (b.actor_opt, b.critic_opt, b.ent_opt) = (burns.init(), burns.init(), burns.init());
        let mut data = acc_core::random::stream(3, 0);
        let (mut na, mut nb) = (acc_core::random::Gaussian::new(rng()), acc_core::random::Gaussian::new(rng()));
        for _ in 0..50 {
            let mut batch = Batch::default();
            for _ in 0..16 {
                let mut u = || acc_core::random::unit_f32(&mut data);
                batch.obs.extend([20.0 * u(), 20.0 * u(), 40.0 * u()]);
                batch.actions.push(2.0 * u() - 1.0);
                batch.rewards.push(-u());
                batch.next_obs.extend([20.0 * u(), 20.0 * u(), 40.0 * u()]);
                batch.terminated.push(0.0);
            }
            assert_eq!(a.update(&batch, &mut na), b.update(&batch, &mut nb));
        }
        assert_eq!(params(&a), params(&b));
    }

    #[test]
    fn flushing_the_subnormal_moments_leaves_the_run_unchanged() {
        let device = Device::flex().autodiff();
        let cfg = TrainConfig {
            steps: 1_500,
            checkpoint_every: 1_000_000,
            engine: crate::config::Engine::Burn.to_string(),
            sac: SacConfig { batch_size: 32, ..SacConfig::default().with_hidden(16) },
            ..TrainConfig::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let census = Arc::new(Census::default());
        let off =
            FlushingAdam { flush: false, census: Some(census.clone()), ..FlushingAdam::new(cfg.sac.adam_epsilon) };
        let a = train::train_with(&dir.path().join("off"), &cfg, Mode::New, &device, &mut Silent, &off).unwrap();
        let [_, _, _, moment_1, _, _] = census.take();
        assert!(moment_1 > 0, "the run never had a subnormal first moment: the test tests nothing");
        let b = train::train(&dir.path().join("on"), &cfg, Mode::New, &device, &mut Silent).unwrap();
        assert_eq!(a.policy, b.policy);
    }
}
