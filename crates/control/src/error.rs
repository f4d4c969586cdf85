//! Errors of the controllers: a refused parameter, or the rule base's own
//! refusal of its parameters.

use alloc::string::String;
use core::fmt;
use genefis::GenefisError;

/// Why a controller could not be built or changed.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlError {
    /// A parameter outside its range: "kp should be in [0, 1000], but is -1".
    Param {
        /// Parameter name.
        name: &'static str,
        /// Allowed range.
        range: String,
        /// Given value.
        value: String,
    },
    /// The G-controller's rule base refused its parameters.
    RuleBase(GenefisError),
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::Param { name, range, value } => write!(f, "{name} should be in {range}, but is {value}"),
            ControlError::RuleBase(e) => write!(f, "{e}"),
        }
    }
}

impl From<GenefisError> for ControlError {
    fn from(e: GenefisError) -> Self {
        ControlError::RuleBase(e)
    }
}

impl core::error::Error for ControlError {}
