//! C3D files of any processor and point format: read as a take (then QC and joint angles)
//! or refused; never a panic, never a runaway allocation.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    datagrace_fuzz::take("take.c3d", data, takes::read_c3d);
});
