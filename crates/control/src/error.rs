//! Errors of the controllers: a refused parameter, or the rule base's own
//! refusal of its parameters.

use core::fmt;
use genefis::GenefisError;
use hexafly_param::ParamError;

/// Why a controller could not be built or changed.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlError {
    /// A parameter outside its range: "kp should be in [0, 1000], but is -1".
    Param(ParamError),
    /// The G-controller's rule base refused its parameters.
    RuleBase(GenefisError),
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::Param(e) => write!(f, "{e}"),
            ControlError::RuleBase(e) => write!(f, "{e}"),
        }
    }
}

impl From<ParamError> for ControlError {
    fn from(e: ParamError) -> Self {
        ControlError::Param(e)
    }
}

impl From<GenefisError> for ControlError {
    fn from(e: GenefisError) -> Self {
        ControlError::RuleBase(e)
    }
}

impl core::error::Error for ControlError {}
