//! The `ringsweep` command line: parse arguments, run, print the error chain, exit code.

mod cli;

use std::process::ExitCode;

use clap::Parser;

/// The shell's status for a reader that closed the pipe (128 + SIGPIPE).
const EXIT_CLOSED_STDOUT: u8 = 141;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    let outcome = cli::run(args).and_then(|()| cli::streams::flush_stdout());
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        // `ringsweep … | head`: the reader's choice, not an error.
        Err(error) if error.is::<cli::streams::StdoutClosed>() => {
            ExitCode::from(EXIT_CLOSED_STDOUT)
        }
        Err(error) => {
            cli::streams::stderr_text(format_args!("error: {error:#}"), true);
            ExitCode::FAILURE
        }
    }
}
