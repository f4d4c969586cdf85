//! Which inputs the target bends along: each input's premise relevance,
//! from the target's mean Hessian estimated online from the residuals of
//! the regressor's linear fit ([`crate::Regressor`], `docs/learner.md`).
//!
//! With `r = y − l(z)` the linear fit's prequential residual and `u` the
//! standardised inputs, the moments of the residual on polynomials of the
//! inputs,
//!
//! - second order, `E[r u_j u_l]` (j ≠ l) and `E[r P₂(u_j)]`: for
//!   independent Gaussian inputs, the mean of `∂²f/∂u_j∂u_l` (Stein's
//!   identity; Li's principal Hessian directions, 1992);
//! - third order, `E[r P₃(u_j)]` and `E[r u_j P₂(u_l)]`: the mean of
//!   `∂³f/∂u_j∂u_l²`, which sees what the mean Hessian cannot: an odd bend
//!   such as `sin(πx)` on a symmetric range, whose mean curvature is 0,
//!
//! say along which inputs the target bends. `P₂` and `P₃` are `u² − 1` and
//! `u³ − 3u` (Hermite's) made orthogonal to 1 and `u` under each input's
//! own distribution (its skewness γ and kurtosis κ): `P₂ = u² − 1 − γu`,
//! `P₃ = u³ − κu − γ`. The residual of a linear fit still learning carries
//! a linear part, and with Hermite's `u³ − 3u` a uniform input (κ = 1.8)
//! turned it into a third-order moment: a linear stream with heavy-tailed
//! noise then had a "relevant" input. An input that enters none of
//! them needs no partition: the linear consequents carry it, or the target
//! ignores it. So the rules stretch along it and spend their resolution on
//! the inputs where the target bends — in ten dimensions, the difference
//! between a rule base that covers the two inputs that matter and one that
//! cannot cover ten.
//!
//! The samples of a stream are not independent (a time series' are
//! strongly correlated), so each entry's standard error is that of batch
//! means over blocks of [`RELEVANCE_BLOCK`] samples.

use crate::real::Real;
use alloc::vec;
use alloc::vec::Vec;

/// A moment counts by its magnitude less this many standard errors (soft
/// thresholding), so that noise makes no input relevant.
pub const RELEVANCE_Z: f64 = 3.0;

/// The relevance acts only once some moment lies this many standard errors
/// from zero. Without this gate, a moment barely over [`RELEVANCE_Z`] was
/// the largest, and every other input fell to the floor on noise (after a
/// restart on the suite's `shift`).
pub const RELEVANCE_GATE: f64 = 6.0;

/// An input whose evidence of a bend (the thresholded magnitudes of the
/// moments it enters, summed) is at least this share of the largest is
/// fully relevant; below it the relevance falls in proportion, to
/// [`RELEVANCE_FLOOR`].
pub const RELEVANCE_FULL: f64 = 0.75;

/// The smallest relevance of an input.
pub const RELEVANCE_FLOOR: f64 = 0.02;

/// Samples per block of the batch-means standard error.
pub const RELEVANCE_BLOCK: u64 = 64;

/// Blocks before the relevance acts (1,024 samples after a first block
/// that only learns the inputs' distributions, from the start or the
/// linear fit's last declared change); with 8, Mackey–Glass 85 lost two of
/// its four delays on an early false significance.
pub const RELEVANCE_BLOCKS: u64 = 16;

/// The relevance, and the inputs' standardisation it reads, are
/// recomputed every this many samples.
const EVERY: u64 = 16;

/// The moments and the relevance they give. All in `f64`, as the linear
/// stack's weight is, whatever the model's float type. The moments are of
/// standardised inputs, so a re-mapping of the inputs leaves them as they
/// are.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Relevance<F> {
    /// Samples learned since the start or the last restart.
    n: u64,
    /// Running means of `z, z², z³, z⁴` per input (`4k`).
    pow: Vec<f64>,
    /// Per moment (second order, packed upper triangle, then third order,
    /// `k × k`): the current block's sum, and the mean and mean square of
    /// the completed blocks' means. The test reads completed blocks only,
    /// so that an outlier in the current block moves the estimate and its
    /// standard error together.
    acc: Vec<f64>,
    b1: Vec<f64>,
    b2: Vec<f64>,
    blocks: u64,
    /// Per input, `[mean, 1/sd, skewness, kurtosis]` from the power means,
    /// refreshed every [`EVERY`] samples and at a re-mapping (`4k`; 1/sd
    /// is 0 for an input that has not varied).
    shape: Vec<f64>,
    /// Working standardised input and its two polynomials.
    u: Vec<f64>,
    p2: Vec<f64>,
    p3: Vec<f64>,
    /// The relevance of each input, in [`RELEVANCE_FLOOR`, 1].
    out: Vec<F>,
}

