//! The lab's range check: the crates' shared one ([`hexafly_param`]), with
//! the file the value came from in front of the message.

use super::error::LabError;
use std::path::Path;

pub use hexafly_param::Interval;

/// `v` finite and in the interval `lo..hi` of kind `kind` (the shared
/// [`hexafly_param::in_range`]), or `"{place}: {key} should be in [lo, hi],
/// but is v"` (no place: no prefix).
pub fn in_range(place: Option<&Path>, key: &str, v: f64, lo: f64, hi: f64, kind: Interval) -> Result<(), LabError> {
    hexafly_param::in_range(key, v, lo, hi, kind).map_err(|e| {
        LabError::Invalid(match place {
            Some(p) => format!("{}: {e}", p.display()),
            None => e.to_string(),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_and_messages() {
        let p = Path::new("s.toml");
        assert!(in_range(Some(p), "k", 0.0, 0.0, 1.0, Interval::Closed).is_ok());
        assert!(in_range(Some(p), "k", 1.0, 0.0, 1.0, Interval::OpenBelow).is_ok());
        let e = in_range(Some(p), "k", 0.0, 0.0, 1.0, Interval::OpenBelow).unwrap_err().to_string();
        assert_eq!(e, "s.toml: k should be in (0, 1], but is 0");
        let e = in_range(None, "k", f64::NAN, 0.0, 1.0, Interval::Closed).unwrap_err().to_string();
        assert_eq!(e, "k should be in [0, 1], but is NaN");
        assert!(in_range(None, "k", 1.0 + 1e-12, 0.0, 1.0, Interval::Closed).is_err());
    }
}
