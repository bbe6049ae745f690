//! The `ringsweep` command line: parse arguments, run, print the error chain, exit code.

mod cli;

use std::process::ExitCode;

use clap::Parser;

/// The shell's status for a reader that closed the pipe (128 + SIGPIPE).
const EXIT_CLOSED_STDOUT: u8 = 141;

fn main() -> ExitCode {
    keep_freed_memory();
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

/// Tells glibc to keep the memory the process frees for its own reuse instead of
/// handing it back to the system. On lavapipe a GPU buffer is host memory, and each
/// batch of a sweep allocates its buffers afresh (maps, copies, buckets, warm stores,
/// staging: about 300 MB for a batch of 256 setups); glibc returned them when they were
/// dropped (mapped chunks, or the heap's top trimmed), so the next batch faulted every
/// page in again, about 5.5 µs per 4 KB page on the 2-vCPU CI machine. `stress-1e8` took
/// 8.4 · 10^6 page faults and 225 s, with this 9.9 · 10^4 and 193 s (README,
/// Performance); its peak memory grows from 338 MB to 429 MB, and freed memory goes
/// back to the system only when the process exits.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
fn keep_freed_memory() {
    // SAFETY: mallopt only sets two of glibc's allocator parameters, called before any
    // other thread exists: allocations are never mapped on their own (so never unmapped
    // when freed), and the heap's top is never trimmed. A refused setting (return 0)
    // leaves glibc's default, which is correct, only slower.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX);
    }
}

/// Other allocators keep their defaults.
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}
