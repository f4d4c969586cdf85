//! Linear least squares learned online: the model a rule base has to beat
//! to pay for itself, and the regressor's fallback where it does not
//! ([`crate::Regressor`]'s linear stack).

use crate::linalg::{remap_consequent, remap_information};
use crate::real::Real;
use alloc::vec;
use alloc::vec::Vec;

/// Recursive least squares on `[1, x]` from a flat prior `P = 1e5 I` (no
/// forgetting: on a stationary stream it is the batch fit of every sample
/// so far, up to the prior). Its buffers are sized once; a sample
/// allocates nothing.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Linear<F> {
    /// `P`, row-major `(k + 1)²`.
    p: Vec<F>,
    w: Vec<F>,
    xe: Vec<F>,
    px: Vec<F>,
}

/// The prior variance of every coefficient.
const PRIOR: f64 = 1e5;

impl<F: Real> Linear<F> {
    /// An empty fit of `k` inputs (and an intercept).
    pub fn new(k: usize) -> Self {
        let n = k + 1;
        let mut p = vec![F::ZERO; n * n];
        p.iter_mut().step_by(n + 1).for_each(|d| *d = F::from_f64(PRIOR));
        Self { p, w: vec![F::ZERO; n], xe: vec![F::ZERO; n], px: vec![F::ZERO; n] }
    }

    /// Whether the buffers fit `k` inputs (a decoded snapshot is checked
    /// with it).
    pub fn fits(&self, k: usize) -> bool {
        let n = k + 1;
        self.w.len() == n && self.xe.len() == n && self.px.len() == n && self.p.len() == n * n
    }

    /// The prediction at `x` (`k` values; a non-finite one is read as 0,
    /// as the rule base reads it).
    pub fn predict(&self, x: &[F]) -> F {
        let mut acc = self.w[0];
        for (&w, &v) in self.w[1..].iter().zip(x) {
            acc += w * finite_or_zero(v);
        }
        acc
    }

    /// Predict `x`, then learn `(x, y)`; returns the prediction made before.
    /// A sample that would make the fit non-finite is skipped.
    pub fn learn_one(&mut self, x: &[F], y: F) -> F {
        let n = self.w.len();
        let before = self.predict(x);
        self.xe[0] = F::ONE;
        self.xe[1..].iter_mut().zip(x).for_each(|(a, &b)| *a = finite_or_zero(b));
        let mut den = F::ONE;
        for (r, row) in self.p.chunks_exact(n).enumerate() {
            let mut acc = F::ZERO;
            for (&a, &b) in row.iter().zip(&self.xe) {
                acc += a * b;
            }
            self.px[r] = acc;
            den += self.xe[r] * acc;
        }
        let e = y - before;
        if !(den.is_finite() && den > F::ZERO && e.is_finite()) {
            return before;
        }
        if !self.w.iter().zip(&self.px).all(|(&w, &px)| (w + px * (e / den)).is_finite()) {
            return before;
        }
        for (w, &px) in self.w.iter_mut().zip(&self.px) {
            *w += px * (e / den);
        }
        for (r, row) in self.p.chunks_exact_mut(n).enumerate() {
            let pr = self.px[r] / den;
            for (a, &pc) in row.iter_mut().zip(&self.px) {
                *a -= pr * pc;
            }
        }
        before
    }

    /// Re-map to inputs `x' = a∘x + b` (every `a_j > 0`): the fit predicts
    /// the same at the mapped input, and its `P` is that of the same data in
    /// the new coordinates.
    pub fn rescale(&mut self, a: &[F], b: &[F]) {
        let n = self.w.len();
        remap_consequent(&mut self.w, a, b);
        remap_information(&mut self.p, n, a, b);
    }

    /// Keep the fit as a prior worth `m` of the `n` samples it has learned
    /// (`P ← P n / m`, when `n > m`): after a change of the function the
    /// fit then follows the new samples.
    pub fn forget(&mut self, n: f64, m: f64) {
        if n > m && m > 0.0 {
            let f = F::from_f64(n / m);
            self.p.iter_mut().for_each(|x| *x *= f);
        }
    }

    /// The coefficients `[w0, w1..wk]`.
    pub fn weights(&self) -> &[F] {
        &self.w
    }
}

fn finite_or_zero<F: Real>(v: F) -> F {
    if v.is_finite() {
        v
    } else {
        F::ZERO
    }
}
