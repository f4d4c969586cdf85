//! The premise part of the rule base: centres, covariances (a data estimate
//! plus a per-rule diagonal floor, the resolution), their inverses and
//! volumes, support counts, ages and covered shares, in flat storage sized
//! for R_max rules.

use crate::real::Real;
use alloc::vec;
use alloc::vec::Vec;

/// Premises of up to R_max multivariate Gaussian rules over k inputs.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RuleBase<F> {
    k: usize,
    r_max: usize,
    n: usize,
    centers: Vec<F>,
    /// Data covariance estimate S_i (k × k); the firing uses `S_i + diag(floor_i)`.
    cov: Vec<F>,
    /// Diagonal floor of each rule's covariance (k per rule).
    floor: Vec<F>,
    inv_cov: Vec<F>,
    ln_det: Vec<F>,
    support: Vec<F>,
    ln_support: Vec<F>,
    age: Vec<u32>,
    /// Σ_t λ_i(t) since the rule's birth (its covered share of the data).
    acc: Vec<F>,
}

impl<F: Real> RuleBase<F> {
    /// Empty storage for `r_max` rules of `k` inputs (the only allocation).
    pub fn with_capacity(k: usize, r_max: usize) -> Self {
        Self {
            k,
            r_max,
            n: 0,
            centers: vec![F::ZERO; r_max * k],
            cov: vec![F::ZERO; r_max * k * k],
            floor: vec![F::ZERO; r_max * k],
            inv_cov: vec![F::ZERO; r_max * k * k],
            ln_det: vec![F::ZERO; r_max],
            support: vec![F::ZERO; r_max],
            ln_support: vec![F::ZERO; r_max],
            age: vec![0; r_max],
            acc: vec![F::ZERO; r_max],
        }
    }

    /// Empty again, as [`RuleBase::with_capacity`] made it, in the same
    /// storage (no allocation).
    pub fn clear(&mut self) {
        self.n = 0;
        for v in [
            &mut self.centers,
            &mut self.cov,
            &mut self.floor,
            &mut self.inv_cov,
            &mut self.ln_det,
            &mut self.support,
            &mut self.ln_support,
            &mut self.acc,
        ] {
            v.fill(F::ZERO);
        }
        self.age.fill(0);
    }

    /// Whether every buffer has the length `k` and `r_max` give and at most
    /// `r_max` rules are held (see [`crate::Genefis::check_shape`]).
    pub fn shape_ok(&self) -> bool {
        let (k, r) = (self.k, self.r_max);
        let size = crate::consequent::size;
        k >= 1
            && r >= 1
            && self.n <= r
            && size(r, k, 1) == Some(self.centers.len())
            && size(r, k, k) == Some(self.cov.len())
            && size(r, k, 1) == Some(self.floor.len())
            && size(r, k, k) == Some(self.inv_cov.len())
            && [self.ln_det.len(), self.support.len(), self.ln_support.len(), self.age.len(), self.acc.len()]
                .iter()
                .all(|&l| l == r)
    }

    /// Inputs k and capacity R_max the storage was made for.
    pub fn dims(&self) -> (usize, usize) {
        (self.k, self.r_max)
    }

    /// Bytes of heap storage held (fixed at construction).
    pub fn heap_bytes(&self) -> usize {
        core::mem::size_of::<F>()
            * (self.centers.capacity()
                + self.cov.capacity()
                + self.floor.capacity()
                + self.inv_cov.capacity()
                + self.ln_det.capacity()
                + self.support.capacity()
                + self.ln_support.capacity()
                + self.acc.capacity())
            + core::mem::size_of::<u32>() * self.age.capacity()
    }

    /// Number of rules R.
    #[inline]
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the base holds no rule.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Capacity R_max.
    pub fn capacity(&self) -> usize {
        self.r_max
    }

    /// Number of inputs k.
    pub fn inputs(&self) -> usize {
        self.k
    }

    /// Centre C_i.
    #[inline]
    pub fn center(&self, i: usize) -> &[F] {
        &self.centers[i * self.k..(i + 1) * self.k]
    }

    /// Inverse covariance Σ_i⁻¹ (row-major k × k).
    #[inline]
    pub fn inv_cov(&self, i: usize) -> &[F] {
        let kk = self.k * self.k;
        &self.inv_cov[i * kk..(i + 1) * kk]
    }

    /// `ln det Σ_i` (log volume).
    #[inline]
    pub fn ln_det(&self, i: usize) -> F {
        self.ln_det[i]
    }

