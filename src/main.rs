//! The `datagrace` command line: [`datagrace::run`] parses the arguments and hands each
//! command to its file under `cmd/`; failures map to exit codes (0 ok, 1 the data failed a
//! check, 2 usage).

use std::process::ExitCode;

fn main() -> ExitCode {
    datagrace::tune_allocator();
    datagrace::restore_sigpipe();
    ExitCode::from(datagrace::run(std::env::args_os()))
}
