//! Error types of the simulator.

pub use hexafly_param::ParamError;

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
