//! Arbitrary text as a scenario file: parsing and validation may refuse it,
//! never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = hexafly_lab::experiment::scenario::Scenario::parse_str(text, std::path::Path::new("fuzz.toml"));
    }
});
