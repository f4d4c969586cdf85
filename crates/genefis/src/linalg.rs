//! The few dense operations the rule base needs, on row-major slices of a
//! `k × k` matrix. Written here rather than taken from a crate because they
//! must run in place on preallocated storage, allocation-free, in `no_std`.

use crate::real::Real;

/// Run `$body` with `$n` bound to `$k`, as a literal for k ≤ 8: the body
/// (inlined into each arm) is then compiled for that fixed size, so its
/// loops unroll and need no bounds checks. Every arm does the same
/// arithmetic in the same order.
macro_rules! fixed_k {
    ($k:expr, $n:ident => $body:expr) => {
        $crate::linalg::fixed_k!(@arms $k, $n => $body; 1 2 3 4 5 6 7 8)
    };
    (@arms $k:expr, $n:ident => $body:expr; $($lit:literal)*) => {
        match $k {
            $($lit => {
                let $n = $lit;
                $body
            })*
            $n => $body,
        }
    };
}
pub(crate) use fixed_k;

/// `dᵀ A d` for a symmetric `k × k` matrix `a`.
#[inline(always)]
pub fn quad_form<F: Real>(a: &[F], d: &[F], k: usize) -> F {
    fixed_k!(k, n => quad_form_dyn(a, d, n))
}

#[inline(always)]
fn quad_form_dyn<F: Real>(a: &[F], d: &[F], k: usize) -> F {
    // Cut to length first: the indexing below needs no bounds checks.
    let (a, d) = (&a[..k * k], &d[..k]);
    let mut acc = F::ZERO;
    for i in 0..k {
        let row = &a[i * k..i * k + k];
        let mut r = F::ZERO;
        for j in 0..k {
            r += row[j] * d[j];
        }
        acc += d[i] * r;
    }
    acc
}

/// Whether a lower bound proves that the GART+ covariance update
/// `Σ' = (1−α) S + α(1−α) d dᵀ + F` (`F = diag(floor)`, non-negative) has
/// `ln det Σ' > ln det(S + F) − x` by more than rounding can hide, given
/// `inv = (S + F)⁻¹` and `one_m = 1 − α`, `aa = α(1−α)`. With `x ≤ 0`
/// the excess of `ln det(S + F)` over a bound: the update certainly
/// exceeds that bound; with `x = 0`: it certainly grows.
///
/// With `M = S + F` and `A = (1−α) S + F = (1−α) M + α F`:
/// `det A = (1−α)^k det M det(I + c M⁻¹F)`, `c = α/(1−α)`, and `M⁻¹F` has
/// the non-negative eigenvalues of `F^½ M⁻¹ F^½`, so that determinant is
/// at least `1 + c tr(M⁻¹F)` (the floor a rule keeps does not shrink with
/// `1 − α`); `dᵀA⁻¹d ≥ dᵀM⁻¹d = q` (since `A ≤ M`). So
/// `det Σ' / det M ≥ (1−α)^k (1 + c tr(M⁻¹F)) (1 + α(1−α) q)`, and
/// `e^x ≥ (1 + x/16)^16` for `x ≥ −16`. The product must exceed 1 + 1e-3,
/// far beyond the rounding of the exact path (f32 included), so that a
/// caller skipping the factorisation on `true` decides as the
/// factorisation would.
pub fn update_certainly_grows<F: Real>(inv: &[F], floor: &[F], d: &[F], k: usize, one_m: F, aa: F, x: F) -> bool {
    let t = F::ONE + x / F::from_f64(16.0);
    if !(t > F::ZERO) || !(one_m > F::ZERO) {
        return false;
    }
    let q = quad_form(inv, d, k);
    let mut shrink = F::ONE;
    let mut trace = F::ZERO;
    for j in 0..k {
        shrink *= one_m;
        trace += inv[j * k + j] * floor[j];
    }
    let kept = F::ONE + (F::ONE - one_m) / one_m * trace.max(F::ZERO);
    let t4 = t * t * t * t;
    let bound = shrink * kept * (F::ONE + aa * q) * (t4 * t4 * t4 * t4);
    bound > F::from_f64(1.0 + 1e-3)
}

