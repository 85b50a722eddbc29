//! The `datagrace` command line: [`datagrace::run`] parses the arguments and hands each
//! command to its file under `cmd/`; failures map to exit codes (0 ok, 1 the data failed a
//! check, 2 usage).

use std::process::ExitCode;

/// jemalloc on Linux, its memory in transparent huge pages (the kernel's `madvise` setting,
/// Debian's and Ubuntu's default, gives them only to memory that asks): a take's tracks are
/// tens of MB touched once, and 2 MiB pages fault 512 times less often than 4 KiB ones.
/// Freed pages go back to the system after a second rather than ten, so that a release's
/// peak stays where it was with glibc (docs/performance.md). `_RJEM_MALLOC_CONF` overrides.
#[cfg(target_os = "linux")]
#[global_allocator]
static ALLOCATOR: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

#[cfg(target_os = "linux")]
#[allow(non_upper_case_globals)]
#[export_name = "_rjem_malloc_conf"]
pub static malloc_conf: &[u8] =
    b"thp:always,metadata_thp:auto,dirty_decay_ms:1000,muzzy_decay_ms:0\0";

fn main() -> ExitCode {
    datagrace::restore_sigpipe();
    ExitCode::from(datagrace::run(std::env::args_os()))
}
