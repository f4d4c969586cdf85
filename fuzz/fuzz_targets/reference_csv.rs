//! Arbitrary bytes as a reference table (`kind = "csv"`): the reader may
//! refuse them, never panic; what it accepts is finite, bounded and sorted.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(rows) = hexafly_lab::experiment::scenario::parse_table(text, std::path::Path::new("fuzz.csv")) {
            assert!(!rows.is_empty());
            assert!(rows.windows(2).all(|w| w[0].0 < w[1].0));
            assert!(rows.iter().all(|&(t, h)| t.is_finite() && h.abs() <= hexafly_lab::experiment::scenario::MAX_ALTITUDE));
        }
    }
});
