//! The two passes over the SMC's gain matrix G, portable and with AVX (the
//! same numbers, bit for bit): the product `Hψ` every step, and the settle
//! `H ← γ H + δ I − Σ_k u_k u_kᵀ` once every [`TERMS`] steps.

use crate::real::Real;

/// How many rank-one downdates G keeps aside before it settles them into
/// its matrix: the step's product then costs one multiply-add per entry,
/// and the settle `3 TERMS` per entry of one triangle once every `TERMS`
/// steps. 8 is the cheapest of 4, 8 and 16: the mean 16-rule step on the
/// Cortex-M4F takes 32,760, 31,360 and 32,360 instructions (more terms
/// cost more products with them, fewer cost more settles).
pub const TERMS: usize = 8;

/// A kept downdate's entries, and the coefficients `f_k w_kᵀψ`, below this
/// are taken as zero: products of two of them would be subnormal in `f32`.
#[inline(always)]
pub(super) fn tiny_term<F: Real>() -> F {
    F::from_f64(1e-19)
}

/// `y = H ψ` over the `n × n` block of H (row stride `s`). Four partial
/// sums per row: a single accumulator makes the product a chain of
/// dependent additions (latency-bound, 4× slower on x86). Two rows at a
/// time, so that each ψ entry is loaded once for both (each row's sums
/// are the same numbers as alone).
#[inline(always)]
pub(super) fn product<F: Real>(h: &[F], s: usize, psi: &[F], y: &mut [F]) {
    let n = psi.len();
    let split = n - n % 4;
    let (psi4, psi_rest) = psi.split_at(split);
    let sum = |acc: [F; 4], tail: F| (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
    let mut r = 0;
    while r + 2 <= n {
        let (a, b) = (&h[r * s..r * s + n], &h[(r + 1) * s..(r + 1) * s + n]);
        let (a4, a_rest) = a.split_at(split);
        let (b4, b_rest) = b.split_at(split);
        let (mut acc_a, mut acc_b) = ([F::ZERO; 4], [F::ZERO; 4]);
        let (mut tail_a, mut tail_b) = (F::ZERO, F::ZERO);
        for ((ga, gb), p4) in a4.chunks_exact(4).zip(b4.chunks_exact(4)).zip(psi4.chunks_exact(4)) {
            for l in 0..4 {
                acc_a[l] += ga[l] * p4[l];
                acc_b[l] += gb[l] * p4[l];
            }
        }
        for ((ga, gb), p) in a_rest.iter().zip(b_rest).zip(psi_rest) {
            tail_a += *ga * *p;
            tail_b += *gb * *p;
        }
        y[r] = sum(acc_a, tail_a);
        y[r + 1] = sum(acc_b, tail_b);
        r += 2;
    }
    if r < n {
        let (a4, a_rest) = h[r * s..r * s + n].split_at(split);
        let mut acc = [F::ZERO; 4];
        let mut tail = F::ZERO;
        for (g4, p4) in a4.chunks_exact(4).zip(psi4.chunks_exact(4)) {
            for l in 0..4 {
                acc[l] += g4[l] * p4[l];
            }
        }
        for (g, p) in a_rest.iter().zip(psi_rest) {
            tail += *g * *p;
        }
        y[r] = sum(acc, tail);
    }
}

/// [`product`] compiled for AVX: the four partial sums become one 128- or
/// 256-bit register. Separate multiplies and adds (no FMA), in the same
/// order, so the numbers are bit-identical to the portable build.
///
/// # Safety
/// The CPU must support AVX.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
#[target_feature(enable = "avx")]
pub(super) unsafe fn product_avx<F: Real>(h: &[F], s: usize, psi: &[F], y: &mut [F]) {
    product(h, s, psi, y)
}

/// [`product`], with AVX where the CPU has it (detected once, at run time).
pub(super) fn product_dispatch<F: Real>(h: &[F], s: usize, psi: &[F], y: &mut [F]) {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: AVX support was just detected.
        return unsafe { product_avx(h, s, psi, y) };
    }
    product(h, s, psi, y)
}

