//! The deployed control step: the sensor guard, the policy's input window, the quantised
//! policy, output saturation and, when configured, the safety envelope.

use crate::{
    dynamics::A_MAX,
    envelope::{Envelope, Watch},
    guard::{Guard, GuardReport, SensorFrame, Verdict},
    observation::{Layout, Window},
    quant::{DenseKernel, QMlp, Reference, Weight},
};

/// The quantised actor of any input width and first-layer weight type: `QActor<H1, H2, IN, W1>`.
type Policy<const IN: usize, const H1: usize, const H2: usize, W1> = QMlp<IN, H1, H2, { crate::ACT_DIM }, W1>;

/// The firmware controller: sensor guard, the policy's input window, quantised policy (its
/// products by the kernel `K`, its first layer's weights `W1`), output saturation, envelope.
#[derive(Debug, Clone)]
pub struct Controller<'p, const H1: usize, const H2: usize, K: DenseKernel = Reference, const IN: usize = 3, W1 = i16> {
    policy: &'p Policy<IN, H1, H2, W1>,
    envelope: Option<Watch>,
    kernel: K,
    /// The sensor guard and its fault counts.
    pub guard: Guard,
    /// The readings and the command the policy's layout keeps between steps (mm/s, mm, mm/s²).
    pub window: Window<i32>,
}

impl<'p, const H1: usize, const H2: usize, const IN: usize, W1: Weight> Controller<'p, H1, H2, Reference, IN, W1> {
    /// A controller over a decoded policy, with the safety envelope `envelope` (or none).
    pub fn new(policy: &'p Policy<IN, H1, H2, W1>, envelope: Option<Envelope>) -> Self {
        Controller::with_kernel(policy, envelope, Reference)
    }
}

impl<'p, const H1: usize, const H2: usize, K: DenseKernel, const IN: usize, W1: Weight>
    Controller<'p, H1, H2, K, IN, W1>
{
    /// [`Controller::new`] with the layers' products computed by `kernel`.
    pub fn with_kernel(policy: &'p Policy<IN, H1, H2, W1>, envelope: Option<Envelope>, kernel: K) -> Self {
        Controller {
            policy,
            envelope: envelope.map(Watch::new),
            kernel,
            guard: Guard::new(),
            window: Window::new(policy.observation),
        }
    }

    /// One control step: the commanded acceleration (mm/s², within ±2000) and what the guard and
    /// the envelope did (see [`Guard::check`], [`Watch::apply`]). Never panics, for any frame.
    ///
    /// The envelope acts after the policy or the guard's fallback, on the guard's values with the
    /// lower of value and valid reading for the lead speed and the gap
    /// ([`Guard::cautious_values`]): it only ever lowers the command.
    pub fn step(&mut self, f: &SensorFrame) -> (i32, GuardReport) {
        step_with(&self.kernel, self.policy, self.envelope.as_mut(), &mut self.guard, &mut self.window, f)
    }
}

/// [`Controller::step`] over parts the caller owns (the C API keeps them in caller-provided
/// storage): the policy, the envelope at work (or none), the guard's state and the input window
/// (made with `Window::new(policy.observation)`).
pub fn step<const IN: usize, const H1: usize, const H2: usize, W1: Weight>(
    policy: &Policy<IN, H1, H2, W1>,
    envelope: Option<&mut Watch>,
    guard: &mut Guard,
    window: &mut Window<i32>,
    f: &SensorFrame,
) -> (i32, GuardReport) {
    step_with(&Reference, policy, envelope, guard, window, f)
}

/// [`step`] with the layers' products computed by `kernel`.
///
/// The window records every step's values, the guard's fallback steps included (their rebuilt
/// readings), and the command applied in the step before, so the history a policy sees after a
/// fault is the one the guard believes. The policy's layout picks the inputs from it
/// ([`Window::input_array_in`]; the window's own for a window made for the policy).
pub fn step_with<const IN: usize, const H1: usize, const H2: usize, K: DenseKernel, W1: Weight>(
    kernel: &K,
    policy: &Policy<IN, H1, H2, W1>,
    envelope: Option<&mut Watch>,
    guard: &mut Guard,
    window: &mut Window<i32>,
    f: &SensorFrame,
) -> (i32, GuardReport) {
    step_with_layout(policy.observation, kernel, policy, envelope, guard, window, f)
}

