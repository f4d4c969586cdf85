//! Facts of both consequent learners.

#[cfg(all(feature = "std", target_arch = "x86_64"))]
use super::kernel::product_avx;
use super::kernel::{product, settle, TERMS};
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
    let v = (0..n * TERMS).map(|_| next()).collect();
    (g, psi, v)
}

fn product_matches_direct<F: Real>() {
    for n in [1, 3, 4, 5, 47, 48] {
        let s = n + 2;
        let (raw, psi, _) = pass_inputs::<F>(s, 0x9e37_79b9_7f4a_7c15 ^ n as u64);
        let mut y = vec![F::ZERO; n];
        product(&raw, s, &psi[..n], &mut y);
        // Direct, with the same four partial sums.
        for r in 0..n {
            let mut acc = [F::ZERO; 4];
            let mut tail = F::ZERO;
            for c in 0..n {
                if c < n - n % 4 {
                    acc[c % 4] += raw[r * s + c] * psi[c];
                } else {
                    tail += raw[r * s + c] * psi[c];
                }
            }
            let yr = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
            assert_eq!(y[r].to_f64().to_bits(), yr.to_f64().to_bits(), "n {n}");
        }
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::is_x86_feature_detected!("avx") {
            let mut y2 = vec![F::ZERO; n];
            // SAFETY: AVX support was just detected.
            unsafe { product_avx(&raw, s, &psi[..n], &mut y2) };
            assert!(y2.iter().zip(&y).all(|(a, b)| a.to_f64().to_bits() == b.to_f64().to_bits()), "n {n}");
        }
    }
}

#[test]
fn the_product_is_the_four_sum_product_bit_for_bit_and_avx_agrees() {
    product_matches_direct::<f64>();
    product_matches_direct::<f32>();
}

/// The settle writes `γ h − Σ u_k[r] u_k[c] (+ δ)` into both places of
/// every entry, with tiny entries off the diagonal set to zero, and leaves
/// a symmetric H symmetric.
fn settle_is_the_formula<F: Real>() {
    for n in [1, 2, 5, 48] {
        let s = n + 1;
        let (raw, _, u) = pass_inputs::<F>(s, 0x2545_f491_4f6c_dd1d ^ n as u64);
        let mut h = vec![F::ZERO; s * s];
        for r in 0..n {
            for c in r..n {
                h[r * s + c] = raw[r * s + c];
                h[c * s + r] = raw[r * s + c];
            }
        }
        if n > 1 {
            // One entry that the terms cancel to below TINY_G in f32.
            let x = u[0] * u[TERMS];
            h[1] = x;
            h[s] = x;
        }
        for count in [0, 1, TERMS] {
            let (gamma, delta) = (F::from_f64(0.97), F::from_f64(0.003));
            // Slots from `count` on hold no term: zero.
            let uu: Vec<F> = (0..n * TERMS).map(|i| if i % TERMS < count { u[i] } else { F::ZERO }).collect();
            let mut got = h.clone();
            settle(&mut got, s, n, &uu, gamma, delta);
            for r in 0..n {
                for c in 0..n {
                    let (lo, hi) = (r.min(c), r.max(c));
                    let mut x = gamma * h[lo * s + hi];
                    for k in 0..count {
                        x -= uu[lo * TERMS + k] * uu[hi * TERMS + k];
                    }
                    let want = if r == c {
                        x + delta
                    } else if x.abs() < F::TINY_G {
                        F::ZERO
                    } else {
                        x
                    };
                    assert_eq!(got[r * s + c].to_f64().to_bits(), want.to_f64().to_bits(), "n {n} count {count}");
                }
            }
        }
    }
}

#[test]
fn the_settle_is_its_formula_and_keeps_g_symmetric() {
    settle_is_the_formula::<f64>();
    settle_is_the_formula::<f32>();
}

/// The law applied one downdate at a time, in f64, with G as a plain
/// matrix: the reference the kept terms must equal up to rounding.
fn eager_reference(
    p: SmcParams<f64>,
    k1: usize,
    rules: usize,
    steps: &[(Vec<f64>, Vec<f64>, f64)],
) -> (Vec<f64>, Vec<f64>) {
    let n = k1 * rules;
    let mut g = vec![0.0; n * n];
    for r in 0..n {
        g[r * n + r] = p.g0;
    }
    let mut omega = vec![0.0; n];
    for (lambda, x_e, sigma) in steps {
        let psi: Vec<f64> = (0..n).map(|i| lambda[i / k1] * x_e[i % k1]).collect();
        let gpsi: Vec<f64> = (0..n).map(|r| (0..n).map(|c| g[r * n + c] * psi[c]).sum()).collect();
        let q: f64 = (0..n).map(|r| psi[r] * gpsi[r]).sum();
        let c = p.dt / (1.0 + p.dt * q);
        for r in 0..n {
            omega[r] -= c * sigma * gpsi[r];
        }
        let b = (p.dt * p.leak).min(1.0);
        for r in 0..n {
            for cc in 0..n {
                let x = (g[r * n + cc] - c * gpsi[r] * gpsi[cc]) * (1.0 - b);
                g[r * n + cc] = if r == cc { x + b * p.g0 } else { x };
            }
        }
    }
    (g, omega)
}

#[test]
fn kept_terms_equal_applying_every_downdate_at_once() {
    let p = SmcParams { dt: 0.01, g0: 1.0, weight_limit: 100.0, leak: 0.5 };
    let (k1, rules) = (3, 5);
    let mut x = 0x1234_5678_9abc_def1u64;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    // 3 TERMS + 3 steps: settles on the way and terms kept at the end.
    let steps: Vec<_> = (0..3 * TERMS + 3)
        .map(|_| {
            let raw: Vec<f64> = (0..rules).map(|_| next() + 0.01).collect();
            let sum: f64 = raw.iter().sum();
            let lambda: Vec<f64> = raw.iter().map(|v| v / sum).collect();
            let x_e = vec![1.0, 4.0 * next() - 2.0, 4.0 * next() - 2.0];
            (lambda, x_e, 2.0 * next() - 1.0)
        })
        .collect();
    let mut s = Smc::<f64>::new(k1 - 1, rules, p);
    for _ in 0..rules {
        s.add_rule(None);
    }
    for (lambda, x_e, sigma) in &steps {
        s.update(lambda, x_e, *sigma);
    }
    assert!(s.count > 0 && s.count < TERMS, "terms kept at the end");
    let (g, omega) = eager_reference(p, k1, rules, &steps);
    let n = k1 * rules;
    for r in 0..n {
        for c in 0..n {
            assert!((s.g(r, c) - g[r * n + c]).abs() < 1e-13, "G[{r}][{c}] {} against {}", s.g(r, c), g[r * n + c]);
        }
        assert!((s.omega()[r] - omega[r]).abs() < 1e-13, "ω[{r}]");
    }
}

#[test]
fn deferred_downdate_reads_and_settles_the_same() {
    let p = SmcParams { dt: 0.01, g0: 2.0, weight_limit: 100.0, leak: 0.5 };
    let mut s = Smc::<f64>::new(2, 3, p);
    s.add_rule(None);
    s.add_rule(None);
    for k in 0..3 {
        s.update(&[0.7, 0.3], &[1.0, 0.2 * k as f64, -0.4], 0.5);
    }
    assert_eq!(s.count, 3);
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
