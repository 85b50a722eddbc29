//! Vicon Nexus CSV exports: read as a take (then QC and joint angles) or refused; never a
//! panic, never a runaway allocation.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    datagrace_fuzz::take("take.csv", data, takes::read_vicon_csv);
});
