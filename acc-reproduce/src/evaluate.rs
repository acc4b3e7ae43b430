//! The evaluation part of the protocol: each trained run's float evaluation, its quantisation
//! and the float-vs-fixed check, and the classical controllers.

use std::path::{Path, PathBuf};

use acc_core::envelope::Envelope;
use acc_eval::{anchors::Anchor, compare::RunResult, figures};
use acc_host::{
    eval_files::{self, EvalMetrics},
    files,
    policy::HostPolicy,
    profiles::{HELD_OUT_SEEDS, LevelProfiles, VALIDATION_SEEDS},
    run_dir::RunDir,
};
use firmware_sim::{
    QPolicy,
    check::{self, CheckReport, Tolerances},
};

use acc_train::validation::ValidationProfiles;

use crate::Result;

/// The deployment of one run: its float-vs-fixed check, or why it was not quantised.
#[derive(Debug, Clone)]
pub struct FixedResult {
    /// The run directory.
    pub dir: String,
    /// What happened to it.
    pub deployment: Deployment,
}

/// What the deploy path did with a trained policy.
#[derive(Debug, Clone)]
pub enum Deployment {
    /// Quantised, and what `firmware-sim check` would say of it at the default tolerances.
    Checked(Box<CheckReport>),
    /// Not quantised: the float policy collides on the test or the validation profiles (the
    /// reason, in words). `--deploy-colliding` quantises it anyway.
    Refused(String),
}

impl FixedResult {
    /// The check, when the policy was quantised.
    pub fn check(&self) -> Option<&CheckReport> {
        match &self.deployment {
            Deployment::Checked(c) => Some(c),
            Deployment::Refused(_) => None,
        }
    }
}

/// Why the float policy must not be deployed: the profiles it collides on (the test sequence of
/// `profiles`, `test_collisions` collisions there, and the validation profiles), or `None`.
pub fn collides(policy_bytes: &[u8], test_collisions: u64) -> Result<Option<String>> {
    let validation = ValidationProfiles::default().validate(0, policy_bytes)?;
    let mut why = Vec::new();
    if test_collisions > 0 {
        why.push(format!("{test_collisions} colliding step(s) on the test sequence"));
    }
    if validation.collisions > 0 {
        let seeds: Vec<String> = VALIDATION_SEEDS.iter().map(u64::to_string).collect();
        why.push(format!(
            "{} colliding step(s) on the validation profiles (seeds {})",
            validation.collisions,
            seeds.join(", ")
        ));
    }
    Ok((!why.is_empty()).then(|| format!("the float policy collides: {}", why.join(", "))))
}

/// [`evaluate_run`] for every directory, `workers` at a time (each run's evaluation is
/// independent and writes only its own directory), the results in the order of `dirs`; the first
/// error in that order is returned. `say` hears of each run as it starts.
pub fn evaluate_runs(
    dirs: &[PathBuf],
    profiles: &LevelProfiles,
    deploy_colliding: bool,
    workers: usize,
    say: &(impl Fn(&str) + Sync),
) -> Result<(Vec<RunResult>, Vec<FixedResult>)> {
    let results = acc_host::parallel::map(dirs, workers, |dir| {
        say(&format!("evaluating {}", dir.display()));
        evaluate_run(dir, profiles, deploy_colliding)
    });
    let (mut runs, mut fixed) = (Vec::with_capacity(dirs.len()), Vec::with_capacity(dirs.len()));
    for result in results {
        let (r, f) = result?;
        runs.push(r);
        fixed.push(f);
    }
    Ok((runs, fixed))
}

