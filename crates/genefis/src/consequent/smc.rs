//! [`Smc`]: the G-controller's sliding-mode consequent law with its exact
//! discrete G update.

use super::kernel::{pass_dispatch, pending_entry};
use super::Consequent;
use crate::linalg::remap_consequent;
use crate::real::Real;
use alloc::vec;
use alloc::vec::Vec;

/// Parameters of [`Smc`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SmcParams<F> {
    /// Sample time dt of the discrete law, s.
    pub dt: F,
    /// Initial G block of a new rule: `g0 · I` (default 0.01).
    pub g0: F,
    /// Bound on every consequent entry (projection; default 100).
    pub weight_limit: F,
    /// Leak β of G towards `g0 I`, 1/s: `Ġ = −GψψᵀG + β (g0 I − G)`
    /// (exponential resetting, as in Salgado, Goodwin and Middleton's
    /// EFRA). With β > 0, G stays between a positive floor and `g0` in
    /// every direction, so learning never stops; 0 is the paper's law, whose
    /// G decays like 1/t (default 0).
    pub leak: F,
}

impl<F: Real> Default for SmcParams<F> {
    fn default() -> Self {
        Self { dt: F::from_f64(0.01), g0: F::from_f64(0.01), weight_limit: F::from_f64(100.0), leak: F::ZERO }
    }
}

/// The sliding-mode consequent law `ω̇ = −G ψ σ`, `Ġ = −G ψ ψᵀ G`,
/// discretised exactly over a sample: `G ← G − dt (Gψ)(Gψ)ᵀ / (1 + dt ψᵀGψ)`,
/// then `ω ← ω − dt G ψ σ` with the updated G, then the leak
/// `G ← (1 − dt β) G + dt β g0 I` when [`SmcParams::leak`] is set (a convex
/// combination of two positive definite matrices: G stays symmetric
/// positive definite). G is global, `(k+1)R × (k+1)R`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Smc<F> {
    params: SmcParams<F>,
    k1: usize,
    r_max: usize,
    n: usize,
    stride: usize,
    g: Vec<F>,
    omega: Vec<F>,
    psi: Vec<F>,
    gpsi: Vec<F>,
    /// The last step's downdate `G ← G − v vᵀ`, kept as `v` and applied in
    /// the same pass over G as the next step's `Gψ` (one pass instead of
    /// two; every entry gets the same operations in the same order, so the
    /// numbers are those of applying it at once).
    pend: Vec<F>,
    pending: bool,
    /// The leak of the pending step, `G ← keep (G − v vᵀ) + add I`.
    keep: F,
    add: F,
    resets: u32,
}

impl<F: Real> Smc<F> {
    /// Storage for `r_max` rules of `k` inputs.
    pub fn new(k: usize, r_max: usize, params: SmcParams<F>) -> Self {
        let k1 = k + 1;
        let stride = k1 * r_max;
        Self {
            params,
            k1,
            r_max,
            n: 0,
            stride,
            g: vec![F::ZERO; stride * stride],
            omega: vec![F::ZERO; stride],
            psi: vec![F::ZERO; stride],
            gpsi: vec![F::ZERO; stride],
            pend: vec![F::ZERO; stride],
            pending: false,
            keep: F::ONE,
            add: F::ZERO,
            resets: 0,
        }
    }

    /// The sample time of the next updates (a controller running at a
    /// varying rate sets the actual dt before each step); a non-finite or
    /// non-positive value is ignored.
    pub fn set_dt(&mut self, dt: F) {
        if dt.is_finite() && dt > F::ZERO {
            self.params.dt = dt;
        }
    }

    /// Apply a deferred downdate now (before a structural change or a
    /// direct write to G).
    pub(super) fn settle(&mut self) {
        if !self.pending {
            return;
        }
        self.pending = false;
        let (s, n) = (self.stride, self.dim());
        let (keep, add) = (self.keep, self.add);
        for r in 0..n {
            let a = self.pend[r];
            let row = &mut self.g[r * s..r * s + n];
            for (x, &b) in row.iter_mut().zip(&self.pend[..n]) {
                *x = pending_entry(*x, a, b, keep);
            }
            row[r] += add;
        }
    }

