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

/// [`pass`], with AVX where the CPU has it (detected once, at run time).
pub(super) fn pass_dispatch<F: Real>(g: &mut [F], s: usize, psi: &[F], pend: Pending<'_, F>, gpsi: &mut [F]) -> F {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: AVX support was just detected.
        return unsafe { pass_avx(g, s, psi, pend, gpsi) };
    }
    pass(g, s, psi, pend, gpsi)
}
