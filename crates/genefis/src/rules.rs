//! The premise part of the rule base: centres, inverse covariances, volumes,
//! support counts and ages, in flat storage sized for R_max rules.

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
    inv_cov: Vec<F>,
    ln_det: Vec<F>,
    support: Vec<F>,
    ln_support: Vec<F>,
    age: Vec<u32>,
}

impl<F: Real> RuleBase<F> {
    /// Empty storage for `r_max` rules of `k` inputs (the only allocation).
    pub fn with_capacity(k: usize, r_max: usize) -> Self {
        Self {
            k,
            r_max,
            n: 0,
            centers: vec![F::ZERO; r_max * k],
            inv_cov: vec![F::ZERO; r_max * k * k],
            ln_det: vec![F::ZERO; r_max],
            support: vec![F::ZERO; r_max],
            ln_support: vec![F::ZERO; r_max],
            age: vec![0; r_max],
        }
    }

    /// Bytes of heap storage held (fixed at construction).
    pub fn heap_bytes(&self) -> usize {
        core::mem::size_of::<F>()
            * (self.centers.capacity()
                + self.inv_cov.capacity()
                + self.ln_det.capacity()
                + self.support.capacity()
                + self.ln_support.capacity())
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

    /// Append a rule with centre `c` and diagonal covariance `diag(var)`.
    /// Returns `false` (and changes nothing) when full.
    pub fn push_diag(&mut self, c: &[F], var: &[F]) -> bool {
        if self.n >= self.r_max {
            return false;
        }
        let (k, i) = (self.k, self.n);
        self.centers[i * k..(i + 1) * k].copy_from_slice(&c[..k]);
        let m = &mut self.inv_cov[i * k * k..(i + 1) * k * k];
        m.iter_mut().for_each(|x| *x = F::ZERO);
        let mut ln_det = F::ZERO;
        for j in 0..k {
            m[j * k + j] = F::ONE / var[j];
            ln_det += var[j].ln();
        }
        self.ln_det[i] = ln_det;
        self.support[i] = F::ONE;
        self.ln_support[i] = F::ZERO;
        self.age[i] = 0;
        self.n += 1;
        true
    }

    /// Replace rule `i`'s premise after an accepted update.
    pub(crate) fn set_premise(&mut self, i: usize, center_step: &[F], alpha: F, inv_cov: &[F], ln_det: F) {
        let k = self.k;
        for j in 0..k {
            self.centers[i * k + j] += alpha * center_step[j];
        }
        self.inv_cov[i * k * k..(i + 1) * k * k].copy_from_slice(&inv_cov[..k * k]);
        self.ln_det[i] = ln_det;
        self.support[i] += F::ONE;
        self.ln_support[i] = self.support[i].ln();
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
        self.inv_cov.copy_within((i + 1) * k * k..n * k * k, i * k * k);
        self.ln_det.copy_within(i + 1..n, i);
        self.support.copy_within(i + 1..n, i);
        self.ln_support.copy_within(i + 1..n, i);
        self.age.copy_within(i + 1..n, i);
        self.n -= 1;
    }
}
