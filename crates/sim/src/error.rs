//! Error types of the simulator.

use core::fmt;

/// A parameter that failed validation: names the field, its value and the
/// allowed range, in the style "plant.mass should be in (0, inf), but is -1".
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// Dotted path of the offending field, e.g. `plant.mass`.
    pub field: String,
    /// The allowed range, in interval notation.
    pub range: String,
    /// The value that was given, as text.
    pub value: String,
}

impl ParamError {
    /// A new error for `field` (allowed `range`) that was given `value`.
    pub fn new(field: impl Into<String>, range: impl Into<String>, value: impl fmt::Display) -> Self {
        Self { field: field.into(), range: range.into(), value: value.to_string() }
    }

    /// The same error with `prefix.` put in front of the field name.
    pub fn prefixed(mut self, prefix: &str) -> Self {
        self.field = format!("{prefix}.{}", self.field);
        self
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} should be in {}, but is {}", self.field, self.range, self.value)
    }
}

impl std::error::Error for ParamError {}

/// A failure while stepping the simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The state became NaN or infinite (the step is not applied).
    #[error("non-finite plant state at t = {t:.4} s ({what})")]
    NonFinite {
        /// Simulation time of the failed step.
        t: f64,
        /// Which part of the state.
        what: &'static str,
    },
    /// An input (command, wind, step size) was not finite or out of range.
    #[error("invalid input to the plant: {0}")]
    BadInput(&'static str),
}