    /// Overwrite rule `i`'s consequent (expert knowledge, tests).
    pub fn set_weights(&mut self, i: usize, w: &[F]) {
        if i < self.n && w.len() == self.k1 {
            self.omega[i * self.k1..(i + 1) * self.k1].copy_from_slice(w);
        }
    }

    /// Set entry `(r, c)` and `(c, r)` of G (tests of the structural updates).
    pub fn set_g(&mut self, r: usize, c: usize, v: F) {
        self.settle();
        let n = self.dim();
        if r < n && c < n {
            self.g[r * self.stride + c] = v;
            self.g[c * self.stride + r] = v;
        }
    }

    /// Dimension of G now, `(k+1) R`.
    pub fn dim(&self) -> usize {
        self.n * self.k1
    }

    /// Entry `(r, c)` of G.
    pub fn g(&self, r: usize, c: usize) -> F {
        let x = self.g[r * self.stride + c];
        if self.pending {
            let d = pending_entry(x, self.pend[r], self.pend[c], self.keep);
            if r == c {
                d + self.add
            } else {
                d
            }
        } else {
            x
        }
    }

    /// The stacked consequents ω (length `(k+1) R`).
    pub fn omega(&self) -> &[F] {
        &self.omega[..self.dim()]
    }

    /// The parameters.
    pub fn params(&self) -> &SmcParams<F> {
        &self.params
    }

    /// How often G had lost positive definiteness to rounding and was reset.
    pub fn resets(&self) -> u32 {
        self.resets
    }

    fn reset_gain(&mut self) {
        self.pending = false;
        let n = self.dim();
        for r in 0..n {
            for c in 0..n {
                self.g[r * self.stride + c] = if r == c { self.params.g0 } else { F::ZERO };
            }
        }
    }

    /// Set every consequent to zero and G back to `g0 I` (rules kept).
    pub fn reset_weights(&mut self) {
        self.pending = false;
        let n = self.dim();
        for r in 0..n {
            for c in 0..n {
                self.g[r * self.stride + c] = if r == c { self.params.g0 } else { F::ZERO };
            }
            self.omega[r] = F::ZERO;
        }
    }
}

impl<F: Real> Consequent<F> for Smc<F> {
    fn shape_ok(&self) -> bool {
        let s = self.stride;
        self.k1 >= 2
            && self.n <= self.r_max
            && super::size(self.k1, self.r_max, 1) == Some(s)
            && super::size(s, s, 1) == Some(self.g.len())
            && [self.omega.len(), self.psi.len(), self.gpsi.len(), self.pend.len()].iter().all(|&l| l == s)
    }

    super::dims!();

    fn add_rule(&mut self, like: Option<usize>) {
        if self.n >= self.r_max {
            return;
        }
        self.settle();
        let (k1, s) = (self.k1, self.stride);
        let old = self.dim();
        let new = old + k1;
        for r in 0..new {
            for c in old..new {
                let v = if r == c { self.params.g0 } else { F::ZERO };
                self.g[r * s + c] = v;
                self.g[c * s + r] = v;
            }
        }
        match like {
            Some(l) if l < self.n => self.omega.copy_within(l * k1..(l + 1) * k1, old),
            _ => self.omega[old..new].iter_mut().for_each(|x| *x = F::ZERO),
        }
        self.n += 1;
    }

    fn remove_rule(&mut self, i: usize) {
        if i >= self.n {
            return;
        }
        self.settle();
        let (k1, s, n) = (self.k1, self.stride, self.dim());
        let (lo, hi) = (i * k1, (i + 1) * k1);
        let keep = |x: usize| x < lo || x >= hi;
        for (rr, r) in (0..n).filter(|&r| keep(r)).enumerate() {
            for (cc, c) in (0..n).filter(|&c| keep(c)).enumerate() {
                self.g[rr * s + cc] = self.g[r * s + c];
            }
        }
        self.omega.copy_within(hi..n, lo);
        self.n -= 1;
    }

    fn weights(&self, i: usize) -> &[F] {
        &self.omega[i * self.k1..(i + 1) * self.k1]
    }

    /// The support-weighted mean of the two consequents; `drop`'s block of
    /// G is removed (a principal sub-matrix stays positive definite).
    fn merge_rules(&mut self, keep: usize, drop: usize, a: F, b: F) {
        if keep >= self.n || drop >= self.n || keep == drop {
            return;
        }
        let k1 = self.k1;
        let s = a + b;
        for j in 0..k1 {
            self.omega[keep * k1 + j] = (a * self.omega[keep * k1 + j] + b * self.omega[drop * k1 + j]) / s;
        }
        self.remove_rule(drop);
    }

