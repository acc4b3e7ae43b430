//! The evaluation part of the protocol: each trained run's float evaluation, its quantisation
//! and the float-vs-fixed check, and the classical controllers.

use std::path::{Path, PathBuf};

use acc_core::{
    classical::{Cth, Idm},
    envelope::Envelope,
};
use acc_eval::{compare::RunResult, figures};
use acc_host::{
    eval_files::{self, EvalMetrics},
    files,
    policy::HostPolicy,
    profiles::{HELD_OUT_SEEDS, LevelProfiles},
    rollout,
    run_dir::RunDir,
};
use firmware_sim::{
    QPolicy,
    check::{self, CheckReport, Tolerances},
};

use crate::Result;

/// The float-vs-fixed check of one run.
#[derive(Debug, Clone)]
pub struct FixedResult {
    /// The run directory.
    pub dir: String,
    /// What `firmware-sim check` would say of it, at the default tolerances.
    pub check: CheckReport,
}

/// [`evaluate_run`] for every directory, `workers` at a time (each run's evaluation is
/// independent and writes only its own directory), the results in the order of `dirs`; the first
/// error in that order is returned. `say` hears of each run as it starts.
pub fn evaluate_runs(
    dirs: &[PathBuf],
    profiles: &LevelProfiles,
    workers: usize,
    say: &(impl Fn(&str) + Sync),
) -> Result<(Vec<RunResult>, Vec<FixedResult>)> {
    let results = acc_host::parallel::map(dirs, workers, |dir| {
        say(&format!("evaluating {}", dir.display()));
        evaluate_run(dir, profiles)
    });
    let (mut runs, mut fixed) = (Vec::with_capacity(dirs.len()), Vec::with_capacity(dirs.len()));
    for result in results {
        let (r, f) = result?;
        runs.push(r);
        fixed.push(f);
    }
    Ok((runs, fixed))
}

/// Evaluates one trained run: `eval/`, `policy.q8.accp`, `firmware/`, and the check.
pub fn evaluate_run(dir: &Path, profiles: &LevelProfiles) -> Result<(RunResult, FixedResult)> {
    let run = RunDir::new(dir);
    let model = run.policy();
    let bytes = files::read(&model)?;
    let (policy, header) = HostPolicy::decode_with_header(&model, &bytes)?;
    let meta = header.metadata;
    let lead = profiles.test_sequence();
    let fr = rollout::run(&lead, profiles.lengths(), |o| policy.act(o))?;
    let title = format!("{} on profiles {}", model.display(), profiles.source);
    let float = eval_files::write_eval(&run.eval(), &title, &fr)?;
    figures::write_eval_figures(&run.eval(), &run.name(), &fr, Some(&run.training_log()))?;
    let held_out = evaluate_held_out(&run, &policy)?;
    let (q8, _) = firmware_sim::quantize_policy(&policy, profiles, &meta)?;
    let qpath = run.quantised_policy();
    files::write_atomic(&qpath, &q8)?;
    let q = QPolicy::decode(&qpath, &q8)?;
    // The deployment: the integer loop behind the safety envelope, as the firmware runs it,
    // checked against the float policy behind the same envelope.
    let (check, _, fw) = check::check(&policy, &q, profiles, Some(Envelope::DEFAULT), Tolerances::default())?;
    eval_files::write_eval(&run.firmware(), &format!("{} (integer loop)", qpath.display()), &fw.rollout)?;
    let result = RunResult {
        dir: dir.display().to_string(),
        schedule: meta.schedule.to_string(),
        seed: meta.seed,
        metrics: float,
        held_out,
        profile_seed: meta.profile_seed,
    };
    Ok((result, FixedResult { dir: dir.display().to_string(), check }))
}

/// The float policy on the test sequence of each held-out profile seed (SPEC §12), into
/// `eval-heldout/seed-N/`.
pub fn evaluate_held_out(run: &RunDir, policy: &HostPolicy) -> Result<Vec<EvalMetrics>> {
    HELD_OUT_SEEDS
        .iter()
        .map(|&seed| {
            let profiles = LevelProfiles::generate(seed);
            let r = rollout::run(&profiles.test_sequence(), profiles.lengths(), |o| policy.act(o))?;
            let title = format!("{} on held-out profiles (seed {seed})", run.policy().display());
            Ok(eval_files::write_eval(&run.held_out(seed), &title, &r)?)
        })
        .collect()
}

/// Evaluates the classical controllers into `out/controllers/`.
pub fn evaluate_controllers(out: &Path, profiles: &LevelProfiles) -> Result<Vec<RunResult>> {
    let lead = profiles.test_sequence();
    let (idm, cth) = (Idm::default(), Cth::default());
    let mut results = Vec::new();
    for (name, r) in [
        ("idm", rollout::run(&lead, profiles.lengths(), |o| idm.accel(o))?),
        ("cth", rollout::run(&lead, profiles.lengths(), |o| cth.accel(o))?),
    ] {
        let dir = RunDir::new(out.join("controllers").join(name));
        let metrics = eval_files::write_eval(&dir.eval(), &format!("{name} controller"), &r)?;
        results.push(RunResult {
            dir: dir.path().display().to_string(),
            schedule: name.to_string(),
            seed: 0,
            metrics,
            held_out: Vec::new(),
            profile_seed: 0,
        });
    }
    Ok(results)
}
