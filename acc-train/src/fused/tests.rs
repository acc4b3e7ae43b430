//! The fused update against burn's, from the same state on the same minibatches.

use burn::tensor::Device;
use rand_core::SeedableRng;

use super::*;
use crate::checkpoint::params_of;

fn batch(data: &mut ChaCha8Rng, n: usize) -> Batch {
    let mut b = Batch::default();
    for _ in 0..n {
        let mut u = || acc_core::random::unit_f32(data);
        b.obs.extend([20.0 * u(), 20.0 * u(), 40.0 * u()]);
        b.actions.push(2.0 * u() - 1.0);
        b.rewards.push(-u());
        b.next_obs.extend([20.0 * u(), 20.0 * u(), 40.0 * u()]);
        b.terminated.push(if u() < 0.1 { 1.0 } else { 0.0 });
    }
    b
}

/// Largest absolute and relative (to the parameter's magnitude, floor 1) differences.
fn worst(a: &[f32], b: &[f32]) -> (f32, f32) {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold((0.0f32, 0.0f32), |(abs, rel), (&x, &y)| {
        let d = (x - y).abs();
        (abs.max(d), rel.max(d / x.abs().max(1.0)))
    })
}

struct Pair {
    burn: Sac,
    fused: FusedSac,
    noise: (Gaussian<ChaCha8Rng>, Gaussian<ChaCha8Rng>),
    data: ChaCha8Rng,
    n: usize,
}

impl Pair {
    fn new(hidden: usize, n: usize) -> Self {
        Self::new_with(SacConfig { batch_size: n, ..SacConfig::default().with_hidden(hidden) })
    }

    fn new_with(cfg: SacConfig) -> Self {
        Self::with_kernel(cfg, dense::Kernel::Gemm)
    }

    fn with_kernel(cfg: SacConfig, kernel: dense::Kernel) -> Self {
        let n = cfg.batch_size;
        let burn = cfg.init(&Device::flex().autodiff(), &mut ChaCha8Rng::seed_from_u64(11));
        let fused = FusedSac::from_sac(&burn, kernel).unwrap();
        let g = || Gaussian::new(ChaCha8Rng::seed_from_u64(12));
        Pair { burn, fused, noise: (g(), g()), data: ChaCha8Rng::seed_from_u64(13), n }
    }

    fn step(&mut self) -> (UpdateStats, UpdateStats) {
        let b = batch(&mut self.data, self.n);
        (self.burn.update(&b, &mut self.noise.0), self.fused.update(&b, &mut self.noise.1))
    }

    fn report(&self) -> [(f32, f32); 3] {
        let f = &self.fused;
        [
            worst(&params_of(&self.burn.actor).concat(), &f.actor),
            worst(&params_of(&self.burn.critic).concat(), &f.critic),
            worst(&params_of(&self.burn.critic_target).concat(), &f.critic_target),
        ]
    }
}

/// The two engines sum in different orders (the gemm crate's blocking, the bias and loss sums),
/// so they agree to rounding, not to the bit. Measured at 64 wide over 50 updates: parameters
/// within 1.2e-7 (absolute, on values of order 0.1), losses within 2e-7 relative. The bounds
/// below are about 50× that: loose enough for another CPU's kernels, tight enough that any
/// wrong term of a gradient (its effect is of the order of the learning rate, 3e-4) fails.
const PARAM_TOL: f32 = 5e-6;
const LOSS_TOL: f32 = 1e-5;

fn assert_agree(p: &Pair, stats: (UpdateStats, UpdateStats), after: usize) {
    for (what, (abs, _)) in ["actor", "critics", "target critics"].iter().zip(p.report()) {
        assert!(abs <= PARAM_TOL, "after {after} updates the {what} differ by {abs}");
    }
    let (a, b) = stats;
    for (what, x, y) in [
        ("critic loss", a.critic_loss, b.critic_loss),
        ("actor loss", a.actor_loss, b.actor_loss),
        ("alpha", a.ent_coef, b.ent_coef),
        ("alpha loss", a.ent_coef_loss, b.ent_coef_loss),
    ] {
        assert!((x - y).abs() <= LOSS_TOL * x.abs().max(1.0), "after {after} updates the {what}: burn {x}, fused {y}");
    }
    let alpha = (p.burn.ent_coef() - p.fused.ent_coef()).abs();
    assert!(alpha <= PARAM_TOL, "after {after} updates alpha differs by {alpha}");
}