/// [`step_with`] with the policy's input layout given apart: it must be `policy.observation`.
/// For a caller that knows the layout at compile time but keeps the policy behind a reference
/// the compiler does not see through, as the minimal firmware image does (the other layouts'
/// code then folds away, and the policy's arrays are reached from one base address).
///
/// # Panics
///
/// With debug assertions on, if `layout` is not the policy's (a programmer error; without them
/// the inputs are picked by `layout` as given).
pub fn step_with_layout<const IN: usize, const H1: usize, const H2: usize, K: DenseKernel, W1: Weight>(
    layout: Layout,
    kernel: &K,
    policy: &Policy<IN, H1, H2, W1>,
    envelope: Option<&mut Watch>,
    guard: &mut Guard,
    window: &mut Window<i32>,
    f: &SensorFrame,
) -> (i32, GuardReport) {
    debug_assert_eq!(layout, policy.observation, "the layout given is not the policy's");
    let (verdict, mut rep) = guard.check(f);
    // The window takes the guard's values every step (the trusted ones, or those it holds while it
    // falls back), so one push serves both verdicts.
    window.push(guard.values(), guard.last_command());
    let a = match verdict {
        Verdict::Trust(_) => policy.forward_with(kernel, &window.input_array_in(layout))[0],
        Verdict::Fallback(a) => a,
    };
    let a_max = (A_MAX as i32) * 1000;
    let mut a = a.clamp(-a_max, a_max);
    if let Some(e) = envelope {
        let [v, v_lead, d] = guard.cautious_values();
        let (capped, changed) = e.apply(a, v, v_lead, d);
        rep.envelope = changed;
        guard.faults.envelope_steps = guard.faults.envelope_steps.saturating_add(changed.into());
        a = capped;
    }
    guard.commanded(a);
    (a, rep)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quant::tests::{quantized, toy_policy};

    /// Runs `ctl` for `steps` steps on an integer plant (dt = 1 s: the ego's speed takes the
    /// command, the gap the speed difference) behind a lead at a constant 10 m/s, from ego speed
    /// `v0` and gap `d0`, handing each step's frame, command and report to `check`.
    fn drive<K: DenseKernel>(
        ctl: &mut Controller<'_, 16, 16, K>,
        (v0, d0, steps): (i32, i32, usize),
        mut check: impl FnMut(&SensorFrame, i32, GuardReport, &Guard),
    ) {
        let (mut v, mut d) = (v0, d0);
        for _ in 0..steps {
            let f = SensorFrame { v, v_lead: 10_000, d, valid: [true; 3] };
            let (a, rep) = ctl.step(&f);
            check(&f, a, rep, &ctl.guard);
            v = (v + a).max(0);
            d += 10_000 - v;
        }
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "the layout given is not the policy's")]
    fn a_layout_other_than_the_policys_is_a_programmer_error() {
        let q = quantized(&toy_policy());
        let (mut guard, mut window) = (Guard::new(), Window::new(q.observation));
        let other = Layout::new(4, false, true).unwrap();
        assert_ne!(other, q.observation);
        let f = SensorFrame { v: 10_000, v_lead: 10_000, d: 20_000, valid: [true; 3] };
        step_with_layout(other, &Reference, &q, None, &mut guard, &mut window, &f);
    }

    #[test]
    fn a_trusted_step_is_the_policy_clamped_and_the_free_step_is_the_same() {
        let q = quantized(&toy_policy());
        let mut ctl = Controller::new(&q, None);
        let mut guard = Guard::new();
        let mut window = Window::new(q.observation);
        // The toy policy accelerates into the lead: four steps, before the gap runs out.
        drive(&mut ctl, (12_000, 30_000, 4), |f, a, rep, g| {
            // Readings consistent with the commands: the guard trusts them and the command is
            // the policy's on them, within the plant's limits.
            assert_eq!(rep, GuardReport::default(), "{f:?}");
            assert_eq!(g.values(), [f.v, f.v_lead, f.d]);
            assert_eq!(a, q.forward(&[f.v, f.v_lead, f.d])[0].clamp(-2_000, 2_000), "{f:?}");
            // The C API's step over caller-owned parts gives the same command and report.
            assert_eq!(step(&q, None, &mut guard, &mut window, f), (a, rep));
        });
    }

    #[test]
    fn the_envelope_lowers_commands_and_counts_each_step() {
        let q = quantized(&toy_policy());
        let mut ctl = Controller::new(&q, Some(Envelope::DEFAULT));
        let mut e = Watch::new(Envelope::DEFAULT);
        let mut lowered = 0u32;
        // Closing at 10 m/s from 30 m: a_req = 10⁸ / 56_000 ≈ 1.79 m/s² at once.
        drive(&mut ctl, (20_000, 30_000, 20), |f, a, rep, g| {
            let bare = q.forward(&g.values())[0].clamp(-2_000, 2_000);
            let (want, changed) = e.apply(bare, f.v, f.v_lead, f.d);
            assert_eq!((a, rep.envelope), (want, changed), "{f:?}");
            lowered += u32::from(changed);
            assert_eq!(g.faults.envelope_steps, lowered);
        });
        assert!(lowered > 0, "the approach never engaged the envelope");
    }

    #[test]
    fn the_window_sees_the_guards_values_every_step_and_the_command_before() {
        // A zero policy of the layout lead2+prev: the window's contents are what is checked.
        let mut q = crate::quant::QActor::<16, 16, 5>::zeroed();
        q.observation = crate::observation::Layout::new(2, false, true).unwrap();
        let mut ctl = Controller::new(&q, None);
        let (mut v, mut d, mut last_lead) = (10_000, 17_500, 10_000);
        for k in 0..12 {
            let lead = 10_000 + 100 * k;
            // The lead channel drops out at steps 5 and 6: the guard holds or rebuilds it.
            let f = SensorFrame { v, v_lead: lead, d, valid: [true, !(5..7).contains(&k), true] };
            let before = ctl.guard.last_command();
            let (a, _) = ctl.step(&f);
            let [gv, gl, gd] = ctl.guard.values();
            let previous_lead = if k == 0 { gl } else { last_lead };
            assert_eq!(ctl.window.input().as_slice(), [gv, gl, gd, previous_lead, before], "step {k}");
            last_lead = gl;
            v = (v + a).max(0);
            d += lead - v;
        }
    }
}
