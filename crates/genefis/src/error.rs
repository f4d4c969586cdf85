//! Errors of the learner.

use alloc::string::String;
use core::fmt;

/// A refused parameter or input.
#[derive(Debug, Clone, PartialEq)]
pub enum GenefisError {
    /// A hyper-parameter is out of its range: "g should be in (0, 1], but is 1.5".
    Param {
        /// Parameter name.
        name: &'static str,
        /// Allowed range.
        range: String,
        /// Given value.
        value: String,
    },
    /// An input vector of the wrong length.
    Dimension {
        /// Expected number of inputs.
        expected: usize,
        /// Given number.
        got: usize,
    },
    /// A snapshot that does not fit this learner.
    Snapshot(&'static str),
}

impl fmt::Display for GenefisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GenefisError::Param { name, range, value } => write!(f, "{name} should be in {range}, but is {value}"),
            GenefisError::Dimension { expected, got } => write!(f, "expected {expected} inputs, got {got}"),
            GenefisError::Snapshot(why) => write!(f, "snapshot does not fit: {why}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for GenefisError {}
