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
    let cli = cmd::Cli::parse();
    match cli.command.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => failure.report(),
    }
}
