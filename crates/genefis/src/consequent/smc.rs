//! [`Smc`]: the G-controller's sliding-mode consequent law with its exact
//! discrete G update.

use super::kernel::{correct, product_dispatch, row, settle, settled, tiny_term, TERMS};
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
///
/// G is kept as `γ H + δ I − Σ_k f_k w_k w_kᵀ`: the matrix H, two scalars
/// that carry the leak, and up to 8 rank-one
/// downdates `w_k` (with their leak factors `f_k`) not yet settled into H.
/// A step then costs one pass over H for `Hψ` and a few products with the
/// kept terms; every `TERMS` steps (and before any structural change) the
/// terms and scalars are settled into H in one pass over its upper
/// triangle. It is the same G as applying each downdate at once; only the
/// rounding differs.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Smc<F> {
    params: SmcParams<F>,
    k1: usize,
    r_max: usize,
    n: usize,
    stride: usize,
    /// The settled matrix H (row stride `stride`), exactly symmetric.
    h: Vec<F>,
    /// The leak's scale of H and its addition to the diagonal since the
    /// last settle.
    gamma: F,
    delta: F,
    /// The kept downdates, entry-major: `w[r * TERMS + k]`.
    w: Vec<F>,
    /// Their leak factors.
    f: Vec<F>,
    /// How many are kept.
    pub(super) count: usize,
    omega: Vec<F>,
    psi: Vec<F>,
    gpsi: Vec<F>,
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
            h: vec![F::ZERO; stride * stride],
            gamma: F::ONE,
            delta: F::ZERO,
            w: vec![F::ZERO; stride * TERMS],
            f: vec![F::ZERO; TERMS],
            count: 0,
            omega: vec![F::ZERO; stride],
            psi: vec![F::ZERO; stride],
            gpsi: vec![F::ZERO; stride],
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

    fn unsettled(&self) -> bool {
        self.count > 0 || self.gamma != F::ONE || self.delta != F::ZERO
    }

    /// `√f_k` of the kept terms (zero for an empty slot).
    fn roots(&self) -> [F; TERMS] {
        let mut r = [F::ZERO; TERMS];
        for (r, &f) in r.iter_mut().zip(&self.f) {
            *r = f.sqrt();
        }
        r
    }

    /// Row `r` of the kept terms scaled by `√f_k`.
    fn scaled_row(&self, r: usize, roots: &[F; TERMS]) -> [F; TERMS] {
        let mut u = *row(&self.w, r);
        for (u, &q) in u.iter_mut().zip(roots) {
            *u *= q;
        }
        u
    }

    /// Settle the kept downdates and the leak into H now (before a
    /// structural change or a direct write to G, and when every slot for
    /// a term is taken). Every slot is empty after it: terms and factors
    /// zero.
    pub(super) fn settle(&mut self) {
        if !self.unsettled() {
            return;
        }
        let (s, n) = (self.stride, self.dim());
        let roots = self.roots();
        for r in 0..n {
            let u = self.scaled_row(r, &roots);
            self.w[r * TERMS..(r + 1) * TERMS].copy_from_slice(&u);
        }
        settle(&mut self.h, s, n, &self.w, self.gamma, self.delta);
        self.clear_terms();
    }

    fn clear_terms(&mut self) {
        self.w.iter_mut().for_each(|x| *x = F::ZERO);
        self.f.iter_mut().for_each(|x| *x = F::ZERO);
        self.count = 0;
        self.gamma = F::ONE;
        self.delta = F::ZERO;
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
            self.h[r * self.stride + c] = v;
            self.h[c * self.stride + r] = v;
        }
    }

    /// Dimension of G now, `(k+1) R`.
    pub fn dim(&self) -> usize {
        self.n * self.k1
    }

    /// Entry `(r, c)` of G (the number a settle would write there).
    pub fn g(&self, r: usize, c: usize) -> F {
        let x = self.h[r * self.stride + c];
        if !self.unsettled() {
            return x;
        }
        let roots = self.roots();
        let (ur, uc) = (self.scaled_row(r, &roots), self.scaled_row(c, &roots));
        settled(x, &ur, &uc, self.gamma, self.delta, r == c)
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

    /// G back to `g0 I`, nothing kept aside.
    fn reset_gain(&mut self) {
        self.clear_terms();
        let n = self.dim();
        for r in 0..n {
            for c in 0..n {
                self.h[r * self.stride + c] = if r == c { self.params.g0 } else { F::ZERO };
            }
        }
    }

    /// Set every consequent to zero and G back to `g0 I` (rules kept).
    pub fn reset_weights(&mut self) {
        self.reset_gain();
        let n = self.dim();
        self.omega[..n].iter_mut().for_each(|x| *x = F::ZERO);
    }
}

impl<F: Real> Consequent<F> for Smc<F> {
    fn shape_ok(&self) -> bool {
        let s = self.stride;
        self.k1 >= 2
            && self.n <= self.r_max
            && super::size(self.k1, self.r_max, 1) == Some(s)
            && super::size(s, s, 1) == Some(self.h.len())
            && super::size(s, TERMS, 1) == Some(self.w.len())
            && self.f.len() == TERMS
            && self.count <= TERMS
            && [self.omega.len(), self.psi.len(), self.gpsi.len()].iter().all(|&l| l == s)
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
                self.h[r * s + c] = v;
                self.h[c * s + r] = v;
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
                self.h[rr * s + cc] = self.h[r * s + c];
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
                    v[j] = self.h[(bi * k1 + j) * s + c];
                }
                remap_consequent(&mut v[..k1], a, b);
                for j in 0..k1 {
                    self.h[(bi * k1 + j) * s + c] = v[j];
                }
            }
        }
        for r in 0..n {
            for bi in 0..self.n {
                remap_consequent(&mut self.h[r * s + bi * k1..r * s + (bi + 1) * k1], a, b);
            }
        }
    }

    fn heap_bytes(&self) -> usize {
        core::mem::size_of::<F>()
            * (self.h.capacity()
                + self.omega.capacity()
                + self.psi.capacity()
                + self.gpsi.capacity()
                + self.w.capacity()
                + self.f.capacity())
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
        if self.count == TERMS {
            self.settle();
        }
        // Gψ = γ Hψ + δ ψ − Σ_k f_k w_k (w_kᵀ ψ).
        product_dispatch(&self.h, s, &self.psi[..n], &mut self.gpsi[..n]);
        let mut q = correct(&self.w, &self.f, self.count, &self.psi[..n], self.gamma, self.delta, &mut self.gpsi[..n]);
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
        // G ← G − v vᵀ with v = sqrt(c) Gψ, kept as a term (its products
        // v_r v_c are the same number as v_c v_r, so G stays exactly
        // symmetric when it is settled); then the leak on everything.
        let sc = c.sqrt();
        let tiny = tiny_term::<F>();
        let slot = self.count;
        for (r, &v) in self.gpsi[..n].iter().enumerate() {
            let v = v * sc;
            // Products of two entries below 1e-19 would be subnormal in f32.
            self.w[r * TERMS + slot] = if v.abs() < tiny { F::ZERO } else { v };
        }
        self.f[slot] = F::ONE;
        self.count += 1;
        let b = (dt * self.params.leak).min(F::ONE);
        let keep = F::ONE - b;
        self.gamma = keep * self.gamma;
        self.delta = keep * self.delta + b * self.params.g0;
        for f in &mut self.f[..self.count] {
            *f = keep * *f;
        }
    }
}
