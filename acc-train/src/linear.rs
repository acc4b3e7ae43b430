//! The `linear` learner (docs/SEMANTICS.md §7c): the best linear law over the run's inputs, the
//! anchor a learned controller must beat to be worth its flash.
//!
//! The law is `a = action_scale · tanh(θ·u + β)`, `u` the networks' inputs (the run's
//! observation layout, with the relative coordinates and the scaling the networks would see):
//! linear in the inputs, squashed to the action bound as the networks' output is. It is searched
//! on the reward by the cross-entropy method (Rubinstein 1999; de Boer, Kroese, Mannor &
//! Rubinstein, "A Tutorial on the Cross-Entropy Method", 2005) over the run's own episodes:
//!
//! 1. each generation draws `linear_episodes` episodes as the other learners draw theirs (the
//!    schedule's level, the run's leads; from the reset's 17.5 m);
//! 2. draws `linear_population` laws, each coefficient from `N(μ, σ²)` (the first generation
//!    around the zero law, `σ = linear_spread`), and lets every law drive every episode;
//! 3. ranks the laws by their mean reward per step over those episodes and moves `μ` and `σ` to
//!    the mean and the standard deviation of the `linear_elite` best;
//! 4. validates the law `μ` when `validate_every` steps have passed (and after the last
//!    generation), as the other learners validate their actor.
//!
//! Every step of every law counts towards `steps`; the run ends with the first generation that
//! reaches it (a generation runs whole). The law is carried by the run's actor, so the
//! export, validation, the model file and the firmware are the networks' own: the first hidden
//! layer's units 0 and 1 compute `relu(±(θ·u + β))`, the second passes them on, the output is their
//! difference, `θ·u + β` exactly; every other weight is zero. The laws of a generation drive on
//! the `acc_host::parallel` workers, each its own episodes in order, so the bits do not depend
//! on how many there are.

use std::path::Path;

use acc_core::{dynamics::INITIAL_GAP, random};
use acc_host::{
    parallel,
    training_log::{FitRow, LogRow},
};
use rand_chacha::ChaCha8Rng;

use crate::{
    Result,
    config::TrainConfig,
    episodes::EpisodeSource,
    progress::Observer,
    run::{self, Mode, Outcome, stream},
    state::Layouts,
    validation::{Validation, ValidationProfiles},
};

/// A linear law: one coefficient per input, then the offset `β`.
type Law = Vec<f64>;

/// The law's command on the networks' inputs `u` (m/s²).
fn command(law: &[f64], u: &[f32], action_scale: f32) -> f32 {
    let (theta, beta) = law.split_at(u.len());
    let z: f64 = theta.iter().zip(u).map(|(t, &x)| t * f64::from(x)).sum::<f64>() + beta[0];
    action_scale * libm::tanhf(z as f32)
}

/// A standard normal draw (Box–Muller on two uniforms of `rng`, through libm).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2) = (1.0 - random::unit_f64(rng), random::unit_f64(rng));
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
}

/// The run's actor carrying `law` exactly (see the [module docs](self)).
fn actor_of(law: &[f64], cfg: &TrainConfig) -> Vec<f32> {
    let layouts = Layouts::of(&cfg.network);
    let (l, mut p) = (layouts.actor, vec![0.0f32; layouts.actor_net.len()]);
    let width = l.l1.d_in;
    // `[in, out]` layout: weight (i, o) at `i · d_out + o`.
    for (i, &t) in law[..width].iter().enumerate() {
        p[l.l1.w + i * l.l1.d_out] = t as f32;
        p[l.l1.w + i * l.l1.d_out + 1] = -(t as f32);
    }
    p[l.l1.b] = law[width] as f32;
    p[l.l1.b + 1] = -(law[width] as f32);
    p[l.l2.w] = 1.0;
    p[l.l2.w + l.l2.d_out + 1] = 1.0;
    p[l.mean.w] = 1.0;
    p[l.mean.w + l.mean.d_out] = -1.0;
    p
}

