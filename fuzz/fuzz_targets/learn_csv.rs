//! Arbitrary bytes as a `hexafly learn` data file, read and (when it
//! parses) learned: the reader may refuse them, never panic; what it
//! accepts is rectangular and finite.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let path = std::path::Path::new("fuzz.csv");
        if let Ok(d) = hexafly_lab::learn::parse_csv(text, path, None) {
            assert_eq!(d.x.len(), d.y.len() * d.inputs.len());
            assert!(d.rows().all(|r| r.len() == d.inputs.len()) && d.x.iter().all(|v| v.is_finite()));
            assert!(d.inputs.len() <= hexafly_lab::learn::MAX_INPUT_COLUMNS);
        }
    }
});
