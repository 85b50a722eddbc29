//! Score sheets (xlsx): read, then checked against the DataGRACE study; or refused.
#![no_main]

use datagrace_fuzz::{as_file, study};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(sheet) = scores::read_sheet(&as_file("scores.xlsx", data)) {
        let _ = scores::check_sheets([Ok(sheet)], study(), None);
    }
});
