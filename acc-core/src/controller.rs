//! The deployed control step: the sensor guard, the quantised policy, output saturation.

use crate::{
    dynamics::A_MAX,
    guard::{Guard, GuardReport, SensorFrame, Verdict},
    quant::QMlp,
};

/// The firmware controller: sensor guard, quantised policy, output saturation.
#[derive(Debug, Clone)]
pub struct Controller<'p, const H1: usize, const H2: usize> {
    policy: &'p QMlp<3, H1, H2, 1>,
    /// The sensor guard and its fault counts.
    pub guard: Guard,
}

impl<'p, const H1: usize, const H2: usize> Controller<'p, H1, H2> {
    /// A controller over a decoded policy.
    pub fn new(policy: &'p QMlp<3, H1, H2, 1>) -> Self {
        Controller { policy, guard: Guard::new() }
    }

    /// One control step: the commanded acceleration (mm/s², within ±2000) and what the guard did
    /// (see [`Guard::check`]). Never panics, for any frame.
    pub fn step(&mut self, f: &SensorFrame) -> (i32, GuardReport) {
        let (verdict, rep) = self.guard.check(f);
        let a = match verdict {
            Verdict::Trust(x) => self.policy.forward(&x)[0],
            Verdict::Fallback(a) => a,
        };
        let a_max = (A_MAX as i32) * 1000;
        let a = a.clamp(-a_max, a_max);
        self.guard.commanded(a);
        (a, rep)
    }
}
