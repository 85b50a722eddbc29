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
