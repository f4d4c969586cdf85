//! Facts of both consequent learners.

#[cfg(all(feature = "std", target_arch = "x86_64"))]
use super::kernel::pass_avx;
use super::kernel::{pass, pass_sym};
use super::*;
use alloc::vec;
use alloc::vec::Vec;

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

/// The symmetric pass equals the full one bit for bit on a symmetric G, at
/// every size around the blocks of four, with and without a leak.
fn sym_pass_matches_full<F: Real>() {
    for n in [1, 2, 3, 4, 5, 7, 8, 9, 12, 13, 47, 48] {
        let (raw, psi, v) = pass_inputs::<F>(n, 0x2545_f491_4f6c_dd1d ^ n as u64);
        let s = n + 3;
        let mut g0 = vec![F::ZERO; s * s];
        for r in 0..n {
            for c in r..n {
                g0[r * s + c] = raw[r * n + c];
                g0[c * s + r] = raw[r * n + c];
            }
        }
        for (keep, add) in [(F::ONE, F::ZERO), (F::from_f64(0.999), F::from_f64(0.002))] {
            let (mut ga, mut gb) = (g0.clone(), g0.clone());
            let (mut ya, mut yb) = (vec![F::ZERO; n], vec![F::ZERO; n]);
            let qa = pass(&mut ga, s, &psi, Some((&v[..], keep, add)), &mut ya);
            let qb = pass_sym(&mut gb, s, &psi, Some((&v[..], keep, add)), &mut yb);
            assert_eq!(qa.to_f64().to_bits(), qb.to_f64().to_bits(), "n {n}");
            assert!(ga.iter().zip(&gb).all(|(a, b)| a.to_f64().to_bits() == b.to_f64().to_bits()), "n {n}");
            assert!(ya.iter().zip(&yb).all(|(a, b)| a.to_f64().to_bits() == b.to_f64().to_bits()), "n {n}");
            for r in 0..n {
                for c in 0..n {
                    assert_eq!(
                        gb[r * s + c].to_f64().to_bits(),
                        gb[c * s + r].to_f64().to_bits(),
                        "n {n}: G stays symmetric"
                    );
                }
            }
        }
    }
}

#[test]
fn the_symmetric_pass_is_the_full_pass_bit_for_bit() {
    sym_pass_matches_full::<f64>();
    sym_pass_matches_full::<f32>();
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
