//! MCAP takes: any bytes either read as a take (then QC and joint angles run on it) or are
//! refused with an error; never a panic, never a runaway allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    static STUDY: OnceLock<ingest::study::Study> = OnceLock::new();
    let study = STUDY.get_or_init(datagrace_fuzz::study);
    let path = datagrace_fuzz::as_file("take.mcap", data);
    if let Ok(take) = ingest::take::read_mcap(&path) {
        let _ = ingest::qc::check_take(&take, study);
        let _ = ingest::angles::take_angles(&take, study, ingest::study::Convention::Isb);
    }
});
