//! What every binary shares: the exit-status contract of docs/SEMANTICS.md §10 (0 success, 1 a check
//! that failed, 2 bad input) around a clap parser and a fallible `run`.

use std::{fmt::Display, process::ExitCode};

/// Parses the command line and runs `run`, mapping the outcome to the exit status: a usage
/// error prints clap's message and exits 2 (`--help` and `--version` exit 0); `Ok(code)` exits
/// with `code`; an error prints `error: …` with its whole chain (`{:#}`) and exits 2.
pub fn main<C: clap::Parser, E: Display>(run: impl FnOnce(C) -> Result<u8, E>) -> ExitCode {
    let cli = match C::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// A command-line switch, `on` or `off` (e.g. `--envelope on`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Switch {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

impl Switch {
    /// `Some(value)` when on.
    pub fn then<T>(self, value: T) -> Option<T> {
        (self == Switch::On).then_some(value)
    }
}