/// Every law of `laws` drives the episode `source` drew last, from the reset: per law, the sum of
/// its rewards and its steps.
fn drive(cfg: &TrainConfig, source: &EpisodeSource, laws: &[Law]) -> Result<Vec<(f64, u64)>> {
    let scale = cfg.network.action_scale;
    parallel::map(laws, parallel::workers(), |law| -> Result<(f64, u64)> {
        let (mut env, mut window) = source.reset(cfg, INITIAL_GAP)?;
        let (mut ret, mut n) = (0.0f64, 0u64);
        loop {
            let a = command(law, &source.inputs(&window), scale);
            let st = env.step(a)?;
            window.push(st.observation, st.record.a);
            ret += f64::from(st.reward);
            n += 1;
            if st.truncated {
                return Ok((ret, n));
            }
        }
    })
    .into_iter()
    .collect()
}

/// Trains the run `cfg` (whose learner is `linear`, its directory prepared by [`run::prepare`]) in
/// `dir`: generations of the search, validation, export (see the [module docs](self)).
pub fn train(dir: &Path, cfg: &TrainConfig, mode: Mode, obs: &mut dyn Observer) -> Result<Outcome> {
    if mode == Mode::Resume {
        obs.message("a linear run keeps no checkpoints: searching again from step 0");
    }
    run::record_machine(dir, cfg, 0)?;
    let lc = &cfg.linear;
    let dim = cfg.network.obs_dim() + 1;
    let mut source = EpisodeSource::new(cfg, &[])?;
    let mut env_rng = random::stream(cfg.seed, stream::ENV);
    let mut draw_rng = random::stream(cfg.seed, stream::INIT);
    let validation_profiles = (cfg.validate_every > 0).then(|| ValidationProfiles::of_run(cfg));
    let mut validation = Validation::default();
    let (mut mean, mut spread): (Law, Law) = (vec![0.0; dim], vec![lc.spread; dim]);
    let mut log: Vec<FitRow> = Vec::new();
    let (mut step, mut last_validation, mut generation) = (0u64, 0u64, 0usize);
    while step < cfg.steps {
        let laws: Vec<Law> = (0..lc.population)
            .map(|_| mean.iter().zip(&spread).map(|(m, s)| m + s * normal(&mut draw_rng)).collect())
            .collect();
        let mut totals = vec![(0.0f64, 0u64); laws.len()];
        for _ in 0..lc.episodes {
            let level = source.draw(&mut env_rng, step, cfg.steps, obs);
            let runs = drive(cfg, &source, &laws)?;
            let (mut sum, mut steps) = (0.0, 0u64);
            for (t, (ret, n)) in totals.iter_mut().zip(&runs) {
                (t.0, t.1) = (t.0 + ret, t.1 + n);
                (sum, steps) = (sum + ret, steps + n);
            }
            step += steps;
            obs.on_step(step.min(cfg.steps));
            let episode_return = sum / laws.len() as f64;
            let mean_reward = sum / steps as f64;
            source.observe(level, mean_reward);
            let row = FitRow { step, episode: log.len() as u64, level, episode_return, mean_reward, fit_error: None };
            obs.on_episode(&LogRow::from(&row));
            log.push(row);
        }
        // The elite: the best mean rewards per step (ties to the earlier law).
        let score = |i: usize| totals[i].0 / totals[i].1 as f64;
        let mut order: Vec<usize> = (0..laws.len()).collect();
        order.sort_by(|&a, &b| score(b).total_cmp(&score(a)));
        let elite = &order[..lc.elite];
        for k in 0..dim {
            let m = elite.iter().map(|&i| laws[i][k]).sum::<f64>() / elite.len() as f64;
            let v = elite.iter().map(|&i| (laws[i][k] - m).powi(2)).sum::<f64>() / elite.len() as f64;
            (mean[k], spread[k]) = (m, libm::sqrt(v));
        }
        generation += 1;
        obs.message(&format!(
            "generation {generation}: best law {:.4} per step, elite mean {:.4}",
            score(order[0]),
            elite.iter().map(|&i| score(i)).sum::<f64>() / elite.len() as f64
        ));
        if let Some(profiles) = &validation_profiles
            && (step >= cfg.steps || step - last_validation >= cfg.validate_every)
        {
            run::validate(dir, cfg, (step, &actor_of(&mean, cfg)), &mut validation, profiles, obs)?;
            last_validation = step;
        }
    }
    let actor = actor_of(&mean, cfg);
    let policy = run::write_policy(dir, cfg, (step, &actor), &validation, &log)?;
    Ok(Outcome { dir: dir.into(), policy, log: log.iter().map(LogRow::from).collect(), resumed_from: 0 })
}

