//! The `datagrace` command line as a library: the `datagrace` binary (src/main.rs) and the
//! Python package's `datagrace` command (python/) both run [`run`], so they are one CLI
//! with the same exit codes.

use clap::Parser;
use std::ffi::OsString;

#[cfg(not(feature = "verify"))]
compile_error!("build with the default features (every command) or `--features verify`");

mod cmd;
#[cfg(feature = "full")]
mod progress;

/// Runs the command line `args` (the program's name first) and returns its exit code: 0
/// ok (and `--help`, `--version`), 1 the data failed a check, 2 usage.
pub fn run<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match cmd::Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout, usage errors to stderr, as clap prints them.
            let _ = e.print();
            return u8::try_from(e.exit_code()).unwrap_or(2);
        }
    };
    match cli.command.run() {
        Ok(()) => 0,
        Err(failure) => failure.report(),
    }
}

/// Rust ignores SIGPIPE, so output into a closed pipe (`datagrace inspect … | head`) would
/// panic inside `println!`; with the default action the process ends quietly, as every
/// Unix tool does. For a process that is the command line: the binary, or Python's
/// `datagrace` command.
pub fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called before the command runs any thread of its own; SIG_DFL is a valid
    // action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// glibc serves an allocation over its mmap threshold (128 KiB, raised as such blocks are
/// freed, to 32 MiB at most) with a fresh map and unmaps it on free, so every take's
/// buffers are faulted in page by page again: 345 k minor faults and 1.0 s of system time
/// in a 10× release of 4.6 CPU-s. Blocks under 64 MiB come from the heap instead, and a
/// free top of the heap is handed back once over 256 MiB: 30 k faults, 0.23 s (peak
/// resident 140 → 148 MB; docs/performance.md).
pub fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: called first in main, before any allocation of size or any other thread;
    // both are documented mallopt parameters.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}