/// Evaluates one trained run: `eval/`, `eval-heldout/`, then the deployment: `policy.q8.accp`
/// (calibrated on the run's own profile seed, as `firmware-sim quantize` does), `firmware/` and
/// the check on the test sequence of `profiles`, unless the float policy collides on the test or
/// the validation profiles and `deploy_colliding` is off (then neither file is left behind).
pub fn evaluate_run(dir: &Path, profiles: &LevelProfiles, deploy_colliding: bool) -> Result<(RunResult, FixedResult)> {
    let run = RunDir::new(dir);
    let model = run.policy();
    let bytes = files::read(&model)?;
    let (policy, header) = HostPolicy::decode_with_header(&model, &bytes)?;
    let meta = header.metadata;
    let lead = profiles.test_sequence();
    let fr = policy.rollout(&lead, profiles.lengths(), None)?;
    let title = format!("{} on profiles {}", model.display(), profiles.source);
    let float = eval_files::write_eval(&run.eval(), &title, &fr)?;
    figures::write_eval_figures(&run.eval(), &run.name(), &fr, Some(&run.training_log()))?;
    let held_out = evaluate_held_out(&run, &policy)?;
    let result = RunResult {
        dir: dir.display().to_string(),
        schedule: meta.schedule.to_string(),
        seed: meta.seed,
        metrics: float,
        held_out,
        profile_seed: meta.profile_seed,
    };
    if let Some(why) = collides(&bytes, fr.metrics.overall().finish().collisions)?.filter(|_| !deploy_colliding) {
        files::remove_if_present(&run.quantised_policy())?;
        files::remove_dir_if_present(&run.firmware())?;
        return Ok((result, FixedResult { dir: dir.display().to_string(), deployment: Deployment::Refused(why) }));
    }
    // Calibrated on the run's own profiles, as `firmware-sim quantize` calibrates the same file
    // by default: the deployed bytes are the ones a user gets from the model file alone.
    let own = LevelProfiles::generate(meta.profile_seed);
    let (q8, _) = firmware_sim::quantize_policy(&policy, &own, &meta)?;
    let qpath = run.quantised_policy();
    files::write_atomic(&qpath, &q8)?;
    let q = QPolicy::decode(&qpath, &q8)?;
    // The deployment: the integer loop behind the safety envelope, as the firmware runs it,
    // checked against the float policy behind the same envelope.
    let (check, _, fw) = check::check(&policy, &q, profiles, Some(Envelope::DEFAULT), Tolerances::default())?;
    eval_files::write_eval(&run.firmware(), &format!("{} (integer loop)", qpath.display()), &fw.rollout)?;
    Ok((result, FixedResult { dir: dir.display().to_string(), deployment: Deployment::Checked(Box::new(check)) }))
}

/// The float policy on the test sequence of each held-out profile seed (SPEC §12), into
/// `eval-heldout/seed-N/`.
pub fn evaluate_held_out(run: &RunDir, policy: &HostPolicy) -> Result<Vec<EvalMetrics>> {
    HELD_OUT_SEEDS
        .iter()
        .map(|&seed| {
            let profiles = LevelProfiles::generate(seed);
            let r = policy.rollout(&profiles.test_sequence(), profiles.lengths(), None)?;
            let title = format!("{} on held-out profiles (seed {seed})", run.policy().display());
            Ok(eval_files::write_eval(&run.held_out(seed), &title, &r)?)
        })
        .collect()
}

/// Evaluates the anchors (the classical controllers and the oracle) into `out/controllers/NAME/`:
/// on the test sequence of `profiles` and on each held-out profile seed's.
pub fn evaluate_controllers(out: &Path, profiles: &LevelProfiles) -> Result<Vec<RunResult>> {
    let mut results = Vec::new();
    for anchor in Anchor::ALL {
        let name = anchor.name();
        let dir = RunDir::new(out.join("controllers").join(name));
        let metrics = eval_files::write_eval(&dir.eval(), anchor.title(), &anchor.rollout(profiles, None)?)?;
        let held_out = HELD_OUT_SEEDS
            .iter()
            .map(|&seed| {
                let r = anchor.rollout(&LevelProfiles::generate(seed), None)?;
                let title = format!("{} on held-out profiles (seed {seed})", anchor.title());
                Ok(eval_files::write_eval(&dir.held_out(seed), &title, &r)?)
            })
            .collect::<Result<Vec<_>>>()?;
        results.push(RunResult {
            dir: dir.path().display().to_string(),
            schedule: name.to_string(),
            seed: 0,
            metrics,
            held_out,
            profile_seed: 0,
        });
    }
    Ok(results)
}
