//! [`Fwgrls`]: GENEFIS's fuzzily weighted generalised recursive least
//! squares with its per-rule change detector.

use super::Consequent;
use crate::linalg::{invert_spd, log_det_spd, remap_consequent, remap_information};
use crate::real::Real;
use alloc::vec;
use alloc::vec::Vec;

/// Parameters of [`Fwgrls`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct FwgrlsParams<F> {
    /// Initial Ψ of a new rule: `psi0 · I` (default 1e5).
    pub psi0: F,
    /// Weight decay ς of the family's FWGRLS (default 0: a decay is a
    /// permanent ridge penalty of strength `n ς`, not forgetting).
    pub decay: F,
    /// Firing below which a rule's update is skipped (default 1e-6).
    pub min_firing: F,
    /// Exponential forgetting factor of each rule's least squares, in
    /// (0, 1] per update (default 1: no forgetting; an explicit option for
    /// streams that drift all the time).
    pub forgetting: F,
    /// Change detection: a rule whose recent squared residual (an average
    /// over `drift_fast` of its effective samples) exceeds `drift_ratio`
    /// times its long-run one (over `drift_slow`) has seen its function
    /// change; its least squares then keep the old fit only as a prior
    /// worth `drift_memory` effective samples. 0 turns it off (default 3).
    pub drift_ratio: F,
    /// Short window of the change detector, effective samples (default 16).
    pub drift_fast: F,
    /// Long window of the change detector, effective samples (default 256).
    pub drift_slow: F,
    /// What the old fit is worth after a detected change, effective samples (default 2).
    pub drift_memory: F,
}

impl<F: Real> Default for FwgrlsParams<F> {
    fn default() -> Self {
        Self {
            psi0: F::from_f64(1e5),
            decay: F::ZERO,
            min_firing: F::from_f64(1e-6),
            forgetting: F::ONE,
            drift_ratio: F::from_f64(3.0),
            drift_fast: F::from_f64(16.0),
            drift_slow: F::from_f64(256.0),
            drift_memory: F::from_f64(2.0),
        }
    }
}

impl<F: Real> FwgrlsParams<F> {
    /// The family's FWGRLS as printed: weight decay ς = 1e-3, no change detection.
    pub fn paper_literal() -> Self {
        Self { decay: F::from_f64(1e-3), drift_ratio: F::ZERO, ..Self::default() }
    }

    /// Validate: `psi0 > 0`, `decay ≥ 0`, `min_firing ∈ [0, 1)`,
    /// `forgetting ∈ (0, 1]`, `drift_ratio = 0` or `> 1`, windows ≥ 1,
    /// `drift_memory > 0`.
    pub fn check(&self) -> Result<(), crate::GenefisError> {
        let bad = |name: &'static str, range: &str, v: F| {
            crate::GenefisError::Param(crate::ParamError::new(name, range, v.to_f64()))
        };
        let fin = |v: F| v.is_finite();
        if !(fin(self.psi0) && self.psi0 > F::ZERO) {
            return Err(bad("psi0", "(0, inf)", self.psi0));
        }
        if !(fin(self.decay) && self.decay >= F::ZERO) {
            return Err(bad("decay", "[0, inf)", self.decay));
        }
        if !(self.min_firing >= F::ZERO && self.min_firing < F::ONE) {
            return Err(bad("min_firing", "[0, 1)", self.min_firing));
        }
        if !(self.forgetting > F::ZERO && self.forgetting <= F::ONE) {
            return Err(bad("forgetting", "(0, 1]", self.forgetting));
        }
        if !(fin(self.drift_ratio) && (self.drift_ratio == F::ZERO || self.drift_ratio > F::ONE)) {
            return Err(bad("drift_ratio", "0 (off) or (1, inf)", self.drift_ratio));
        }
        for (name, v) in [("drift_fast", self.drift_fast), ("drift_slow", self.drift_slow)] {
            if !(fin(v) && v >= F::ONE) {
                return Err(bad(name, "[1, inf)", v));
            }
        }
        if !(fin(self.drift_memory) && self.drift_memory > F::ZERO) {
            return Err(bad("drift_memory", "(0, inf)", self.drift_memory));
        }
        Ok(())
    }
}

