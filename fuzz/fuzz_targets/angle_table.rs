//! Solved-angle tables: read, then turned into angle series; or refused with an error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    static STUDY: OnceLock<ingest::study::Study> = OnceLock::new();
    let study = STUDY.get_or_init(datagrace_fuzz::study);
    let path = datagrace_fuzz::as_file("angles.csv", data);
    if let Ok(table) = ingest::take::read_angle_table(&path) {
        let _ = ingest::angles::table_angles(&table, study, ingest::study::Convention::Isb);
    }
});