#[test]
fn the_fused_update_agrees_with_burns_after_1_and_50_updates() {
    for kernel in [dense::Kernel::Gemm, dense::Kernel::Portable] {
        // Uneven widths, so a transposed layout would not pass by symmetry.
        let cfg = SacConfig {
            actor_hidden1: 24,
            actor_hidden2: 40,
            critic_hidden1: 32,
            critic_hidden2: 48,
            batch_size: 64,
            ..SacConfig::default()
        };
        let mut p = Pair::with_kernel(cfg, kernel);
        let first = p.step();
        assert_agree(&p, first, 1);
        let mut last = first;
        for _ in 1..50 {
            last = p.step();
        }
        assert_agree(&p, last, 50);
    }
}

/// FNV-1a (64 bits) of the bit patterns of `values`.
fn fnv1a(values: impl IntoIterator<Item = f32>) -> u64 {
    values
        .into_iter()
        .flat_map(f32::to_le_bytes)
        .fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// The portable engine's golden hash: every parameter (actor, critics, target critics, `log α`)
/// after 200 updates from a fixed state on fixed minibatches. Its arithmetic is IEEE-754 basic
/// operations in a fixed order and libm's functions, so the hash is the same on every machine
/// this runs on; a change to it is a change of the engine's numbers.
#[test]
fn the_portable_engine_gives_the_golden_parameters_after_200_updates() {
    const GOLDEN: u64 = 0x1479_62fc_9693_e138;
    let cfg = SacConfig { batch_size: 32, ..SacConfig::default().with_hidden(16) };
    let mut p = Pair::with_kernel(cfg, dense::Kernel::Portable);
    for _ in 0..200 {
        let b = batch(&mut p.data, p.n);
        p.fused.update(&b, &mut p.noise.1);
    }
    let f = &p.fused;
    let all = f.actor.iter().chain(&f.critic).chain(&f.critic_target).copied().chain([f.log_ent_coef]);
    assert_eq!(fnv1a(all), GOLDEN, "the portable engine's parameters after 200 updates changed");
}

#[test]
fn a_burn_state_goes_through_the_fused_engine_and_back_unchanged() {
    // Burn trains 20 updates; its state is copied into a fused agent and written back into a
    // fresh burn agent; both burn agents then train 20 more: the very same bits, so the bridge
    // carries every parameter and every Adam moment and time.
    let mut p = Pair::new(16, 32);
    let mut data = ChaCha8Rng::seed_from_u64(5);
    let batches: Vec<Batch> = (0..40).map(|_| batch(&mut data, 32)).collect();
    let mut noise = Gaussian::new(ChaCha8Rng::seed_from_u64(6));
    for b in &batches[..20] {
        p.burn.update(b, &mut noise);
    }
    let fused = FusedSac::from_sac(&p.burn, dense::Kernel::Gemm).unwrap();
    let mut copy = p.burn.config.init(&Device::flex().autodiff(), &mut ChaCha8Rng::seed_from_u64(99));
    fused.write_into(&mut copy).unwrap();
    let mut noise_copy = noise.clone();
    for b in &batches[20..] {
        assert_eq!(p.burn.update(b, &mut noise), copy.update(b, &mut noise_copy));
    }
    for (a, b) in [
        (params_of(&p.burn.actor), params_of(&copy.actor)),
        (params_of(&p.burn.critic), params_of(&copy.critic)),
        (params_of(&p.burn.critic_target), params_of(&copy.critic_target)),
        (params_of(&p.burn.ent), params_of(&copy.ent)),
    ] {
        assert_eq!(a, b);
    }
}

#[test]
fn a_fresh_agent_has_no_adam_state_in_either_engine() {
    let p = Pair::new(8, 8);
    assert_eq!((p.fused.actor_adam.time, p.fused.critic_adam.time, p.fused.ent_adam.time), (0, 0, 0));
    let mut copy = p.burn.config.init(&Device::flex().autodiff(), &mut ChaCha8Rng::seed_from_u64(1));
    p.fused.write_into(&mut copy).unwrap();
    assert_eq!(params_of(&copy.actor), params_of(&p.burn.actor));
}