/// `ln Π x_i` of positive factors with one logarithm: the factors are
/// multiplied, and the running product is folded into the sum of logs only
/// when it nears the float range (so it never underflows or overflows).
#[derive(Debug, Clone, Copy)]
pub struct LnProduct<F> {
    sum: F,
    prod: F,
}

impl<F: Real> LnProduct<F> {
    /// The empty product (ln 1 = 0).
    pub fn new() -> Self {
        Self { sum: F::ZERO, prod: F::ONE }
    }

    /// Multiply by `x > 0`.
    #[inline]
    pub fn push(&mut self, x: F) {
        self.prod *= x;
        if self.prod < F::from_f64(1e-30) || self.prod > F::from_f64(1e30) {
            self.sum += self.prod.ln();
            self.prod = F::ONE;
        }
    }

    /// `ln Π x_i`.
    #[inline]
    pub fn ln(&self) -> F {
        self.sum + self.prod.ln()
    }

    /// `Π x_i` itself, while it has never been folded into the logarithm
    /// (it stayed within [1e-30, 1e30]); then `ln() == 0 + prod.ln()`.
    #[inline]
    pub fn product(&self) -> Option<F> {
        if self.sum == F::ZERO {
            Some(self.prod)
        } else {
            None
        }
    }
}

impl<F: Real> Default for LnProduct<F> {
    fn default() -> Self {
        Self::new()
    }
}

/// `ln det A` of a symmetric positive definite `k × k` matrix by Cholesky
/// (twice the sum of the logs of the factor's diagonal). `work` holds at
/// least `k × k` values. `None` when `A` is not positive definite.
pub fn log_det_spd<F: Real>(a: &[F], k: usize, work: &mut [F]) -> Option<F> {
    cholesky_diag_product(a, k, work).map(|p| {
        let half = p.ln();
        half + half
    })
}

/// The Cholesky factor of `A` into `work` and the product of its diagonal
/// (`sqrt(det A)`) with its logarithm not yet taken, for a caller that can
/// often decide on the product alone ([`log_det_spd`] takes it).
pub fn cholesky_diag_product<F: Real>(a: &[F], k: usize, work: &mut [F]) -> Option<LnProduct<F>> {
    fixed_k!(k, n => cholesky_dyn(a, n, work))
}

#[inline(always)]
fn cholesky_dyn<F: Real>(a: &[F], k: usize, work: &mut [F]) -> Option<LnProduct<F>> {
    let (a, l) = (&a[..k * k], &mut work[..k * k]);
    let mut diag = LnProduct::new();
    for i in 0..k {
        for j in 0..=i {
            let mut s = a[i * k + j];
            for p in 0..j {
                s -= l[i * k + p] * l[j * k + p];
            }
            if i == j {
                if !(s > F::ZERO) || !s.is_finite() {
                    return None;
                }
                let d = s.sqrt();
                l[i * k + i] = d;
                diag.push(d);
            } else {
                l[i * k + j] = s / l[j * k + j];
            }
        }
    }
    Some(diag)
}

/// `out = A⁻¹` for a symmetric positive definite `n × n` matrix by
/// Cholesky (`work` holds `n × n`); returns `ln det A`, or `None` (and
/// `out` unspecified) when `A` is not positive definite.
pub fn invert_spd<F: Real>(a: &[F], n: usize, out: &mut [F], work: &mut [F]) -> Option<F> {
    let ln_det = log_det_spd(a, n, work)?;
    invert_from_cholesky(&work[..n * n], n, out);
    Some(ln_det)
}

/// `out = A⁻¹` from the Cholesky factor `l` of `A` that [`log_det_spd`]
/// left in its `work` (the second half of [`invert_spd`], for a caller
/// that first decides on `ln det A` whether it needs the inverse).
pub fn invert_from_cholesky<F: Real>(l: &[F], n: usize, out: &mut [F]) {
    fixed_k!(n, m => invert_dyn(l, m, out))
}

