//! Solved-angle tables: read, then turned into angle series; or refused with an error.
#![no_main]

use datagrace_fuzz::{as_file, study};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(table) = takes::read_angle_table(&as_file("angles.csv", data)) {
        let _ = ingest::angles::table_angles(&table, study(), schema::Convention::Isb);
    }
});