/// Per-rule state of the change detector.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Residuals<F> {
    /// Short average of the squared local residual.
    fast: F,
    /// Long average.
    slow: F,
    /// Effective samples (Σ λ) since birth or the last detected change.
    weight: F,
}

/// Fuzzily weighted generalised recursive least squares, per rule:
/// `K = Ψ x_eᵀ / (β λ⁻¹ + x_e Ψ x_eᵀ)`, `Ψ ← (Ψ − K x_e Ψ) / β`,
/// `w ← w + K (y − x_e w)` with forgetting factor β (1 by default: each
/// rule's weights converge to its firing-weighted least-squares fit). The
/// family's weight decay `−ς λ_i Ψ w` is an option (ς = 0 by default),
/// applied in its implicit form `w ← (I + ς λ_i Ψ)⁻¹ w` whenever
/// `ς λ_i tr Ψ ≥ 1e-3` (the explicit form multiplies `w` by
/// `1 − ς·1e5 = −99` in directions not yet excited). A per-rule change
/// detector (see [`FwgrlsParams::drift_ratio`]) shortens a rule's memory when
/// its residuals jump.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Fwgrls<F> {
    params: FwgrlsParams<F>,
    k1: usize,
    r_max: usize,
    n: usize,
    psi: Vec<F>,
    w: Vec<F>,
    res: Vec<Residuals<F>>,
    resets: u64,
    px: Vec<F>,
    work: Vec<F>,
    /// Consequents fitted jointly by [`crate::Regressor::with_global_refit`]
    /// (`r_max (k + 1)` entries once one is installed, none before),
    /// carried through every structural change; the output uses them when
    /// there are any.
    #[cfg_attr(feature = "serde", serde(default = "Vec::new"))]
    global: Vec<F>,
}

impl<F: Real> Fwgrls<F> {
    /// Install jointly fitted consequents for the current rules (`R (k + 1)`
    /// entries, rule after rule): the output uses them, and each rule keeps
    /// its own least squares for learning. Refused (`false`, nothing
    /// changed) when the length does not fit or an entry is not finite.
    pub fn set_global(&mut self, w: &[F]) -> bool {
        let k1 = self.k1;
        if w.len() != self.n * k1 || !w.iter().all(|v| v.is_finite()) {
            return false;
        }
        if self.global.len() != self.r_max * k1 {
            // Within the storage a cleared one left (no allocation after the first).
            self.global.clear();
            self.global.resize(self.r_max * k1, F::ZERO);
        }
        self.global[..w.len()].copy_from_slice(w);
        true
    }

    /// Drop the jointly fitted consequents: the output uses the rules' own
    /// again (after a detected change of the function).
    pub fn clear_global(&mut self) {
        self.global.clear();
    }

    /// Whether the output uses jointly fitted consequents.
    pub fn global_active(&self) -> bool {
        !self.global.is_empty()
    }

    /// Rule `i`'s fitted consequent becomes its own (a new or merged rule).
    fn adopt_own(&mut self, i: usize) {
        if self.global_active() {
            let r = i * self.k1..(i + 1) * self.k1;
            self.global[r.clone()].copy_from_slice(&self.w[r]);
        }
    }
    /// Storage for `r_max` rules of `k` inputs.
    pub fn new(k: usize, r_max: usize, params: FwgrlsParams<F>) -> Self {
        let k1 = k + 1;
        Self {
            params,
            k1,
            r_max,
            n: 0,
            psi: vec![F::ZERO; r_max * k1 * k1],
            w: vec![F::ZERO; r_max * k1],
            res: vec![Residuals::default(); r_max],
            resets: 0,
            px: vec![F::ZERO; k1],
            work: vec![F::ZERO; 4 * k1 * k1],
            global: Vec::new(),
        }
    }

    /// No rules again, as [`Fwgrls::new`] made it, in the same storage.
    pub fn clear(&mut self) {
        self.n = 0;
        for v in [&mut self.psi, &mut self.w, &mut self.px, &mut self.work] {
            v.fill(F::ZERO);
        }
        self.res.fill(Residuals::default());
        self.resets = 0;
        self.global.clear();
    }