/// Moments for `k` inputs: `k (k + 1) / 2` of second order, `k²` of third.
fn moments(k: usize) -> usize {
    k * (k + 1) / 2 + k * k
}

impl<F: Real> Relevance<F> {
    pub(crate) fn new(k: usize) -> Self {
        let m = moments(k);
        Self {
            n: 0,
            pow: vec![0.0; 4 * k],
            shape: vec![0.0; 4 * k],
            acc: vec![0.0; m],
            b1: vec![0.0; m],
            b2: vec![0.0; m],
            blocks: 0,
            u: vec![0.0; k],
            p2: vec![0.0; k],
            p3: vec![0.0; k],
            out: vec![F::ONE; k],
        }
    }

    /// Whether the buffers fit `k` inputs (a decoded snapshot is checked
    /// with it).
    pub(crate) fn fits(&self, k: usize) -> bool {
        let m = moments(k);
        self.pow.len() == 4 * k
            && self.shape.len() == 4 * k
            && [self.u.len(), self.p2.len(), self.p3.len(), self.out.len()].iter().all(|&l| l == k)
            && [self.acc.len(), self.b1.len(), self.b2.len()].iter().all(|&l| l == m)
    }

    /// Forget everything (the linear fit declared a change of the
    /// function): every input is relevant until the new data says
    /// otherwise.
    pub(crate) fn restart(&mut self) {
        self.n = 0;
        self.blocks = 0;
        for v in [&mut self.pow, &mut self.shape, &mut self.acc, &mut self.b1, &mut self.b2] {
            v.fill(0.0);
        }
        self.out.fill(F::ONE);
    }

    /// Re-map to inputs `z' = a∘z + b`: the power means move with the
    /// coordinates (binomially); the standardised moments do not change.
    pub(crate) fn rescale(&mut self, a: &[F], b: &[F]) {
        for (j, s) in self.pow.chunks_exact_mut(4).enumerate() {
            let (a, b) = (a[j].to_f64(), b[j].to_f64());
            let [s1, s2, s3, s4] = [s[0], s[1], s[2], s[3]];
            s[0] = a * s1 + b;
            s[1] = a * a * s2 + 2.0 * a * b * s1 + b * b;
            s[2] = a * a * a * s3 + 3.0 * a * a * b * s2 + 3.0 * a * b * b * s1 + b * b * b;
            s[3] = a * a * a * a * s4
                + 4.0 * a * a * a * b * s3
                + 6.0 * a * a * b * b * s2
                + 4.0 * a * b * b * b * s1
                + b * b * b * b;
        }
        self.refresh_shape();
    }

    /// The inputs' standardisation and shape from the power means.
    fn refresh_shape(&mut self) {
        for (s, sh) in self.pow.chunks_exact(4).zip(self.shape.chunks_exact_mut(4)) {
            let mu = s[0];
            let var = s[1] - mu * mu;
            sh.fill(0.0);
            sh[0] = mu;
            if var > 1e-12 * (1.0 + s[1]) {
                let m3 = s[2] - 3.0 * mu * s[1] + 2.0 * mu * mu * mu;
                let m4 = s[3] - 4.0 * mu * s[2] + 6.0 * mu * mu * s[1] - 3.0 * mu * mu * mu * mu;
                let sd = var.sqrt();
                sh[1] = 1.0 / sd;
                sh[2] = m3 / (var * sd);
                sh[3] = m4 / (var * var);
            }
        }
    }

