//! Errors of the learner.

use core::fmt;
pub use hexafly_param::ParamError;

/// A refused parameter or input.
#[derive(Debug, Clone, PartialEq)]
pub enum GenefisError {
    /// A hyper-parameter is out of its range: "g should be in (0, 1], but is 1.5".
    Param(ParamError),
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
            GenefisError::Param(e) => write!(f, "{e}"),
            GenefisError::Dimension { expected, got } => write!(f, "expected {expected} inputs, got {got}"),
            GenefisError::Snapshot(why) => write!(f, "snapshot does not fit: {why}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for GenefisError {}
