//! study.toml: any text parses into a checked study or is refused with an error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = ingest::study::Study::from_toml(text, std::path::Path::new("study.toml"));
    }
});
