//! Arbitrary text as a scenario file: parsing and validation may refuse it,
//! never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(file) = toml::from_str::<hexafly_lab::experiment::scenario::ScenarioFile>(text) {
            let _ = file.check(std::path::Path::new("fuzz.toml"));
        }
    }
});
