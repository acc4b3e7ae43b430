//! The fused update against burn's, from the same state on the same minibatches.

use rand_core::SeedableRng;

use super::*;
use crate::{
    agent::{Agent, UpdateStats},
    config::{Engine, NetworkConfig},
    replay::Batch,
};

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
    burn: Agent,
    fused: Agent,
    noise: (Gaussian<ChaCha8Rng>, Gaussian<ChaCha8Rng>),
    data: ChaCha8Rng,
    n: usize,
    net: NetworkConfig,
    sac: SacConfig,
}

impl Pair {
    fn new(hidden: usize, n: usize) -> Self {
        Self::with_kernel(NetworkConfig::default().with_hidden(hidden), n, Engine::Fused)
    }

    /// A burn agent and one of `engine` from the same fresh state, on minibatches of `n`.
    fn with_kernel(net: NetworkConfig, n: usize, engine: Engine) -> Self {
        let sac = SacConfig { batch_size: n, ..SacConfig::default() };
        let state = SacState::init(&net, &sac, &mut ChaCha8Rng::seed_from_u64(11));
        let burn = Agent::new(&net, &sac, state.clone(), Engine::Burn);
        let fused = Agent::new(&net, &sac, state, engine);
        let g = || Gaussian::new(ChaCha8Rng::seed_from_u64(12));
        Pair { burn, fused, noise: (g(), g()), data: ChaCha8Rng::seed_from_u64(13), n, net, sac }
    }

    fn step(&mut self) -> (UpdateStats, UpdateStats) {
        let b = batch(&mut self.data, self.n);
        (self.burn.update(&b, &mut self.noise.0), self.fused.update(&b, &mut self.noise.1))
    }

    fn report(&self) -> [(f32, f32); 3] {
        let (b, f) = (&self.burn.state, &self.fused.state);
        [worst(&b.actor, &f.actor), worst(&b.critic, &f.critic), worst(&b.critic_target, &f.critic_target)]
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
    for engine in [Engine::Fused, Engine::Portable] {
        // Uneven widths, so a transposed layout would not pass by symmetry.
        let net = NetworkConfig {
            actor_hidden1: 24,
            actor_hidden2: 40,
            critic_hidden1: 32,
            critic_hidden2: 48,
            ..NetworkConfig::default()
        };
        let mut p = Pair::with_kernel(net, 64, engine);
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
    let mut p = Pair::with_kernel(NetworkConfig::default().with_hidden(16), 32, Engine::Portable);
    for _ in 0..200 {
        let b = batch(&mut p.data, p.n);
        p.fused.update(&b, &mut p.noise.1);
    }
    let f = &p.fused.state;
    let all = f.actor.iter().chain(&f.critic).chain(&f.critic_target).copied().chain([f.log_ent_coef]);
    assert_eq!(fnv1a(all), GOLDEN, "the portable engine's parameters after 200 updates changed");
}

#[test]
fn the_state_is_the_whole_agent_in_either_engine() {
    // 40 updates in one agent, or 20 and then 20 more in a new agent given its state: the very
    // same bits, so an engine keeps nothing between updates that a checkpoint would miss. And
    // the state trained by one engine goes on in the other.
    let mut data = ChaCha8Rng::seed_from_u64(5);
    let batches: Vec<Batch> = (0..40).map(|_| batch(&mut data, 32)).collect();
    for engine in [Engine::Burn, Engine::Fused, Engine::Portable] {
        let p = Pair::new(16, 32);
        let (net, sac) = (&p.net, &p.sac);
        let mut whole = Agent::new(net, sac, p.fused.state.clone(), engine);
        let mut noise = Gaussian::new(ChaCha8Rng::seed_from_u64(6));
        for b in &batches[..20] {
            whole.update(b, &mut noise);
        }
        let mut resumed = Agent::new(net, sac, whole.state.clone(), engine);
        let mut noise_resumed = noise.clone();
        for b in &batches[20..] {
            assert_eq!(whole.update(b, &mut noise), resumed.update(b, &mut noise_resumed), "{engine}");
        }
        assert_eq!(whole.state, resumed.state, "{engine}: the resumed agent differs");
        let other = if engine == Engine::Burn { Engine::Fused } else { Engine::Burn };
        let mut moved = Agent::new(net, sac, whole.state.clone(), other);
        let stats = moved.update(&batches[0], &mut noise);
        assert!(stats.critic_loss.is_finite() && moved.state.critic_adam.time == 41, "{engine} → {other}");
    }
}
