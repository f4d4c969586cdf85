//! # genefis
//!
//! The evolving Takagi–Sugeno fuzzy system of the G-controller paper
//! (GENEFIS; each mechanism, whether it is the paper's or ours, and why, in
//! the repository's `docs/learner.md`): multivariate Gaussian rules with full covariance, a rule base
//! that starts empty, GART+ (Bayesian ART) winner selection with a bounded
//! recursive-covariance premise update, and a pluggable consequent learner
//! ([`Fwgrls`] for regression, [`Smc`] for the G-controller). By default a
//! rule is added when the error trigger fires and the sample is novel, every
//! covariance has a floor (the resolution), the base merges or replaces a
//! rule at R_max, rules are pruned by their share of the data since birth,
//! and online input ranges re-map the model exactly; the paper's datum
//! significance and extended-rule-significance pruning are options
//! ([`GenefisParams::paper_literal`]).
//!
//! `no_std` with `alloc`: every buffer is sized at construction from `k`
//! inputs and `R_max` rules; learning and predicting allocate nothing.
//! Generic over [`Real`] (`f32` or `f64`), with `libm` for the same bits on
//! every platform.

#![no_std]
#![warn(missing_docs)]
// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]
// `!(x > y)` is deliberate: it is true for NaN too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

mod algorithm;
mod consequent;
mod error;
mod hyperparams;
#[cfg(feature = "test-hooks")]
#[doc(hidden)]
pub mod linalg;
#[cfg(not(feature = "test-hooks"))]
mod linalg;
mod linear;
mod real;
mod regressor;
mod relevance;
mod rules;

pub use algorithm::{Counts, Genefis, StepInfo};
pub use consequent::{Consequent, Fwgrls, FwgrlsParams, Smc, SmcParams};
pub use error::{GenefisError, ParamError};
pub use hyperparams::{GenefisParams, GenefisValidParams, Growth, Pruning};
pub use linear::Linear;
pub use real::Real;
pub use regressor::{
    Regressor, Scaling, CHALLENGE_MAX, CHALLENGE_WINDOW, REFIT_CHANGE_CLIP, REFIT_CHANGE_FAST, REFIT_CHANGE_SLOW,
    REFIT_SAMPLES_PER_PARAMETER, REFIT_SELECT_WINDOW, STACK_WINDOW,
};
pub use relevance::{RELEVANCE_BLOCK, RELEVANCE_BLOCKS, RELEVANCE_FLOOR, RELEVANCE_FULL, RELEVANCE_GATE, RELEVANCE_Z};
pub use rules::RuleBase;

/// The largest magnitude of a target or input the regressor learns from:
/// beyond it (about the square root of `f64::MAX` over 1e4) the squares of
/// least squares overflow and every later prediction would be NaN.
pub const MAX_MAGNITUDE: f64 = 1e150;
