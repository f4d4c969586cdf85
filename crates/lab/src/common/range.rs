//! The one range check of the lab: a value inside its interval, or an
//! error that names where, the key, the interval and the value.

use super::error::{short, LabError};
use std::path::Path;

/// Which end of an interval holds its bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interval {
    /// `[lo, hi]`.
    Closed,
    /// `(lo, hi]`.
    OpenBelow,
}

/// `v` finite and in the interval `lo..hi` of kind `kind`, or
/// `"{place}: {key} should be in [lo, hi], but is v"` (no place: no prefix).
pub fn in_range(place: Option<&Path>, key: &str, v: f64, lo: f64, hi: f64, kind: Interval) -> Result<(), LabError> {
    let above = match kind {
        Interval::Closed => v >= lo,
        Interval::OpenBelow => v > lo,
    };
    if v.is_finite() && above && v <= hi {
        return Ok(());
    }
    let open = if kind == Interval::OpenBelow { '(' } else { '[' };
    let what = format!("{key} should be in {open}{}, {}], but is {}", short(lo), short(hi), short(v));
    Err(LabError::Invalid(match place {
        Some(p) => format!("{}: {what}", p.display()),
        None => what,
    }))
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