    /// Learn the linear fit's residual `r` at the scaled input `z`; whether
    /// the relevance was recomputed (it changes at no other sample).
    pub(crate) fn learn(&mut self, z: &[F], r: f64) -> bool {
        let k = self.u.len();
        if !r.is_finite() || z.len() != k || !z.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.n += 1;
        let inv = 1.0 / self.n as f64;
        for (s, z) in self.pow.chunks_exact_mut(4).zip(z) {
            let z = z.to_f64();
            let mut zp = z;
            for m in s.iter_mut() {
                *m += (zp - *m) * inv;
                zp *= z;
            }
        }
        // The first block only learns the inputs' distributions.
        if self.n <= RELEVANCE_BLOCK {
            return false;
        }
        if self.n == RELEVANCE_BLOCK + 1 || self.n % EVERY == 0 {
            self.refresh_shape();
        }
        for (j, sh) in self.shape.chunks_exact(4).enumerate() {
            let [mu, inv_sd, gamma, kappa] = [sh[0], sh[1], sh[2], sh[3]];
            let u = (z[j].to_f64() - mu) * inv_sd;
            self.u[j] = u;
            // An input that has (nearly) not varied (inv_sd = 0) enters no
            // moment.
            self.p2[j] = if inv_sd > 0.0 { u * u - 1.0 - gamma * u } else { 0.0 };
            self.p3[j] = u * u * u - kappa * u - gamma;
        }
        let (u, p2, p3) = (&self.u, &self.p2, &self.p3);
        let mut p = 0;
        let mut add = |q: f64| {
            self.acc[p] += q;
            p += 1;
        };
        for j in 0..k {
            let ru = r * u[j];
            add(r * p2[j]);
            for &ul in &u[j + 1..] {
                add(ru * ul);
            }
        }
        for j in 0..k {
            let ru = r * u[j];
            for l in 0..k {
                add(if l == j { r * p3[j] } else { ru * p2[l] });
            }
        }
        let learned = self.n - RELEVANCE_BLOCK;
        if learned % RELEVANCE_BLOCK == 0 {
            self.blocks += 1;
            let ib = 1.0 / self.blocks as f64;
            let per = 1.0 / RELEVANCE_BLOCK as f64;
            for p in 0..self.acc.len() {
                let m = self.acc[p] * per;
                self.b1[p] += (m - self.b1[p]) * ib;
                self.b2[p] += (m * m - self.b2[p]) * ib;
                self.acc[p] = 0.0;
            }
        }
        let due = learned % EVERY == 0;
        if due {
            self.update();
        }
        due
    }

    /// Each input's evidence: the sum over the moments it enters of
    /// `max(|m| − z·se, 0)`; then `min(1, evidence / (full · largest))`, at
    /// least the floor. All 1 before [`RELEVANCE_BLOCKS`] blocks, or while
    /// no moment clears the gate.
    fn update(&mut self) {
        let k = self.u.len();
        let out = &mut self.out;
        out.iter_mut().for_each(|x| *x = F::ZERO);
        let mut best_t = 0.0f64;
        if self.blocks >= RELEVANCE_BLOCKS {
            let nb = self.blocks as f64;
            let mut p = 0;
            let mut count = |j: usize, l: usize, p: usize| {
                let se = ((self.b2[p] - self.b1[p] * self.b1[p]).max(0.0) / nb).sqrt();
                let m = self.b1[p].abs();
                if se > 0.0 {
                    best_t = best_t.max(m / se);
                    let h = F::from_f64((m - RELEVANCE_Z * se).max(0.0));
                    out[j] += h;
                    if l != j {
                        out[l] += h;
                    }
                }
            };
            for j in 0..k {
                for l in j..k {
                    count(j, l, p);
                    p += 1;
                }
            }
            for j in 0..k {
                for l in 0..k {
                    count(j, l, p);
                    p += 1;
                }
            }
        }
        let best = out.iter().fold(F::ZERO, |a, &b| a.max(b));
        if !(best_t >= RELEVANCE_GATE && best > F::ZERO && best.is_finite()) {
            out.iter_mut().for_each(|x| *x = F::ONE);
            return;
        }
        let (full, floor) = (F::from_f64(RELEVANCE_FULL) * best, F::from_f64(RELEVANCE_FLOOR));
        for x in out.iter_mut() {
            *x = (*x / full).min(F::ONE).max(floor);
        }
    }

    /// The relevance of each input (all 1 until the evidence says
    /// otherwise).
    pub(crate) fn weights(&self) -> &[F] {
        &self.out
    }
}