#[cfg(test)]
mod tests {
    use acc_core::observation::Layout;

    use super::*;
    use crate::{
        config::{Leads, Learner, Select},
        export,
        progress::Silent,
        schedule::Schedule,
        state::SacState,
        train,
    };

    fn small(steps: u64) -> TrainConfig {
        let mut c = TrainConfig {
            learner: Learner::Linear,
            schedule: Schedule::Mixed,
            leads: Leads::Broad,
            steps,
            validate_every: 1,
            select: Select::Best,
            ..TrainConfig::default()
        };
        c.network = c.network.with_hidden(16);
        c.network.observation = Layout::from_name("filters+prev").unwrap();
        (c.network.normalise_inputs, c.network.relative_inputs) = (true, true);
        (c.linear.population, c.linear.elite, c.linear.episodes) = (6, 2, 1);
        c
    }

    #[test]
    fn the_actor_carries_the_law_exactly() {
        let cfg = small(1);
        let law: Law = vec![0.25, -0.5, 0.125, 1.0, -2.0, 0.0, 0.75, 0.0625];
        let actor = actor_of(&law, &cfg);
        assert_eq!(actor.len(), SacState::init_actor(&cfg.network, &mut random::stream(0, 0)).len());
        // The exported actor on raw readings against the law on the networks' inputs.
        let mlp = export::deployed_weights(&actor, &cfg.network).to_mlp::<7, 16, 16, 1>().unwrap();
        let transform = export::InputTransform::of(&cfg.network);
        for raw in [[10.0f32, 10.0, 17.5, 10.0, 10.0, 10.0, 0.0], [23.0, 19.5, 31.0, 20.5, 21.0, 18.0, -0.75]] {
            let mut u = raw;
            transform.apply(&mut u);
            let (got, want) = (mlp.forward(&raw)[0], command(&law, &u, cfg.network.action_scale));
            // The fold sums in another order: f32 rounding only.
            assert!((got - want).abs() < 1e-5, "{got} vs {want}");
        }
    }

    #[test]
    fn a_short_search_validates_the_mean_law_and_gives_the_same_bits_again() {
        let dir = tempfile::tempdir().unwrap();
        // Six laws on one 100-step episode (a chunk) a generation: two generations.
        let cfg = small(6 * 100 * 2);
        let a = train::train(&dir.path().join("a"), &cfg, Mode::New, &mut Silent).unwrap();
        let b = train::train(&dir.path().join("b"), &cfg, Mode::New, &mut Silent).unwrap();
        assert_eq!(a.policy, b.policy);
        assert_eq!(a.log.len(), 2);
        assert_eq!(a.log.last().unwrap().step, 6 * 100 * 2);
        let validation = std::fs::read_to_string(dir.path().join("a/validation.csv")).unwrap();
        assert_eq!(validation.lines().count(), 3, "{validation}");
        // A DAgger setting is refused by name.
        let mut bad = cfg.clone();
        bad.dagger.rounds = 3;
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("dagger_rounds set, but only learner = dagger reads them"), "{e}");
        let mut bad = cfg;
        bad.linear.elite = 6;
        assert!(bad.validate().unwrap_err().to_string().contains("linear_elite must lie in [2, linear_population)"));
    }
}
