//! The few dense operations the rule base needs, on row-major slices of a
//! `k × k` matrix. Written here rather than taken from a crate because they
//! must run in place on preallocated storage, allocation-free, in `no_std`.

use crate::real::Real;

/// `dᵀ A d` for a symmetric `k × k` matrix `a`.
#[inline]
pub fn quad_form<F: Real>(a: &[F], d: &[F], k: usize) -> F {
    let mut acc = F::ZERO;
    for i in 0..k {
        let mut row = F::ZERO;
        for j in 0..k {
            row += a[i * k + j] * d[j];
        }
        acc += d[i] * row;
    }
    acc
}

/// `out = A x` for an `n × n` row-major matrix with row stride `stride`.
#[inline]
pub fn matvec<F: Real>(a: &[F], x: &[F], out: &mut [F], n: usize, stride: usize) {
    for i in 0..n {
        let row = &a[i * stride..i * stride + n];
        let mut acc = F::ZERO;
        for j in 0..n {
            acc += row[j] * x[j];
        }
        out[i] = acc;
    }
}

/// `ln det A` of a symmetric positive definite `k × k` matrix by Cholesky
/// (twice the sum of the logs of the factor's diagonal). `work` holds at
/// least `k × k` values. `None` when `A` is not positive definite.
pub fn log_det_spd<F: Real>(a: &[F], k: usize, work: &mut [F]) -> Option<F> {
    let l = &mut work[..k * k];
    // ln Π d_i with one logarithm: multiply the diagonal, and fold the
    // running product into the sum only when it nears the float range.
    let mut log_det = F::ZERO;
    let mut prod = F::ONE;
    let (lo, hi) = (F::from_f64(1e-30), F::from_f64(1e30));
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
                prod *= d;
                if prod < lo || prod > hi {
                    log_det += prod.ln();
                    prod = F::ONE;
                }
            } else {
                l[i * k + j] = s / l[j * k + j];
            }
        }
    }
    let log_det = log_det + prod.ln();
    Some(log_det + log_det)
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
    fn log_sum_exp_is_stable() {
        let v = [-1000.0f64, -1000.0];
        let r = log_sum_exp(v.iter().copied());
        assert!((r - (-1000.0 + 2.0f64.ln())).abs() < 1e-12);
        let v = [800.0f64, 0.0];
        assert!((log_sum_exp(v.iter().copied()) - 800.0).abs() < 1e-12);
    }
}