    /// Support N_i (samples the rule has won, plus one).
    #[inline]
    pub fn support(&self, i: usize) -> F {
        self.support[i]
    }

    /// `ln N_i`.
    #[inline]
    pub fn ln_support(&self, i: usize) -> F {
        self.ln_support[i]
    }

    /// Samples since the rule was created.
    #[inline]
    pub fn age(&self, i: usize) -> u32 {
        self.age[i]
    }

    /// The rule's utility: its mean normalised firing, `Σ_t λ_i(t) / age_i`
    /// since birth while the rule is younger than the utility window, then
    /// an exponential mean over that window (0 at birth).
    #[inline]
    pub fn utility(&self, i: usize) -> F {
        self.acc[i]
    }

    /// Data covariance estimate S_i (row-major k × k).
    #[inline]
    pub fn cov(&self, i: usize) -> &[F] {
        let kk = self.k * self.k;
        &self.cov[i * kk..(i + 1) * kk]
    }

    /// Diagonal floor of rule `i`'s covariance.
    #[inline]
    pub fn floor(&self, i: usize) -> &[F] {
        &self.floor[i * self.k..(i + 1) * self.k]
    }

    /// `out = S + diag(floor)` for data covariance `s` and a floor.
    pub(crate) fn with_floor(s: &[F], floor: &[F], out: &mut [F]) {
        let k = floor.len();
        out[..k * k].copy_from_slice(&s[..k * k]);
        for j in 0..k {
            out[j * k + j] += floor[j];
        }
    }

    /// Append a rule with centre `c`, data covariance `s` (k × k) and
    /// diagonal floor `floor`; `work` holds `3 k²`. Returns `false` (and
    /// changes nothing) when full or when `s + diag(floor)` is not positive
    /// definite.
    pub fn push(&mut self, c: &[F], s: &[F], floor: &[F], work: &mut [F]) -> bool {
        let (k, i) = (self.k, self.n);
        let kk = k * k;
        if i >= self.r_max {
            return false;
        }
        let (full, rest) = work.split_at_mut(kk);
        Self::with_floor(s, floor, full);
        let (inv, chol) = rest.split_at_mut(kk);
        let Some(ln_det) = crate::linalg::invert_spd(full, k, inv, chol) else {
            return false;
        };
        self.inv_cov[i * kk..(i + 1) * kk].copy_from_slice(inv);
        self.cov[i * kk..(i + 1) * kk].copy_from_slice(&s[..kk]);
        self.floor[i * k..(i + 1) * k].copy_from_slice(&floor[..k]);
        self.centers[i * k..(i + 1) * k].copy_from_slice(&c[..k]);
        self.ln_det[i] = ln_det;
        self.support[i] = F::ONE;
        self.ln_support[i] = F::ZERO;
        self.age[i] = 0;
        self.acc[i] = F::ZERO;
        self.n += 1;
        true
    }

    /// Append a rule with centre `c`, diagonal data covariance `diag(var)`
    /// and floor `floor`; `work` holds `4 k²`. Returns `false` (and changes
    /// nothing) when full or when the covariance is not positive definite.
    pub fn push_diag(&mut self, c: &[F], var: &[F], floor: &[F], work: &mut [F]) -> bool {
        let k = self.k;
        let (s, rest) = work.split_at_mut(k * k);
        s.iter_mut().for_each(|x| *x = F::ZERO);
        for j in 0..k {
            s[j * k + j] = var[j];
        }
        self.push(c, s, floor, rest)
    }

    /// Replace rule `i`'s premise after an accepted update: centre step
    /// `alpha · d`, data covariance `s`, inverse covariance `inv_cov` of
    /// `s + diag(floor)` and its `ln det`.
    pub(crate) fn set_premise(&mut self, i: usize, center_step: &[F], alpha: F, s: &[F], inv_cov: &[F], ln_det: F) {
        let k = self.k;
        for j in 0..k {
            self.centers[i * k + j] += alpha * center_step[j];
        }
        self.cov[i * k * k..(i + 1) * k * k].copy_from_slice(&s[..k * k]);
        self.inv_cov[i * k * k..(i + 1) * k * k].copy_from_slice(&inv_cov[..k * k]);
        self.ln_det[i] = ln_det;
        self.support[i] += F::ONE;
        self.ln_support[i] = self.support[i].ln();
    }

