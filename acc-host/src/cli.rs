//! What every binary shares: the exit-status contract of docs/SEMANTICS.md §10 (0 success, 1 a check
//! that failed, 2 bad input) around a clap parser and a fallible `run`.

use std::{any::Any, ffi::OsString, fmt::Display, panic, process::ExitCode};

/// The exit status when standard output was closed before the program finished writing to it
/// (`… | head`): 128 + SIGPIPE, what a shell reports for a C tool the signal stopped.
pub const EXIT_STDOUT_CLOSED: u8 = 141;

/// Parses the command line and runs `run`, mapping the outcome to the exit status: a usage
/// error prints clap's message and exits 2 (`--help` and `--version` exit 0); `Ok(code)` exits
/// with `code`; an error prints `error: …` with its whole chain (`{:#}`) and exits 2. Standard
/// output closed by its reader (`println!`'s broken-pipe panic) ends the program quietly with
/// [`EXIT_STDOUT_CLOSED`]; files are written whole or not at all, so nothing half-written stays.
pub fn main<C: clap::Parser, E: Display>(run: impl FnOnce(C) -> Result<u8, E>) -> ExitCode {
    main_from(std::env::args_os(), run)
}

/// [`main`] on the given command line (its first item the program name) instead of the
/// process's own: for a binary that runs another program's command line in-process (the protocol
/// re-executes itself as `acc-train train …`).
pub fn main_from<C, E, I, T>(args: I, run: impl FnOnce(C) -> Result<u8, E>) -> ExitCode
where
    C: clap::Parser,
    E: Display,
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let default_hook = panic::take_hook();
    panic::set_hook(Box::new(move |info| {
        if !is_stdout_closed(info.payload()) {
            default_hook(info);
        }
    }));
    match panic::catch_unwind(panic::AssertUnwindSafe(|| parse_and_run(args, run))) {
        Ok(code) => code,
        Err(payload) if is_stdout_closed(&*payload) => ExitCode::from(EXIT_STDOUT_CLOSED),
        Err(payload) => panic::resume_unwind(payload),
    }
}

/// Whether a panic is `println!`'s on a closed standard output (std's own message for it).
fn is_stdout_closed(payload: &(dyn Any + Send)) -> bool {
    let msg = payload.downcast_ref::<String>().map(String::as_str).or_else(|| payload.downcast_ref::<&str>().copied());
    msg.is_some_and(|m| m.starts_with("failed printing to stdout") && m.contains("Broken pipe"))
}

fn parse_and_run<C, E, I, T>(args: I, run: impl FnOnce(C) -> Result<u8, E>) -> ExitCode
where
    C: clap::Parser,
    E: Display,
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match C::try_parse_from(args) {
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
