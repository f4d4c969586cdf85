//! Consequent learners behind one small trait: [`Fwgrls`] (GENEFIS's fuzzily
//! weighted generalised RLS, for regression) and [`Smc`] (the G-controller's
//! sliding-mode law with its exact discrete G update).

/// The size accessors of a learner that keeps `n` rules of `k1 = k + 1`
/// weights, at most `r_max`.
macro_rules! dims {
    () => {
        fn rules(&self) -> usize {
            self.n
        }
        fn capacity(&self) -> usize {
            self.r_max
        }
        fn inputs(&self) -> usize {
            self.k1 - 1
        }
    };
}
use dims;

mod fwgrls;
mod kernel;
mod smc;

pub use fwgrls::{Fwgrls, FwgrlsParams};
pub use smc::{Smc, SmcParams};

use crate::real::Real;

/// Learns the consequents `w_i ∈ R^{k+1}` of the rules; the rule base tells
/// it when rules are added or removed.
pub trait Consequent<F: Real> {
    /// Rules it holds now.
    fn rules(&self) -> usize;
    /// Most rules it can hold.
    fn capacity(&self) -> usize;
    /// Number of inputs k (consequents have k + 1 entries).
    fn inputs(&self) -> usize;
    /// Append a rule; its consequent starts as a copy of rule `like`'s (or zero).
    fn add_rule(&mut self, like: Option<usize>);
    /// Remove rule `i` (its block of every vector and matrix).
    fn remove_rule(&mut self, i: usize);
    /// Consequent of rule `i`, as the output uses it.
    fn weights(&self, i: usize) -> &[F];
    /// Rule `i`'s own consequent, as its learner keeps it (the same as
    /// [`Consequent::weights`] unless the output uses jointly fitted ones,
    /// see [`Fwgrls::set_global`]). The structure reads these.
    fn local_weights(&self, i: usize) -> &[F] {
        self.weights(i)
    }
    /// Bytes of heap storage held (fixed at construction).
    fn heap_bytes(&self) -> usize;
    /// One learning step with normalised firing `lambda` (length R), extended
    /// input `x_e = [1, Z]` and the learner's signal (the target for
    /// regression, the sliding variable σ for the controller).
    fn update(&mut self, lambda: &[F], x_e: &[F], signal: F);
    /// Merge rule `drop` into rule `keep` (`a`, `b`: the two rules'
    /// supports, for a weighted combination), then remove `drop`.
    fn merge_rules(&mut self, keep: usize, drop: usize, a: F, b: F);
    /// Re-express every consequent (and the learner's matrices) for inputs
    /// mapped as `z' = a∘z + b`, so that each rule predicts the same.
    fn rescale(&mut self, a: &[F], b: &[F]);
    /// How many rules had their consequent memory shortened on a detected
    /// change (0 for a learner that does not detect change).
    fn drift_resets(&self) -> u64 {
        0
    }
    /// Whether every buffer has the length its k and R_max give and at most
    /// R_max rules are held (a decoded snapshot is checked with it before
    /// use).
    fn shape_ok(&self) -> bool;
}

/// `a · b · c` without overflow, or `None`.
pub(crate) fn size(a: usize, b: usize, c: usize) -> Option<usize> {
    a.checked_mul(b)?.checked_mul(c)
}

#[cfg(test)]
mod tests;