    /// Merge rule `drop`'s premise into rule `keep` by moment matching: the
    /// support-weighted centre, data covariance and floor, plus the spread
    /// of the two centres; then remove `drop`. `work` holds `4 k²`. Returns
    /// `false` (nothing changed) when the result is not positive definite.
    pub(crate) fn merge(&mut self, keep: usize, drop: usize, work: &mut [F]) -> bool {
        let k = self.k;
        let kk = k * k;
        let (na, nb) = (self.support[keep], self.support[drop]);
        let n = na + nb;
        let (wa, wb) = (na / n, nb / n);
        let mut delta = [F::ZERO; 64];
        let mut floor = [F::ZERO; 64];
        for j in 0..k {
            delta[j] = self.centers[drop * k + j] - self.centers[keep * k + j];
            floor[j] = wa * self.floor[keep * k + j] + wb * self.floor[drop * k + j];
        }
        let (s, rest) = work.split_at_mut(kk);
        for r in 0..k {
            for c in 0..k {
                s[r * k + c] = wa * self.cov[keep * kk + r * k + c]
                    + wb * self.cov[drop * kk + r * k + c]
                    + wa * wb * delta[r] * delta[c];
            }
        }
        let (full, rest) = rest.split_at_mut(kk);
        Self::with_floor(s, &floor[..k], full);
        let (inv, chol) = rest.split_at_mut(kk);
        let Some(ln_det) = crate::linalg::invert_spd(full, k, inv, chol) else {
            return false;
        };
        self.inv_cov[keep * kk..(keep + 1) * kk].copy_from_slice(inv);
        self.cov[keep * kk..(keep + 1) * kk].copy_from_slice(s);
        self.floor[keep * k..(keep + 1) * k].copy_from_slice(&floor[..k]);
        self.ln_det[keep] = ln_det;
        for j in 0..k {
            self.centers[keep * k + j] += wb * delta[j];
        }
        self.support[keep] = n;
        self.ln_support[keep] = n.ln();
        let (ua, ub) = (self.utility(keep), self.utility(drop));
        self.age[keep] = self.age[keep].max(self.age[drop]);
        self.acc[keep] = ua + ub;
        self.remove(drop);
        true
    }

    /// Re-express every premise in new input coordinates `z' = a∘z + b`
    /// (the rules keep their place and shape in the raw input space; the
    /// floors scale with them).
    pub(crate) fn rescale(&mut self, a: &[F], b: &[F]) {
        let k = self.k;
        let kk = k * k;
        let ln_a = a.iter().fold(F::ZERO, |s, x| s + x.ln());
        for i in 0..self.n {
            for j in 0..k {
                let c = &mut self.centers[i * k + j];
                *c = a[j] * *c + b[j];
                self.floor[i * k + j] *= a[j] * a[j];
            }
            for r in 0..k {
                for c in 0..k {
                    self.inv_cov[i * kk + r * k + c] /= a[r] * a[c];
                    self.cov[i * kk + r * k + c] *= a[r] * a[c];
                }
            }
            self.ln_det[i] += ln_a + ln_a;
        }
    }

    /// Fold this step's normalised firing into each rule's utility: the
    /// running mean over its `age` samples, exponential with weight
    /// `1/window` once the rule is older than `window` (0: never).
    pub(crate) fn accumulate(&mut self, lambda: &[F], window: u32) {
        let w = if window == 0 { u32::MAX } else { window };
        let inv_w = F::ONE / F::from_f64(w as f64);
        for ((a, &l), &age) in self.acc[..self.n].iter_mut().zip(lambda).zip(&self.age[..self.n]) {
            if age >= w {
                *a += (l - *a) * inv_w;
            } else {
                *a += (l - *a) / F::from_f64(age.max(1) as f64);
            }
        }
    }

    /// One more sample has been seen by every rule.
    pub(crate) fn tick(&mut self) {
        for a in &mut self.age[..self.n] {
            *a = a.saturating_add(1);
        }
    }

    /// Remove rule `i`, moving the later rules down one place.
    pub fn remove(&mut self, i: usize) {
        if i >= self.n {
            return;
        }
        let (k, n) = (self.k, self.n);
        self.centers.copy_within((i + 1) * k..n * k, i * k);
        self.floor.copy_within((i + 1) * k..n * k, i * k);
        self.cov.copy_within((i + 1) * k * k..n * k * k, i * k * k);
        self.inv_cov.copy_within((i + 1) * k * k..n * k * k, i * k * k);
        self.ln_det.copy_within(i + 1..n, i);
        self.support.copy_within(i + 1..n, i);
        self.ln_support.copy_within(i + 1..n, i);
        self.age.copy_within(i + 1..n, i);
        self.acc.copy_within(i + 1..n, i);
        self.n -= 1;
    }
}
