//! Consequent learners behind one small trait: [`Fwgrls`] (GENEFIS's fuzzily
//! weighted generalised RLS, for regression) and [`Smc`] (the G-controller's
//! sliding-mode law with its exact discrete G update).

use crate::linalg::{invert_spd, remap_consequent, remap_information};
use crate::real::Real;
use alloc::vec;
use alloc::vec::Vec;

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
    /// Consequent of rule `i`.
    fn weights(&self, i: usize) -> &[F];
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
}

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
        let bad = |name: &'static str, range: &str, v: F| crate::GenefisError::Param {
            name,
            range: alloc::string::String::from(range),
            value: alloc::format!("{}", v.to_f64()),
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
}

impl<F: Real> Fwgrls<F> {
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
        }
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
    fn rules(&self) -> usize {
        self.n
    }
    fn capacity(&self) -> usize {
        self.r_max
    }
    fn inputs(&self) -> usize {
        self.k1 - 1
    }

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
        self.remove_rule(drop);
    }

    fn rescale(&mut self, a: &[F], b: &[F]) {
        let k1 = self.k1;
        for i in 0..self.n {
            remap_consequent(&mut self.w[i * k1..(i + 1) * k1], a, b);
            remap_information(&mut self.psi[i * k1 * k1..(i + 1) * k1 * k1], k1, a, b);
        }
    }

    fn drift_resets(&self) -> u64 {
        self.resets
    }

    fn weights(&self, i: usize) -> &[F] {
        &self.w[i * self.k1..(i + 1) * self.k1]
    }

    fn heap_bytes(&self) -> usize {
        core::mem::size_of::<F>()
            * (self.psi.capacity() + self.w.capacity() + self.px.capacity() + self.work.capacity())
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

/// One entry of the pending step `G ← keep (G − v vᵀ) + add I` (off the
/// diagonal; the diagonal adds `add` after): `(x − a b) keep`, with what
/// falls below [`Real::TINY_G`] set to zero.
#[inline(always)]
fn pending_entry<F: Real>(x: F, a: F, b: F, keep: F) -> F {
    let x = (x - a * b) * keep;
    // The first test is a constant: the flush costs nothing where it is off.
    if F::TINY_G > F::ZERO && x.abs() < F::TINY_G {
        F::ZERO
    } else {
        x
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
    fn settle(&mut self) {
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

/// One pass over the `n × n` block of G (row stride `s`): apply a pending
/// downdate `G ← G − v vᵀ` when `pend = Some(v)`, and compute `Gψ` and
/// `ψᵀGψ`. Four partial sums per row: a single accumulator makes the
/// product a chain of dependent additions (latency-bound, 4× slower).
#[inline(always)]
fn pass<F: Real>(g: &mut [F], s: usize, psi: &[F], pend: Option<(&[F], F, F)>, gpsi: &mut [F]) -> F {
    let n = psi.len();
    let split = n - n % 4;
    let (psi4, psi_rest) = psi.split_at(split);
    let mut q = F::ZERO;
    for r in 0..n {
        let row = &mut g[r * s..r * s + n];
        let mut acc = [F::ZERO; 4];
        let mut tail = F::ZERO;
        let (rows4, rest) = row.split_at_mut(split);
        if let Some((v, keep, add)) = pend {
            let a = v[r];
            let (v4, v_rest) = v.split_at(split);
            for ((g4, p4), v4) in rows4.chunks_exact_mut(4).zip(psi4.chunks_exact(4)).zip(v4.chunks_exact(4)) {
                let x = [
                    pending_entry(g4[0], a, v4[0], keep),
                    pending_entry(g4[1], a, v4[1], keep),
                    pending_entry(g4[2], a, v4[2], keep),
                    pending_entry(g4[3], a, v4[3], keep),
                ];
                g4.copy_from_slice(&x);
                for l in 0..4 {
                    acc[l] += x[l] * p4[l];
                }
            }
            for ((g, p), v) in rest.iter_mut().zip(psi_rest).zip(v_rest) {
                *g = pending_entry(*g, a, *v, keep);
                tail += *g * *p;
            }
            // The leak's diagonal: `add` on G_rr, `add ψ_r` on (Gψ)_r.
            row[r] += add;
            tail += add * psi[r];
        } else {
            for (g4, p4) in rows4.chunks_exact(4).zip(psi4.chunks_exact(4)) {
                for l in 0..4 {
                    acc[l] += g4[l] * p4[l];
                }
            }
            for (g, p) in rest.iter().zip(psi_rest) {
                tail += *g * *p;
            }
        }
        let v = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
        gpsi[r] = v;
        q += psi[r] * v;
    }
    q
}

/// [`pass`] compiled for AVX: the four partial sums become one 256-bit
/// register. Separate multiplies and adds (no FMA), in the same order, so
/// the numbers are bit-identical to the portable build.
///
/// # Safety
/// The CPU must support AVX.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
#[target_feature(enable = "avx")]
unsafe fn pass_avx<F: Real>(g: &mut [F], s: usize, psi: &[F], pend: Option<(&[F], F, F)>, gpsi: &mut [F]) -> F {
    pass(g, s, psi, pend, gpsi)
}

/// [`pass`], with AVX where the CPU has it (detected once, at run time).
fn pass_dispatch<F: Real>(g: &mut [F], s: usize, psi: &[F], pend: Option<(&[F], F, F)>, gpsi: &mut [F]) -> F {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: AVX support was just detected.
        return unsafe { pass_avx(g, s, psi, pend, gpsi) };
    }
    pass(g, s, psi, pend, gpsi)
}

impl<F: Real> Consequent<F> for Smc<F> {
    fn rules(&self) -> usize {
        self.n
    }
    fn capacity(&self) -> usize {
        self.r_max
    }
    fn inputs(&self) -> usize {
        self.k1 - 1
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smc_pruning_removes_exactly_the_rules_block() {
        let mut s = Smc::<f64>::new(1, 4, SmcParams::default());
        for _ in 0..3 {
            s.add_rule(None);
        }
        // Fill G with distinct symmetric entries and ω with distinct values.
        for r in 0..6 {
            for c in r..6 {
                s.set_g(r, c, if r == c { 10.0 + r as f64 } else { (r * 6 + c) as f64 * 0.01 });
            }
        }
        for i in 0..3 {
            s.set_weights(i, &[i as f64, 10.0 + i as f64]);
        }
        let before = s.clone();
        s.remove_rule(1);
        assert_eq!(s.dim(), 4);
        let keep = [0usize, 1, 4, 5];
        for (a, &ra) in keep.iter().enumerate() {
            for (b, &rb) in keep.iter().enumerate() {
                assert_eq!(s.g(a, b), before.g(ra, rb));
            }
        }
        assert_eq!(s.omega(), &[0.0, 10.0, 2.0, 12.0]);
    }

    #[test]
    fn fwgrls_pruning_removes_exactly_the_rules_block() {
        let mut f = Fwgrls::<f64>::new(1, 3, FwgrlsParams::default());
        for _ in 0..3 {
            f.add_rule(None);
        }
        for i in 0..3 {
            f.set_weights(i, &[i as f64, -(i as f64)]);
        }
        f.update(&[0.2, 0.5, 0.3], &[1.0, 0.4], 1.0);
        let psi2: Vec<f64> = f.psi(2).to_vec();
        let w2 = f.weights(2).to_vec();
        f.remove_rule(1);
        assert_eq!(f.rules(), 2);
        assert_eq!(f.psi(1), &psi2[..]);
        assert_eq!(f.weights(1), &w2[..]);
    }

    #[test]
    fn smc_g_update_equals_inverse_information_update() {
        // G_new = (G⁻¹ + dt ψψᵀ)⁻¹ for G = g0 I and one rule of one input.
        let mut s = Smc::<f64>::new(1, 1, SmcParams { dt: 0.01, g0: 0.5, weight_limit: 100.0, leak: 0.0 });
        s.add_rule(None);
        s.update(&[1.0], &[1.0, 0.6], 2.0);
        let (a, b) = (1.0, 0.6);
        // info = I/0.5 + 0.01 [a b]ᵀ[a b]
        let (i11, i12, i22) = (2.0 + 0.01 * a * a, 0.01 * a * b, 2.0 + 0.01 * b * b);
        let det = i11 * i22 - i12 * i12;
        assert!((s.g(0, 0) - i22 / det).abs() < 1e-14);
        assert!((s.g(0, 1) + i12 / det).abs() < 1e-14);
        assert!((s.g(1, 1) - i11 / det).abs() < 1e-14);
        // ω = −dt σ G_new ψ
        let w0 = -0.01 * 2.0 * (s.g(0, 0) * a + s.g(0, 1) * b);
        assert!((s.omega()[0] - w0).abs() < 1e-15);
    }

    fn pass_inputs<F: Real>(n: usize, seed: u64) -> (Vec<F>, Vec<F>, Vec<F>) {
        let mut x = seed;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            F::from_f64((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        let g = (0..n * n).map(|_| next()).collect();
        let psi = (0..n).map(|_| next()).collect();
        let v = (0..n).map(|_| next()).collect();
        (g, psi, v)
    }

    fn pass_matches_direct<F: Real>() {
        // n = 47 exercises the tail after the blocks of four.
        let n = 47;
        let (g0, psi, v) = pass_inputs::<F>(n, 0x9e37_79b9_7f4a_7c15);
        let mut g = g0.clone();
        let mut y = vec![F::ZERO; n];
        let q = pass(&mut g, n, &psi, Some((&v[..], F::ONE, F::ZERO)), &mut y);
        // Direct: downdate, then Gψ, with the same four partial sums.
        for r in 0..n {
            for c in 0..n {
                let mut x = g0[r * n + c] - v[r] * v[c];
                if x.abs() < F::TINY_G {
                    x = F::ZERO;
                }
                assert_eq!(g[r * n + c].to_f64().to_bits(), x.to_f64().to_bits());
            }
        }
        let mut q_direct = F::ZERO;
        for r in 0..n {
            let mut acc = [F::ZERO; 4];
            let mut tail = F::ZERO;
            for c in 0..n {
                if c < n - n % 4 {
                    acc[c % 4] += g[r * n + c] * psi[c];
                } else {
                    tail += g[r * n + c] * psi[c];
                }
            }
            let yr = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
            assert_eq!(y[r].to_f64().to_bits(), yr.to_f64().to_bits());
            q_direct += psi[r] * yr;
        }
        assert_eq!(q.to_f64().to_bits(), q_direct.to_f64().to_bits());
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::is_x86_feature_detected!("avx") {
            let mut g2 = g0.clone();
            let mut y2 = vec![F::ZERO; n];
            // SAFETY: AVX support was just detected.
            let q2 = unsafe { pass_avx(&mut g2, n, &psi, Some((&v[..], F::ONE, F::ZERO)), &mut y2) };
            assert_eq!(q2.to_f64().to_bits(), q.to_f64().to_bits());
            assert!(g2.iter().zip(&g).all(|(a, b)| a.to_f64().to_bits() == b.to_f64().to_bits()));
            assert!(y2.iter().zip(&y).all(|(a, b)| a.to_f64().to_bits() == b.to_f64().to_bits()));
        }
    }

    #[test]
    fn fused_pass_equals_downdate_then_product_bit_for_bit_and_avx_agrees() {
        pass_matches_direct::<f64>();
        pass_matches_direct::<f32>();
    }

    #[test]
    fn deferred_downdate_reads_and_settles_the_same() {
        let p = SmcParams { dt: 0.01, g0: 2.0, weight_limit: 100.0, leak: 0.0 };
        let mut s = Smc::<f64>::new(2, 3, p);
        s.add_rule(None);
        s.add_rule(None);
        s.update(&[0.7, 0.3], &[1.0, 0.2, -0.4], 0.5);
        let n = s.dim();
        let read: Vec<f64> = (0..n * n).map(|i| s.g(i / n, i % n)).collect();
        s.settle();
        let settled: Vec<f64> = (0..n * n).map(|i| s.g(i / n, i % n)).collect();
        assert_eq!(read, settled);
        assert!(read.iter().any(|&x| x != 0.0 && x != 2.0), "the downdate did something");
    }

    /// The leak keeps G at the equilibrium of `Ġ = −G² + β (g0 − G)` under
    /// persistent excitation (ψ = 1), `G* = (−β + sqrt(β² + 4 β g0)) / 2`,
    /// where the paper's law decays like `1 / (t + 1/g0)`.
    #[test]
    fn leak_holds_g_at_its_equilibrium_where_the_paper_law_decays() {
        let (g0, beta, dt) = (20.0, 0.5, 0.01);
        let run = |leak: f64| {
            let mut s = Smc::<f64>::new(0, 1, SmcParams { dt, g0, weight_limit: 100.0, leak });
            s.add_rule(None);
            for _ in 0..10_000 {
                s.update(&[1.0], &[1.0], 0.0);
            }
            s.g(0, 0)
        };
        let eq = (-beta + (beta * beta + 4.0 * beta * g0).sqrt()) / 2.0;
        let with = run(beta);
        assert!((with - eq).abs() < 0.02 * eq, "G = {with}, equilibrium {eq}");
        let without = run(0.0);
        let t = 10_000.0 * dt;
        assert!((without - 1.0 / (t + 1.0 / g0)).abs() < 1e-3, "G = {without}");
    }
}