/// One settled entry `(r, c)`: `γ h − Σ_k u_k[r] u_k[c]` in the order of
/// k, off the diagonal set to zero below [`Real::TINY_G`] (so that later
/// products `H ψ` are never subnormal), on it `+ δ`. `ur` and `uc` hold
/// the terms' entries of rows r and c, scaled by `√f_k`; a slot holding no
/// term is zero in both, and `x − 0 · 0` is `x`. The products
/// `u_k[r] u_k[c]` and `u_k[c] u_k[r]` are the same number, so the settled
/// H is exactly symmetric.
#[inline(always)]
pub(super) fn settled<F: Real>(h: F, ur: &[F; TERMS], uc: &[F; TERMS], gamma: F, delta: F, diagonal: bool) -> F {
    let mut x = gamma * h;
    for k in 0..TERMS {
        x -= ur[k] * uc[k];
    }
    if diagonal {
        x + delta
    } else if F::TINY_G > F::ZERO && x.abs() < F::TINY_G {
        // The first test is a constant: the flush costs nothing where it is off.
        F::ZERO
    } else {
        x
    }
}

/// Row `r` of terms held entry-major (`u[r * TERMS + k]`), in place.
#[inline(always)]
pub(super) fn row<F: Real>(u: &[F], r: usize) -> &[F; TERMS] {
    u[r * TERMS..(r + 1) * TERMS].try_into().expect("a row of TERMS entries")
}

/// Settle the `n × n` block of H (row stride `s`): every entry of the
/// upper triangle by [`settled`], written to both its places. `u` holds
/// the terms entry-major, scaled by `√f_k`.
pub(super) fn settle<F: Real>(h: &mut [F], s: usize, n: usize, u: &[F], gamma: F, delta: F) {
    if n == 0 {
        return;
    }
    // Every index below is < (n − 1) s + n for h and < n TERMS for u.
    assert!(n <= s && h.len() >= (n - 1) * s + n && u.len() >= n * TERMS);
    let hp = h.as_mut_ptr();
    // SAFETY: the assertion bounds every offset; h is only written here.
    unsafe {
        for r in 0..n {
            let ur = *row(u, r);
            let d = hp.add(r * s + r);
            *d = settled(*d, &ur, &ur, gamma, delta, true);
            // Walk along row r and down column r together.
            let (mut along, mut down) = (d.add(1), d.add(s));
            for c in r + 1..n {
                let uc: &[F; TERMS] = &*(u.as_ptr().add(c * TERMS) as *const [F; TERMS]);
                let x = settled(*along, &ur, uc, gamma, delta, false);
                *along = x;
                *down = x;
                along = along.add(1);
                down = down.add(s);
            }
        }
    }
}

/// `Gψ = γ Hψ + δ ψ − Σ_k (f_k w_kᵀψ) w_k` over the first `C` kept terms
/// (the slots after them are empty: zero), from `y = Hψ` in place; returns
/// `ψᵀ Gψ`. `f_k w_kᵀψ` below 1e-19 is taken as zero, so that no product
/// below is subnormal in `f32`.
#[inline(always)]
fn correct_with<F: Real, const C: usize>(w: &[F], f: &[F], psi: &[F], gamma: F, delta: F, y: &mut [F]) -> F {
    let n = psi.len();
    let mut t = [F::ZERO; C];
    for (r, &p) in psi.iter().enumerate() {
        let u = row(w, r);
        for k in 0..C {
            t[k] += u[k] * p;
        }
    }
    let tiny = tiny_term::<F>();
    for k in 0..C {
        let x = f[k] * t[k];
        t[k] = if x.abs() < tiny { F::ZERO } else { x };
    }
    let mut q = F::ZERO;
    for r in 0..n {
        let u = row(w, r);
        let mut v = gamma * y[r] + delta * psi[r];
        for k in 0..C {
            v -= t[k] * u[k];
        }
        y[r] = v;
        q += psi[r] * v;
    }
    q
}

/// [`correct_with`] for `count` kept terms (each count its own loop, so
/// that a step with few terms pays for few).
pub(super) fn correct<F: Real>(w: &[F], f: &[F], count: usize, psi: &[F], gamma: F, delta: F, y: &mut [F]) -> F {
    match count {
        0 => correct_with::<F, 0>(w, f, psi, gamma, delta, y),
        1 => correct_with::<F, 1>(w, f, psi, gamma, delta, y),
        2 => correct_with::<F, 2>(w, f, psi, gamma, delta, y),
        3 => correct_with::<F, 3>(w, f, psi, gamma, delta, y),
        4 => correct_with::<F, 4>(w, f, psi, gamma, delta, y),
        5 => correct_with::<F, 5>(w, f, psi, gamma, delta, y),
        6 => correct_with::<F, 6>(w, f, psi, gamma, delta, y),
        7 => correct_with::<F, 7>(w, f, psi, gamma, delta, y),
        _ => correct_with::<F, TERMS>(w, f, psi, gamma, delta, y),
    }
}
