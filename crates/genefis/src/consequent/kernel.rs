//! The inner pass of the SMC's G update, portable and with AVX (the same
//! numbers, bit for bit).

use crate::real::Real;

/// A downdate `G ← keep (G − v vᵀ) + add I` still to apply: `(v, keep, add)`.
pub(super) type Pending<'a, F> = Option<(&'a [F], F, F)>;

/// One entry of the pending step `G ← keep (G − v vᵀ) + add I` (off the
/// diagonal; the diagonal adds `add` after): `(x − a b) keep`, with what
/// falls below [`Real::TINY_G`] set to zero.
#[inline(always)]
pub(super) fn pending_entry<F: Real>(x: F, a: F, b: F, keep: F) -> F {
    let x = (x - a * b) * keep;
    // The first test is a constant: the flush costs nothing where it is off.
    if F::TINY_G > F::ZERO && x.abs() < F::TINY_G {
        F::ZERO
    } else {
        x
    }
}

/// One pass over the `n × n` block of G (row stride `s`): apply a pending
/// downdate `G ← G − v vᵀ` when `pend = Some(v)`, and compute `Gψ` and
/// `ψᵀGψ`. Four partial sums per row: a single accumulator makes the
/// product a chain of dependent additions (latency-bound, 4× slower).
#[inline(always)]
pub(super) fn pass<F: Real>(g: &mut [F], s: usize, psi: &[F], pend: Pending<'_, F>, gpsi: &mut [F]) -> F {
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

/// Add `v` to partial sum `l mod 4` (constant indices, so the four sums
/// stay in registers).
#[cfg_attr(any(target_arch = "x86_64", target_arch = "aarch64"), allow(dead_code))]
#[inline(always)]
fn add_to<F: Real>(acc: &mut [F; 4], l: usize, v: F) {
    match l & 3 {
        0 => acc[0] += v,
        1 => acc[1] += v,
        2 => acc[2] += v,
        _ => acc[3] += v,
    }
}

/// [`pass`] for CPUs without vector units (a Cortex-M4F): G is exactly
/// symmetric (every update keeps it so: `v_r v_c` is the same number as
/// `v_c v_r`), so only the upper triangle is downdated, each entry written
/// to both its places; row `r` reads its entries left of the diagonal as
/// they were written by the rows above. The same entries, the same sums in
/// the same order: the same bits as [`pass`] (tested), with about half the
/// downdates.
#[cfg_attr(any(target_arch = "x86_64", target_arch = "aarch64"), allow(dead_code))]
#[inline(always)]
pub(super) fn pass_sym<F: Real>(g: &mut [F], s: usize, psi: &[F], pend: Pending<'_, F>, gpsi: &mut [F]) -> F {
    let Some((v, keep, add)) = pend else {
        return pass(g, s, psi, None, gpsi);
    };
    let n = psi.len();
    if n == 0 {
        return F::ZERO;
    }
    // Every index below is < n for v, psi, gpsi and < (n − 1) s + n for g.
    assert!(n <= s && g.len() >= (n - 1) * s + n && v.len() >= n && gpsi.len() >= n);
    let split = n - n % 4;
    let mut q = F::ZERO;
    let gp = g.as_mut_ptr();
    // SAFETY: the assertion above bounds every offset; the only writes are
    // to g and gpsi, which nothing else borrows here.
    unsafe {
        let at = |i: usize| -> F { *gp.add(i) };
        let put = |i: usize, x: F| *gp.add(i) = x;
        let p = |c: usize| -> F { *psi.get_unchecked(c) };
        let vv = |c: usize| -> F { *v.get_unchecked(c) };
        for r in 0..n {
            let rs = r * s;
            let mut acc = [F::ZERO; 4];
            let mut tail = F::ZERO;
            // Left of the diagonal: final already (written by the rows above).
            let lo = r.min(split) / 4 * 4;
            let mut c = 0;
            while c < lo {
                for l in 0..4 {
                    acc[l] += at(rs + c + l) * p(c + l);
                }
                c += 4;
            }
            for c in lo..r {
                let x = at(rs + c) * p(c);
                if c < split {
                    add_to(&mut acc, c, x);
                } else {
                    tail += x;
                }
            }
            // The diagonal and right of it: downdated, written to both places.
            let a = vv(r);
            let head = (r.div_ceil(4) * 4).min(split).max(r);
            for c in r..head {
                let x = pending_entry(at(rs + c), a, vv(c), keep);
                put(rs + c, x);
                put(c * s + r, x);
                add_to(&mut acc, c, x * p(c));
            }
            let body = head.max(split);
            // Pointers walked along row r and down column r (one add each
            // per entry: indexing both made LLVM keep a base per lane).
            let mut rp = gp.add(rs + head);
            let mut cp = gp.add(head * s + r);
            let mut vp = v.as_ptr().add(head);
            let mut pp = psi.as_ptr().add(head);
            let mut c = head;
            while c < body {
                for slot in acc.iter_mut() {
                    let x = pending_entry(*rp, a, *vp, keep);
                    *rp = x;
                    *cp = x;
                    *slot += x * *pp;
                    rp = rp.add(1);
                    cp = cp.add(s);
                    vp = vp.add(1);
                    pp = pp.add(1);
                }
                c += 4;
            }
            for c in body..n {
                let x = pending_entry(at(rs + c), a, vv(c), keep);
                put(rs + c, x);
                put(c * s + r, x);
                tail += x * p(c);
            }
            put(rs + r, at(rs + r) + add);
            tail += add * p(r);
            let y = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
            *gpsi.get_unchecked_mut(r) = y;
            q += p(r) * y;
        }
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
pub(super) unsafe fn pass_avx<F: Real>(g: &mut [F], s: usize, psi: &[F], pend: Pending<'_, F>, gpsi: &mut [F]) -> F {
    pass(g, s, psi, pend, gpsi)
}

/// [`pass`], with AVX where the CPU has it (detected once, at run time);
/// [`pass_sym`] on CPUs without vector units.
pub(super) fn pass_dispatch<F: Real>(g: &mut [F], s: usize, psi: &[F], pend: Pending<'_, F>, gpsi: &mut [F]) -> F {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: AVX support was just detected.
        return unsafe { pass_avx(g, s, psi, pend, gpsi) };
    }
    #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
    return pass(g, s, psi, pend, gpsi);
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    return pass_sym(g, s, psi, pend, gpsi);
}