#[inline(always)]
fn invert_dyn<F: Real>(l: &[F], n: usize, out: &mut [F]) {
    let (l, out) = (&l[..n * n], &mut out[..n * n]);
    // Columns of L⁻ᵀ L⁻¹: solve L Lᵀ x = e_c.
    for c in 0..n {
        let x = &mut out[c * n..(c + 1) * n];
        x.iter_mut().enumerate().for_each(|(i, v)| *v = if i == c { F::ONE } else { F::ZERO });
        solve_dyn(l, n, x);
    }
    // Exactly symmetric.
    for r in 0..n {
        for c in r + 1..n {
            let m = (out[r * n + c] + out[c * n + r]) * F::from_f64(0.5);
            out[r * n + c] = m;
            out[c * n + r] = m;
        }
    }
}

/// Solve `L Lᵀ x = b` in place for a lower-triangular Cholesky factor `l`
/// (row-major `n × n`): forward, then back substitution.
pub fn cholesky_solve<F: Real>(l: &[F], n: usize, b: &mut [F]) {
    solve_dyn(l, n, b)
}

#[inline(always)]
fn solve_dyn<F: Real>(l: &[F], n: usize, b: &mut [F]) {
    let (l, b) = (&l[..n * n], &mut b[..n]);
    for i in 0..n {
        let mut s = b[i];
        for p in 0..i {
            s -= l[i * n + p] * b[p];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for p in i + 1..n {
            s -= l[p * n + i] * b[p];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Apply `M⁻ᵀ` in place to `w = [w0, w1..wk]`, where `M = [[1, 0], [b, diag(a)]]`
/// maps an extended input `[1, z]` to `[1, a∘z + b]`:
/// `w0 ← w0 − Σ_j b_j w_j / a_j`, `w_j ← w_j / a_j`. A linear consequent so
/// mapped predicts the same at the mapped input.
pub fn remap_consequent<F: Real>(w: &mut [F], a: &[F], b: &[F]) {
    let mut w0 = w[0];
    for j in 0..a.len() {
        w[j + 1] /= a[j];
        w0 -= b[j] * w[j + 1];
    }
    w[0] = w0;
}

/// `P ← M⁻ᵀ P M⁻¹` in place for a symmetric `(k+1) × (k+1)` block with row
/// stride `stride` (the inverse information of a consequent, or a block of
/// the SMC gain), `M` as in [`remap_consequent`].
pub fn remap_information<F: Real>(p: &mut [F], stride: usize, a: &[F], b: &[F]) {
    let n = a.len() + 1;
    // Columns: P ← M⁻ᵀ P (each column is a consequent-like vector).
    for c in 0..n {
        let mut p0 = p[c];
        for j in 0..n - 1 {
            p[(j + 1) * stride + c] /= a[j];
            p0 -= b[j] * p[(j + 1) * stride + c];
        }
        p[c] = p0;
    }
    // Rows: P ← P M⁻¹ (each row likewise).
    for r in 0..n {
        remap_consequent(&mut p[r * stride..r * stride + n], a, b);
    }
    // Exactly symmetric again (the two passes round differently).
    for r in 0..n {
        for c in r + 1..n {
            let m = (p[r * stride + c] + p[c * stride + r]) * F::from_f64(0.5);
            p[r * stride + c] = m;
            p[c * stride + r] = m;
        }
    }
}

/// `ln Σ exp(a_i)` over a slice, stable for huge or tiny terms.
pub fn log_sum_exp<F: Real>(a: impl Iterator<Item = F> + Clone) -> F {
    let m = a.clone().fold(-F::MAX, |m, x| m.max(x));
    if !(m > -F::MAX) {
        return m;
    }
    let s = a.fold(F::ZERO, |s, x| s + (x - m).exp());
    m + s.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rule that is its floor alone (`S = 0`, `F = f I`), stretched by a
    /// sample: `det Σ' / det F = 1 + α(1−α) q` exactly (the floor does not
    /// shrink with 1 − α), 1.0099 here. The bound proves the growth; without
    /// the floor's term, `(1−α)^k (1 + α(1−α) q) = 0.970` at k = 4 could not.
    #[test]
    fn the_volume_bound_sees_that_the_floor_does_not_shrink() {
        let (k, f, alpha) = (4, 0.01, 0.01);
        let (one_m, aa) = (1.0 - alpha, alpha * (1.0 - alpha));
        let mut inv = [0.0; 16];
        for j in 0..k {
            inv[j * k + j] = 1.0 / f;
        }
        // q = |d|² / f = 1, so α(1−α) q = 0.0099.
        let d = [0.05, 0.05, 0.05, 0.05];
        assert!((quad_form(&inv, &d, k) - 1.0f64).abs() < 1e-12);
        assert!(update_certainly_grows(&inv, &[f; 4], &d, k, one_m, aa, 0.0));
        // Within 1e-3 of no change it does not claim growth.
        assert!(!update_certainly_grows(&inv, &[f; 4], &[0.01; 4], k, one_m, aa, 0.0));
        assert!(one_m.powi(4) * (1.0 + aa) < 1.0);
    }

    #[test]
    fn log_det_of_known_matrix() {
        let a = [4.0, 2.0, 2.0, 3.0];
        let mut w = [0.0; 4];
        let ld: f64 = log_det_spd(&a, 2, &mut w).unwrap();
        assert!((ld - 8.0f64.ln()).abs() < 1e-14);
        assert!(log_det_spd(&[1.0, 2.0, 2.0, 1.0], 2, &mut w).is_none());
        assert_eq!(quad_form(&a, &[1.0, -1.0], 2), 3.0);
    }

    #[test]
    fn inverse_of_known_matrix() {
        let a = [4.0, 2.0, 2.0, 3.0];
        let (mut out, mut w) = ([0.0; 4], [0.0; 4]);
        let ld: f64 = invert_spd(&a, 2, &mut out, &mut w).unwrap();
        assert!((ld - 8.0f64.ln()).abs() < 1e-14);
        let want = [3.0 / 8.0, -2.0 / 8.0, -2.0 / 8.0, 4.0 / 8.0];
        for (g, w) in out.iter().zip(want) {
            assert!((g - w).abs() < 1e-15);
        }
    }

    #[test]
    fn remapped_consequent_and_information_are_the_affine_transforms() {
        // x_e' = M x_e with M = [[1, 0, 0], [b1, a1, 0], [b2, 0, a2]].
        let (a, b) = ([0.5, 2.0], [0.1, -0.3]);
        let m = [[1.0, 0.0, 0.0], [b[0], a[0], 0.0], [b[1], 0.0, a[1]]];
        let mut w = [0.7, -1.2, 0.4];
        let x = [1.0, 0.3, -0.6];
        let y: f64 = w.iter().zip(&x).map(|(a, b)| a * b).sum();
        remap_consequent(&mut w, &a, &b);
        let mx: [f64; 3] = core::array::from_fn(|r| (0..3).map(|c| m[r][c] * x[c]).sum());
        let y2: f64 = w.iter().zip(&mx).map(|(a, b)| a * b).sum();
        assert!((y - y2).abs() < 1e-15);
        // P' = (M H Mᵀ)⁻¹ for P = H⁻¹: check M P' Mᵀ... i.e. Mᵀ P' M = P.
        let mut p = [2.0, 0.3, -0.1, 0.3, 1.0, 0.2, -0.1, 0.2, 0.5];
        let orig = p;
        remap_information(&mut p, 3, &a, &b);
        for r in 0..3 {
            for c in 0..3 {
                let mut s = 0.0;
                for i in 0..3 {
                    for j in 0..3 {
                        s += m[i][r] * p[i * 3 + j] * m[j][c];
                    }
                }
                assert!((s - orig[r * 3 + c]).abs() < 1e-14, "({r},{c}): {s} vs {}", orig[r * 3 + c]);
            }
        }
    }

    #[test]
    fn log_sum_exp_is_stable() {
        let v = [-1000.0f64, -1000.0];
        let r = log_sum_exp(v.iter().copied());
        assert!((r - (-1000.0 + 2.0f64.ln())).abs() < 1e-12);
        let v = [800.0f64, 0.0];
        assert!((log_sum_exp(v.iter().copied()) - 800.0).abs() < 1e-12);
    }
}
