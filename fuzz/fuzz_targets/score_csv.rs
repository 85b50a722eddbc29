//! Score sheets (csv): read, then checked against the DataGRACE study; or refused.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fuzz_target!(|data: &[u8]| {
    static STUDY: OnceLock<ingest::study::Study> = OnceLock::new();
    let study = STUDY.get_or_init(datagrace_fuzz::study);
    let path = datagrace_fuzz::as_file("scores.csv", data);
    if let Ok(sheet) = ingest::scores::read_sheet(&path) {
        let _ = ingest::scores::check_sheets(&[sheet], study, None);
    }
});
