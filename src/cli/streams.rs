//! Writing to standard output and standard error without panicking.
//!
//! `println!` panics when stdout cannot be written (a full disk, `> /dev/full`). Here a
//! closed pipe (`ringsweep … | head`) is a typed error that `main` turns into a quiet exit,
//! and any other failure an error with its reason; standard error is best effort (when it
//! cannot be written there is no one left to tell, and the exit code still says so).

use std::io::Write;

/// The reader closed standard output (`| head`): not an error of ours, a quiet exit.
#[derive(Debug, thiserror::Error)]
#[error("standard output was closed by the reader")]
pub struct StdoutClosed;

/// Writes one line to standard output.
pub fn stdout_line(args: std::fmt::Arguments) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_fmt(args).and_then(|()| out.write_all(b"\n")) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(e) => Err(anyhow::Error::new(e).context("cannot write to standard output")),
    }
}

/// Flushes standard output (its buffer may hold the last lines).
pub fn flush_stdout() -> anyhow::Result<()> {
    match std::io::stdout().lock().flush() {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(e) => Err(anyhow::Error::new(e).context("cannot write to standard output")),
    }
}

/// Writes to standard error, best effort.
pub fn stderr_text(args: std::fmt::Arguments, newline: bool) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_fmt(args);
    if newline {
        let _ = err.write_all(b"\n");
    }
    let _ = err.flush();
}

/// `println!` that returns an error instead of panicking (use inside a fn returning
/// `anyhow::Result`).
macro_rules! outln {
    () => { $crate::cli::streams::stdout_line(format_args!(""))? };
    ($($arg:tt)*) => { $crate::cli::streams::stdout_line(format_args!($($arg)*))? };
}

/// `eprintln!` that never panics.
macro_rules! note {
    () => { $crate::cli::streams::stderr_text(format_args!(""), true) };
    ($($arg:tt)*) => { $crate::cli::streams::stderr_text(format_args!($($arg)*), true) };
}

/// `eprint!` that never panics.
macro_rules! note_inline {
    ($($arg:tt)*) => { $crate::cli::streams::stderr_text(format_args!($($arg)*), false) };
}
