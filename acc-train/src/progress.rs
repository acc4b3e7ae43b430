//! How a run reports its progress: the [`Observer`] hooks the learners call, the terminal's
//! progress bar, and the plain `progress STEP/TOTAL` lines a watching program reads.

use acc_core::profile::Level;
use acc_host::training_log::LogRow;
use indicatif::ProgressBar;

/// Hooks the loop calls; a progress bar in the binary, nothing in tests.
pub trait Observer {
    /// After every environment step.
    fn on_step(&mut self, _step: u64) {}
    /// After every episode.
    fn on_episode(&mut self, _row: &LogRow) {}
    /// When the schedule moves to another level (deterministic schedules only).
    fn on_phase(&mut self, _step: u64, _level: Level) {}
    /// After a checkpoint is written, and on resume.
    fn message(&mut self, _text: &str) {}
    /// Something the user must see even when quiet (a damaged checkpoint, say).
    fn warn(&mut self, text: &str) {
        eprintln!("warning: {text}");
    }
}

/// An observer that does nothing.
#[derive(Debug, Default)]
pub struct Silent;
impl Observer for Silent {}

/// A progress bar: step, steps/s, ETA, level, recent episode return; and, when asked, plain
/// `progress STEP/TOTAL` lines on stderr for a program that watches the run (the protocol).
#[derive(Debug)]
pub struct Progress {
    /// The bar (hidden when stderr is not a terminal).
    pub bar: ProgressBar,
    recent: std::collections::VecDeque<f64>,
    lines_every: Option<u64>,
    total: u64,
}

/// The prefix of a progress line ([`Progress::with_lines`]): `progress STEP/TOTAL`.
pub const PROGRESS_LINE: &str = "progress ";

/// The last `(step, total)` of the progress lines in `text` (a run's stderr log), if any.
pub fn last_progress(text: &str) -> Option<(u64, u64)> {
    text.lines().rev().find_map(|l| {
        let (s, t) = l.strip_prefix(PROGRESS_LINE)?.split_once('/')?;
        Some((s.trim().parse().ok()?, t.trim().parse().ok()?))
    })
}

impl Progress {
    /// Also prints a `progress STEP/TOTAL` line to stderr every `every` steps (and at the end).
    pub fn with_lines(mut self, every: u64) -> Self {
        self.lines_every = Some(every.max(1));
        self
    }

    /// A bar for `total` steps.
    pub fn new(total: u64, quiet: bool) -> Self {
        let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} steps  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        Progress { bar, recent: Default::default(), lines_every: None, total }
    }
}

impl Observer for Progress {
    fn on_step(&mut self, step: u64) {
        if step.is_multiple_of(50) {
            self.bar.set_position(step);
        }
        if self.lines_every.is_some_and(|n| step.is_multiple_of(n) || step == self.total) {
            eprintln!("{PROGRESS_LINE}{step}/{}", self.total);
        }
    }
    fn on_episode(&mut self, row: &LogRow) {
        self.recent.push_back(row.episode_return);
        if self.recent.len() > 10 {
            self.recent.pop_front();
        }
        let mean = self.recent.iter().sum::<f64>() / self.recent.len() as f64;
        self.bar.set_position(row.step);
        self.bar.set_message(format!("level {}  return(10 ep) {mean:.1}", row.level));
    }
    fn on_phase(&mut self, step: u64, level: Level) {
        self.bar.println(format!("step {step}: phase -> {level}"));
    }
    fn message(&mut self, text: &str) {
        self.bar.println(text);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_progress_line_of_a_log_is_found() {
        let log = "warning: x\nprogress 500/2000\nprogress 1000/2000\nprogress 15\ntrained 1000 steps\n";
        assert_eq!(last_progress(log), Some((1000, 2000)));
        assert_eq!(last_progress("no progress here\n"), None);
        assert_eq!(last_progress(""), None);
    }
}