    /// `ω_i ← M⁻ᵀ ω_i` per rule and `G ← D G Dᵀ` with `D = blockdiag(M⁻ᵀ)`.
    fn rescale(&mut self, a: &[F], b: &[F]) {
        self.settle();
        let (k1, s, n) = (self.k1, self.stride, self.dim());
        for i in 0..self.n {
            remap_consequent(&mut self.omega[i * k1..(i + 1) * k1], a, b);
        }
        // Off-diagonal blocks: M⁻ᵀ on the columns of each block row, then on
        // the rows of each block column; the same vector map as the ω.
        for c in 0..n {
            for bi in 0..self.n {
                let mut v = [F::ZERO; 65];
                for j in 0..k1 {
                    v[j] = self.g[(bi * k1 + j) * s + c];
                }
                remap_consequent(&mut v[..k1], a, b);
                for j in 0..k1 {
                    self.g[(bi * k1 + j) * s + c] = v[j];
                }
            }
        }
        for r in 0..n {
            for bi in 0..self.n {
                remap_consequent(&mut self.g[r * s + bi * k1..r * s + (bi + 1) * k1], a, b);
            }
        }
    }

    fn heap_bytes(&self) -> usize {
        core::mem::size_of::<F>()
            * (self.g.capacity()
                + self.omega.capacity()
                + self.psi.capacity()
                + self.gpsi.capacity()
                + self.pend.capacity())
    }

    fn update(&mut self, lambda: &[F], x_e: &[F], sigma: F) {
        let (k1, s, n) = (self.k1, self.stride, self.dim());
        if n == 0 {
            return;
        }
        for (i, &li) in lambda.iter().enumerate().take(self.n) {
            for j in 0..k1 {
                // Flush what would make subnormal products (slow, and no effect).
                let v = li * x_e[j];
                self.psi[i * k1 + j] = if v.abs() < F::TINY_PSI { F::ZERO } else { v };
            }
        }
        let pending = core::mem::replace(&mut self.pending, false);
        let pend = if pending { Some((&self.pend[..n], self.keep, self.add)) } else { None };
        let mut q = pass_dispatch(&mut self.g, s, &self.psi[..n], pend, &mut self.gpsi[..n]);
        let dt = self.params.dt;
        if !self.psi[..n].iter().all(|x| x.is_finite()) || !sigma.is_finite() {
            return;
        }
        if !(q > F::ZERO) && self.psi[..n].iter().any(|&x| x != F::ZERO) {
            // ψᵀGψ ≤ 0 for ψ ≠ 0: rounding has made G indefinite (seen in
            // f32 after many downdates). Reset G to g0 I and redo Gψ.
            self.resets += 1;
            self.reset_gain();
            q = F::ZERO;
            for r in 0..n {
                self.gpsi[r] = self.params.g0 * self.psi[r];
                q += self.psi[r] * self.gpsi[r];
            }
        }
        if !(q > F::ZERO) || !q.is_finite() {
            return;
        }
        let c = dt / (F::ONE + dt * q);
        // ω ← ω − dt σ G_new ψ, with G_new ψ = Gψ / (1 + dt ψᵀGψ).
        let step = c * sigma;
        let lim = self.params.weight_limit;
        for r in 0..n {
            self.omega[r] = (self.omega[r] - step * self.gpsi[r]).clamp(-lim, lim);
        }
        // G ← G − v vᵀ with v = sqrt(c) Gψ: the product v_r v_c is the same
        // number as v_c v_r, so G stays exactly symmetric. Deferred to the
        // next pass over G (see `pend`).
        let sc = c.sqrt();
        let tiny = F::from_f64(1e-19);
        for (p, &v) in self.pend[..n].iter_mut().zip(&self.gpsi[..n]) {
            let v = v * sc;
            // Products of two entries below 1e-19 would be subnormal in f32.
            *p = if v.abs() < tiny { F::ZERO } else { v };
        }
        let b = (dt * self.params.leak).min(F::ONE);
        self.keep = F::ONE - b;
        self.add = b * self.params.g0;
        self.pending = true;
    }
}