    /// The parameters.
    pub fn params(&self) -> &FwgrlsParams<F> {
        &self.params
    }

    /// The change detector of rule `i` after a residual `e2` at firing `li`;
    /// returns whether the rule's function changed.
    fn detect(&mut self, i: usize, li: F, e2: F) -> bool {
        let p = self.params;
        let r = &mut self.res[i];
        // Running means (weight λ / Σλ) until the windows are full, then
        // exponential (weight λ / window).
        r.weight = r.weight * p.forgetting + li;
        r.fast += li / r.weight.min(p.drift_fast) * (e2 - r.fast);
        // The long-run reference follows the rule's improvement: while the
        // recent residual is below half of it (the rule is still
        // converging, its start-up inflates the mean), it relaxes towards
        // the recent level at twice the short rate.
        let (target, window) =
            if r.fast + r.fast < r.slow { (r.fast, p.drift_fast + p.drift_fast) } else { (e2, p.drift_slow) };
        r.slow += li / r.weight.min(window) * (target - r.slow);
        let tiny = F::from_f64(1e-300);
        let changed = p.drift_ratio > F::ZERO
            && r.weight >= p.drift_fast + p.drift_fast
            && r.fast > p.drift_ratio * r.slow + tiny;
        if changed {
            r.slow = r.fast;
        }
        changed
    }

    /// Overwrite rule `i`'s consequent (expert knowledge, tests).
    pub fn set_weights(&mut self, i: usize, w: &[F]) {
        if i < self.n && w.len() == self.k1 {
            self.w[i * self.k1..(i + 1) * self.k1].copy_from_slice(w);
        }
    }

    /// Ψ_i (row-major (k+1) × (k+1)).
    pub fn psi(&self, i: usize) -> &[F] {
        let b = self.k1 * self.k1;
        &self.psi[i * b..(i + 1) * b]
    }
}

