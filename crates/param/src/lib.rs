//! # hexafly-param
//!
//! The parameter error and the range check that the plant (`hexafly-sim`),
//! the learner (`genefis`), the controllers (`hexafly-control`) and the lab
//! share, so that every refused value reads the same way:
//! `NAME should be in RANGE, but is VALUE`.
//!
//! ```
//! use hexafly_param::{in_range, Interval};
//! let e = in_range("kp", -1.0, 0.0, 1000.0, Interval::Closed).unwrap_err();
//! assert_eq!(e.to_string(), "kp should be in [0, 1000], but is -1");
//! assert_eq!(e.prefixed("pid").to_string(), "pid.kp should be in [0, 1000], but is -1");
//! ```

#![no_std]
#![warn(missing_docs)]

extern crate alloc;

use alloc::format;
use alloc::string::{String, ToString};
use core::fmt;

/// A parameter that failed validation: its (dotted) name, the allowed
/// range in interval notation, and the value given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamError {
    /// Dotted path of the parameter, e.g. `plant.mass`.
    pub name: String,
    /// The allowed range, e.g. `(0, inf)` or `[0, g = 0.5)`.
    pub range: String,
    /// The value that was given, as text.
    pub value: String,
}

impl ParamError {
    /// A new error for `name` (allowed `range`) that was given `value`.
    pub fn new(name: impl Into<String>, range: impl Into<String>, value: impl fmt::Display) -> Self {
        Self { name: name.into(), range: range.into(), value: value.to_string() }
    }

    /// The same error with `prefix.` put in front of the name.
    pub fn prefixed(mut self, prefix: &str) -> Self {
        self.name = format!("{prefix}.{}", self.name);
        self
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} should be in {}, but is {}", self.name, self.range, self.value)
    }
}

impl core::error::Error for ParamError {}

/// Which ends of an interval hold their bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interval {
    /// `[lo, hi]`.
    Closed,
    /// `(lo, hi]`.
    OpenBelow,
    /// `[lo, hi)`.
    OpenAbove,
    /// `(lo, hi)`.
    Open,
}

/// A number as messages print it: plain from 1e-4 to 1e7, else in
/// exponent form (so `1e-300` and `1e300` stay short).
pub fn short(v: f64) -> String {
    let a = if v < 0.0 { -v } else { v };
    if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` finite and inside `lo..hi` (an interval of kind `kind`), or the
/// error naming `name`, the interval and `v`.
pub fn in_range(name: &str, v: f64, lo: f64, hi: f64, kind: Interval) -> Result<(), ParamError> {
    let (lo_open, hi_open) = match kind {
        Interval::Closed => (false, false),
        Interval::OpenBelow => (true, false),
        Interval::OpenAbove => (false, true),
        Interval::Open => (true, true),
    };
    let above = if lo_open { v > lo } else { v >= lo };
    let below = if hi_open { v < hi } else { v <= hi };
    if v.is_finite() && above && below {
        return Ok(());
    }
    let range =
        format!("{}{}, {}{}", if lo_open { '(' } else { '[' }, short(lo), short(hi), if hi_open { ')' } else { ']' });
    Err(ParamError::new(name, range, short(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_where_the_interval_says() {
        assert!(in_range("k", 0.0, 0.0, 1.0, Interval::Closed).is_ok());
        assert!(in_range("k", 0.0, 0.0, 1.0, Interval::OpenBelow).is_err());
        assert!(in_range("k", 1.0, 0.0, 1.0, Interval::OpenBelow).is_ok());
        assert!(in_range("k", 1.0 + 1e-12, 0.0, 1.0, Interval::Closed).is_err());
        assert!(in_range("k", f64::NAN, f64::NEG_INFINITY, f64::INFINITY, Interval::Closed).is_err());
        assert!(in_range("k", f64::INFINITY, 0.0, f64::INFINITY, Interval::Closed).is_err());
        assert!(in_range("k", 1.0, 0.0, 1.0, Interval::OpenAbove).is_err());
        let e = in_range("mass", -1.0, 0.0, f64::INFINITY, Interval::Open).unwrap_err();
        assert_eq!(e.to_string(), "mass should be in (0, inf), but is -1");
    }

    #[test]
    fn messages_name_the_key_the_range_and_the_value() {
        let e = in_range("d_cutoff_hz", 0.0, 0.0, 1000.0, Interval::OpenBelow).unwrap_err();
        assert_eq!(e.to_string(), "d_cutoff_hz should be in (0, 1000], but is 0");
        let e = in_range("arm", 1e-300, 0.05, 5.0, Interval::Closed).unwrap_err();
        assert_eq!(e.to_string(), "arm should be in [0.05, 5], but is 1e-300");
        assert_eq!(short(f64::NAN), "NaN");
        assert_eq!(short(2.5e7), "2.5e7");
    }
}
