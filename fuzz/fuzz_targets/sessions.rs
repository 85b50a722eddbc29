//! sessions.csv: any bytes read as rows or are refused with an error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = datagrace_fuzz::as_file("sessions.csv", data);
    let _ = ingest::cohort::read_sessions(&path);
});
