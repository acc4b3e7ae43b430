//! The deployed control step: the sensor guard, the quantised policy, output saturation and,
//! when configured, the safety envelope.

use crate::{
    dynamics::A_MAX,
    envelope::Envelope,
    guard::{Guard, GuardReport, SensorFrame, Verdict},
    quant::{DenseKernel, QActor, Reference},
};

/// The firmware controller: sensor guard, quantised policy (its products by the kernel `K`),
/// output saturation, envelope.
#[derive(Debug, Clone)]
pub struct Controller<'p, const H1: usize, const H2: usize, K: DenseKernel = Reference> {
    policy: &'p QActor<H1, H2>,
    envelope: Option<Envelope>,
    kernel: K,
    /// The sensor guard and its fault counts.
    pub guard: Guard,
}

impl<'p, const H1: usize, const H2: usize> Controller<'p, H1, H2> {
    /// A controller over a decoded policy, with the safety envelope `envelope` (or none).
    pub fn new(policy: &'p QActor<H1, H2>, envelope: Option<Envelope>) -> Self {
        Controller::with_kernel(policy, envelope, Reference)
    }
}

impl<'p, const H1: usize, const H2: usize, K: DenseKernel> Controller<'p, H1, H2, K> {
    /// [`Controller::new`] with the layers' products computed by `kernel`.
    pub fn with_kernel(policy: &'p QActor<H1, H2>, envelope: Option<Envelope>, kernel: K) -> Self {
        Controller { policy, envelope, kernel, guard: Guard::new() }
    }

    /// One control step: the commanded acceleration (mm/s², within ±2000) and what the guard and
    /// the envelope did (see [`Guard::check`], [`Envelope::apply`]). Never panics, for any frame.
    ///
    /// The envelope acts on the guard's values (readings or estimates), after the policy or the
    /// guard's fallback: it only ever lowers the command.
    pub fn step(&mut self, f: &SensorFrame) -> (i32, GuardReport) {
        step_with(&self.kernel, self.policy, self.envelope.as_ref(), &mut self.guard, f)
    }
}

/// [`Controller::step`] over parts the caller owns (the C API keeps them in caller-provided
/// storage): the policy, the envelope (or none) and the guard's state.
pub fn step<const H1: usize, const H2: usize>(
    policy: &QActor<H1, H2>,
    envelope: Option<&Envelope>,
    guard: &mut Guard,
    f: &SensorFrame,
) -> (i32, GuardReport) {
    step_with(&Reference, policy, envelope, guard, f)
}

/// [`step`] with the layers' products computed by `kernel`.
pub fn step_with<const H1: usize, const H2: usize, K: DenseKernel>(
    kernel: &K,
    policy: &QActor<H1, H2>,
    envelope: Option<&Envelope>,
    guard: &mut Guard,
    f: &SensorFrame,
) -> (i32, GuardReport) {
    let (verdict, mut rep) = guard.check(f);
    let a = match verdict {
        Verdict::Trust(x) => policy.forward_with(kernel, &x)[0],
        Verdict::Fallback(a) => a,
    };
    let a_max = (A_MAX as i32) * 1000;
    let mut a = a.clamp(-a_max, a_max);
    if let Some(e) = envelope {
        let [v, v_lead, d] = guard.values();
        let (capped, changed) = e.apply(a, v, v_lead, d);
        rep.envelope = changed;
        guard.faults.envelope_steps += u64::from(changed);
        a = capped;
    }
    guard.commanded(a);
    (a, rep)
}
