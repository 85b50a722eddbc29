//! The `datagrace` command line: parses arguments, hands each command to its file under
//! `cmd/`, and maps failures to exit codes (0 ok, 1 the data failed a check, 2 usage).

use clap::Parser;
use std::process::ExitCode;

#[cfg(not(feature = "verify"))]
compile_error!("build with the default features (every command) or `--features verify`");

mod cmd;
#[cfg(feature = "full")]
mod progress;

fn main() -> ExitCode {
    restore_sigpipe();
    let cli = cmd::Cli::parse();
    match cli.command.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => failure.report(),
    }
}

/// Rust ignores SIGPIPE, so output into a closed pipe (`datagrace inspect … | head`) would
/// panic inside `println!`; with the default action the process ends quietly, as every
/// Unix tool does.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called first in main, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