/// Solve `(I + c A) x = b` in place for symmetric positive semi-definite `A`
/// (`n × n`) by Cholesky; `work` holds `n × n`.
fn solve_shifted<F: Real>(a: &[F], c: F, b: &mut [F], n: usize, work: &mut [F]) {
    let l = &mut work[..n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = c * a[i * n + j] + if i == j { F::ONE } else { F::ZERO };
            for p in 0..j {
                s -= l[i * n + p] * l[j * n + p];
            }
            if i == j {
                l[i * n + i] = s.max(F::from_f64(1e-30)).sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    crate::linalg::cholesky_solve(l, n, b);
}

impl<F: Real> Consequent<F> for Fwgrls<F> {
    fn shape_ok(&self) -> bool {
        let (k1, r) = (self.k1, self.r_max);
        k1 >= 2
            && self.n <= r
            && super::size(r, k1, k1) == Some(self.psi.len())
            && super::size(r, k1, 1) == Some(self.w.len())
            && self.res.len() == r
            && self.px.len() == k1
            && super::size(4, k1, k1) == Some(self.work.len())
            && (self.global.is_empty() || self.global.len() == self.r_max * self.k1)
    }

    super::dims!();

    fn add_rule(&mut self, like: Option<usize>) {
        if self.n >= self.r_max {
            return;
        }
        let (k1, i) = (self.k1, self.n);
        let b = k1 * k1;
        let psi = &mut self.psi[i * b..(i + 1) * b];
        psi.iter_mut().for_each(|x| *x = F::ZERO);
        for j in 0..k1 {
            psi[j * k1 + j] = self.params.psi0;
        }
        match like {
            Some(l) if l < self.n => self.w.copy_within(l * k1..(l + 1) * k1, i * k1),
            _ => self.w[i * k1..(i + 1) * k1].iter_mut().for_each(|x| *x = F::ZERO),
        }
        self.res[i] = Residuals::default();
        self.n += 1;
        // A new rule starts from its own (copied) consequent.
        self.adopt_own(i);
    }

    fn remove_rule(&mut self, i: usize) {
        if i >= self.n {
            return;
        }
        let (k1, n) = (self.k1, self.n);
        let b = k1 * k1;
        self.psi.copy_within((i + 1) * b..n * b, i * b);
        self.w.copy_within((i + 1) * k1..n * k1, i * k1);
        self.res.copy_within(i + 1..n, i);
        self.n -= 1;
        if self.global_active() {
            self.global.copy_within((i + 1) * k1..n * k1, i * k1);
        }
    }

    /// Information-weighted merge: with `H = Ψ⁻¹`, the merged rule has
    /// `H = H_keep + H_drop` and `w = H⁻¹ (H_keep w_keep + H_drop w_drop)`,
    /// the least-squares fit to both rules' (firing-weighted) data. Falls
    /// back to the support-weighted mean of the weights when an inverse
    /// fails.
    fn merge_rules(&mut self, keep: usize, drop: usize, a: F, b: F) {
        if keep >= self.n || drop >= self.n || keep == drop {
            return;
        }
        let k1 = self.k1;
        let bb = k1 * k1;
        let (h, rest) = self.work.split_at_mut(bb);
        let (hd, rest) = rest.split_at_mut(bb);
        let (tmp, chol) = rest.split_at_mut(bb);
        let ok = invert_spd(&self.psi[keep * bb..(keep + 1) * bb], k1, h, chol).is_some()
            && invert_spd(&self.psi[drop * bb..(drop + 1) * bb], k1, hd, chol).is_some();
        let merged = ok && {
            // rhs = H_keep w_keep + H_drop w_drop (into px), H = H_keep + H_drop.
            for r in 0..k1 {
                let mut acc = F::ZERO;
                for c in 0..k1 {
                    acc += h[r * k1 + c] * self.w[keep * k1 + c] + hd[r * k1 + c] * self.w[drop * k1 + c];
                }
                self.px[r] = acc;
            }
            for (x, y) in h.iter_mut().zip(hd.iter()) {
                *x += *y;
            }
            invert_spd(h, k1, tmp, chol).is_some()
        };
        if merged {
            for r in 0..k1 {
                let mut acc = F::ZERO;
                for c in 0..k1 {
                    acc += tmp[r * k1 + c] * self.px[c];
                }
                self.w[keep * k1 + r] = acc;
            }
            self.psi[keep * bb..(keep + 1) * bb].copy_from_slice(tmp);
        } else {
            let s = a + b;
            for j in 0..k1 {
                self.w[keep * k1 + j] = (a * self.w[keep * k1 + j] + b * self.w[drop * k1 + j]) / s;
            }
        }
        let (rk, rd) = (self.res[keep], self.res[drop]);
        self.res[keep] = Residuals { weight: rk.weight + rd.weight, ..rk };
        // The merged rule starts from its merged least squares.
        self.adopt_own(keep);
        self.remove_rule(drop);
    }

    fn rescale(&mut self, a: &[F], b: &[F]) {
        let k1 = self.k1;
        for i in 0..self.n {
            remap_consequent(&mut self.w[i * k1..(i + 1) * k1], a, b);
            if let Some(g) = self.global.get_mut(i * k1..(i + 1) * k1) {
                remap_consequent(g, a, b);
            }
            let psi = &mut self.psi[i * k1 * k1..(i + 1) * k1 * k1];
            remap_information(psi, k1, a, b);
            // A range that grows by orders of magnitude at once (the first
            // spread of an input) leaves Ψ so ill-conditioned that the
            // transform's rounding can cost it positive definiteness; the
            // rule then forgets its confidence (Ψ back to ψ0 I, the
            // consequent kept), as a new rule starts.
            if log_det_spd(psi, k1, &mut self.work).is_none() {
                psi.iter_mut().for_each(|x| *x = F::ZERO);
                for j in 0..k1 {
                    psi[j * k1 + j] = self.params.psi0;
                }
            }
        }
    }

    fn drift_resets(&self) -> u64 {
        self.resets
    }

    fn weights(&self, i: usize) -> &[F] {
        if self.global_active() {
            return &self.global[i * self.k1..(i + 1) * self.k1];
        }
        &self.w[i * self.k1..(i + 1) * self.k1]
    }

    fn local_weights(&self, i: usize) -> &[F] {
        &self.w[i * self.k1..(i + 1) * self.k1]
    }

    fn heap_bytes(&self) -> usize {
        core::mem::size_of::<F>()
            * (self.psi.capacity()
                + self.w.capacity()
                + self.px.capacity()
                + self.work.capacity()
                + self.global.capacity())
    }

    fn update(&mut self, lambda: &[F], x_e: &[F], y: F) {
        let k1 = self.k1;
        let b = k1 * k1;
        for (i, &li) in lambda.iter().enumerate().take(self.n) {
            if !(li > self.params.min_firing) {
                continue;
            }
            // Iterators rather than indices (no bounds checks); the same
            // sums in the same order.
            let x = &x_e[..k1];
            let mut pred = F::ZERO;
            for (&xc, &wc) in x.iter().zip(&self.w[i * k1..(i + 1) * k1]) {
                pred += xc * wc;
            }
            let err = y - pred;
            if !err.is_finite() {
                continue;
            }
            if self.params.drift_ratio > F::ZERO && self.detect(i, li, err * err) {
                // The old fit becomes a prior worth `drift_memory` samples.
                let r = &mut self.res[i];
                let m = self.params.drift_memory;
                if r.weight > m {
                    let f = r.weight / m;
                    self.psi[i * b..(i + 1) * b].iter_mut().for_each(|x| *x *= f);
                    r.weight = m;
                }
                self.resets += 1;
            }
            let psi = &mut self.psi[i * b..(i + 1) * b];
            let w = &mut self.w[i * k1..(i + 1) * k1];
            let px = &mut self.px[..k1];
            let mut xpx = F::ZERO;
            for ((row, p), &xr) in psi.chunks_exact(k1).zip(px.iter_mut()).zip(x) {
                let mut acc = F::ZERO;
                for (&a, &xc) in row.iter().zip(x) {
                    acc += a * xc;
                }
                *p = acc;
                xpx += xr * acc;
            }
            let beta = self.params.forgetting;
            let den = beta / li + xpx;
            // Skip a sample that would make anything non-finite.
            if !(den.is_finite() && den > F::ZERO) {
                continue;
            }
            // The gain K = Ψx / den, once (work[..k1]).
            let kv = &mut self.work[..k1];
            let mut finite = true;
            for ((kr, &p), &wr) in kv.iter_mut().zip(px.iter()).zip(w.iter()) {
                *kr = p / den;
                finite &= (wr + *kr * err).is_finite();
            }
            if !finite {
                continue;
            }
            for (wr, &kr) in w.iter_mut().zip(kv.iter()) {
                *wr += kr * err;
            }
            // Ψ ← (Ψ − K (Ψx)ᵀ) / β (the division skipped when β = 1:
            // x · 1 = x, the same bits), then exact symmetry: each
            // off-diagonal pair becomes the mean of its two entries.
            let inv_beta = if beta == F::ONE { None } else { Some(F::ONE / beta) };
            for (row, &kr) in psi.chunks_exact_mut(k1).zip(kv.iter()) {
                for (a, &pc) in row.iter_mut().zip(px.iter()) {
                    let v = *a - kr * pc;
                    *a = match inv_beta {
                        Some(ib) => v * ib,
                        None => v,
                    };
                }
            }
            for r in 0..k1 {
                for c in r + 1..k1 {
                    let m = (psi[r * k1 + c] + psi[c * k1 + r]) * F::from_f64(0.5);
                    psi[r * k1 + c] = m;
                    psi[c * k1 + r] = m;
                }
            }
            let c = self.params.decay * li;
            if c > F::ZERO {
                let trace = (0..k1).fold(F::ZERO, |s, r| s + psi[r * k1 + r]);
                if c * trace < F::from_f64(1e-3) {
                    // ‖ςΨ‖ ≤ 1e-3: the explicit term equals the implicit one
                    // to within 1e-6 relative; it is much cheaper.
                    for r in 0..k1 {
                        let mut acc = F::ZERO;
                        for cc in 0..k1 {
                            acc += psi[r * k1 + cc] * w[cc];
                        }
                        self.px[r] = acc;
                    }
                    for r in 0..k1 {
                        w[r] -= c * self.px[r];
                    }
                } else {
                    solve_shifted(psi, c, w, k1, &mut self.work);
                }
            }
        }
    }
}
