//! GENEFIS as a regressor on data streams, and its invariants.

use genefis::linalg::log_det_spd;
use genefis::{Consequent, FwgrlsParams, Genefis, GenefisParams, Regressor, Scaling, SmcParams};
use proptest::prelude::*;

/// A small deterministic generator (xorshift64*), so the streams are fixed.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Recursive least squares on `[1, x]`: the linear baseline.
struct Rls {
    p: Vec<f64>,
    w: Vec<f64>,
}
impl Rls {
    fn new(n: usize) -> Self {
        let mut p = vec![0.0; n * n];
        for i in 0..n {
            p[i * n + i] = 1e5;
        }
        Self { p, w: vec![0.0; n] }
    }
    fn learn(&mut self, x: &[f64], y: f64) -> f64 {
        let n = x.len();
        let px: Vec<f64> = (0..n).map(|r| (0..n).map(|c| self.p[r * n + c] * x[c]).sum()).collect();
        let den = 1.0 + x.iter().zip(&px).map(|(a, b)| a * b).sum::<f64>();
        let pred: f64 = x.iter().zip(&self.w).map(|(a, b)| a * b).sum();
        for r in 0..n {
            self.w[r] += px[r] / den * (y - pred);
            for c in 0..n {
                self.p[r * n + c] -= px[r] * px[c] / den;
            }
        }
        pred
    }
}

fn smooth(x1: f64, x2: f64) -> f64 {
    (std::f64::consts::PI * x1).sin() * (0.5 * std::f64::consts::PI * x2).cos() + 0.3 * x2 * x2
}

#[test]
fn beats_recursive_least_squares_on_a_smooth_surface() {
    let mut rng = Rng(0x5eed);
    let mut reg =
        Regressor::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Fixed(vec![(-1.0, 1.0); 2])).unwrap();
    let mut rls = Rls::new(3);
    let (mut se_g, mut se_r) = (0.0, 0.0);
    for _ in 0..5000 {
        let (x1, x2) = (2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0);
        let y = smooth(x1, x2);
        let (p, _) = reg.learn_one(&[x1, x2], y).unwrap();
        se_g += (p - y).powi(2);
        se_r += (rls.learn(&[1.0, x1, x2], y) - y).powi(2);
    }
    let (rmse_g, rmse_r) = ((se_g / 5000.0).sqrt(), (se_r / 5000.0).sqrt());
    let rules = reg.model().len();
    println!("prequential RMSE: GENEFIS {rmse_g:.4} with {rules} rules, RLS {rmse_r:.4}");
    // Default parameters (R_max = 32).
    assert!(rmse_g < 0.6 * rmse_r, "GENEFIS {rmse_g} vs RLS {rmse_r}");
    assert!((2..=32).contains(&rules), "{rules} rules");
}

#[allow(clippy::needless_range_loop)] // Gauss–Jordan reads as written.
/// A one-rule model without pruning is recursive least squares: on a
/// noisy linear target its weights reach the batch least-squares solution.
#[test]
fn one_rule_reaches_the_batch_least_squares_weights() {
    let params = GenefisParams { r_max: 1, pruning: genefis::Pruning::Off, ..GenefisParams::new(3) };
    let fw = FwgrlsParams { drift_ratio: 0.0, ..FwgrlsParams::default() };
    let mut reg = Regressor::new(params, fw, Scaling::Fixed(vec![(-1.0, 1.0); 3])).unwrap();
    let mut rng = Rng(99);
    let mut xtx = [[0.0f64; 4]; 4];
    let mut xty = [0.0f64; 4];
    for _ in 0..2000 {
        let x = [2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0];
        let y = 0.3 + 1.5 * x[0] - 0.7 * x[1] + 0.2 * x[2] + 0.1 * (rng.uniform() - 0.5);
        reg.learn_one(&x, y).unwrap();
        let xe = [1.0, x[0], x[1], x[2]];
        for r in 0..4 {
            for c in 0..4 {
                xtx[r][c] += xe[r] * xe[c];
            }
            xty[r] += xe[r] * y;
        }
    }
    // Solve the normal equations by Gauss–Jordan elimination.
    let mut a = xtx;
    let mut w = xty;
    for p in 0..4 {
        for r in 0..4 {
            if r != p {
                let f = a[r][p] / a[p][p];
                for c in 0..4 {
                    a[r][c] -= f * a[p][c];
                }
                w[r] -= f * w[p];
            }
        }
    }
    let w: Vec<f64> = (0..4).map(|i| w[i] / a[i][i]).collect();
    let got = reg.model().learner().weights(0);
    for (g, want) in got.iter().zip(&w) {
        assert!((g - want).abs() < 1e-6, "weights {got:?} vs least squares {w:?}");
    }
}

#[test]
fn identifies_the_narendra_plant() {
    // y(k+1) = y/(1 + y²) + u³, u = sin(2πk/100), inputs [y(k), u(k)].
    let mut data = Vec::new();
    let mut y = 0.0f64;
    for k in 0..5200 {
        let u = (2.0 * std::f64::consts::PI * k as f64 / 100.0).sin();
        let next = y / (1.0 + y * y) + u * u * u;
        data.push(([y, u], next));
        y = next;
    }
    // The regression preset with R_max = 10 (the bound). With the
    // spec defaults (k_e = 0.1 g) ERS pruning keeps only the 2–3 largest
    // rules here and the test RMSE is about 0.59 (see the issue note).
    let params = GenefisParams { r_max: 10, ..GenefisParams::new(2) };
    let mut reg =
        Regressor::new(params, FwgrlsParams::default(), Scaling::Fixed(vec![(-2.0, 2.0), (-1.0, 1.0)])).unwrap();
    for (x, t) in &data[..5000] {
        reg.learn_one(x, *t).unwrap();
    }
    let se: f64 = data[5000..].iter().map(|(x, t)| (reg.predict(x).unwrap() - t).powi(2)).sum();
    let rmse = (se / 200.0).sqrt();
    println!("Narendra plant: test RMSE {rmse:.4} with {} rules", reg.model().len());
    assert!(rmse < 0.05, "test RMSE {rmse}");
    assert!(reg.model().len() <= 10);
}

#[cfg(feature = "serde")]
#[test]
fn snapshot_restores_an_identical_learner() {
    let mut reg = Regressor::<f64>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
    let mut rng = Rng(7);
    for _ in 0..500 {
        let (a, b) = (rng.uniform(), rng.uniform());
        reg.learn_one(&[a, b], smooth(a, b)).unwrap();
    }
    let json = serde_json::to_string(&reg).unwrap();
    let mut copy: Regressor<f64> = serde_json::from_str(&json).unwrap();
    assert_eq!(copy, reg);
    for _ in 0..200 {
        let (a, b) = (rng.uniform(), rng.uniform());
        let y = smooth(a, b);
        let (p1, _) = reg.learn_one(&[a, b], y).unwrap();
        let (p2, _) = copy.learn_one(&[a, b], y).unwrap();
        assert_eq!(p1.to_bits(), p2.to_bits());
    }
}

#[test]
fn f32_learner_tracks_the_f64_one() {
    let mut r64 = Regressor::<f64>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
    let mut r32 = Regressor::<f32>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
    let mut rng = Rng(11);
    let (mut se64, mut se32) = (0.0, 0.0);
    for _ in 0..3000 {
        let (a, b) = (2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0);
        let y = smooth(a, b);
        se64 += (r64.learn_one(&[a, b], y).unwrap().0 - y).powi(2);
        se32 += (r32.learn_one(&[a as f32, b as f32], y as f32).unwrap().0 as f64 - y).powi(2);
    }
    let (e64, e32) = ((se64 / 3000.0).sqrt(), (se32 / 3000.0).sqrt());
    assert!(e32.is_finite() && e32 < 1.5 * e64 + 0.02, "f32 {e32} vs f64 {e64}");
}

fn is_spd(m: &[f64], k: usize) -> bool {
    let sym = (0..k).all(|r| (0..k).all(|c| m[r * k + c] == m[c * k + r]));
    let mut w = vec![0.0; k * k];
    sym && log_det_spd(m, k, &mut w).is_some()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn covariances_stay_spd_and_rules_bounded(
        stream in proptest::collection::vec((-3.0..3.0f64, -3.0..3.0f64, -5.0..5.0f64), 1..400),
        r_max in 1usize..8,
        exp in -150i32..150,
        constant in proptest::bool::ANY,
    ) {
        let scale = 10f64.powi(exp);
        let params = GenefisParams { r_max, ..GenefisParams::new(2) };
        let mut reg = Regressor::new(params, FwgrlsParams::default(), Scaling::Online).unwrap();
        for (i, &(a, b, y)) in stream.iter().enumerate() {
            let x = if constant { [scale, -scale] } else { [a * scale, b * scale] };
            let (p, info) = reg.learn_one(&x, y * scale).unwrap();
            prop_assert!(p.is_finite(), "prediction {} at sample {}", p, i);
            prop_assert!(info.rules <= r_max && info.rules >= 1);
            prop_assert!(reg.predict(&x).unwrap().is_finite());
        }
        let m = reg.model();
        for i in 0..m.len() {
            prop_assert!(is_spd(m.rule_base().inv_cov(i), 2), "Σ⁻¹ of rule {}", i);
            prop_assert!(is_spd(m.learner().psi(i), 3), "Ψ of rule {}", i);
        }
        prop_assert!(m.peak_rules() <= r_max);
    }

    #[test]
    fn smc_gain_matrix_stays_spd(
        stream in proptest::collection::vec((-1.5..1.5f64, -1.5..1.5f64, -10.0..10.0f64), 1..300),
    ) {
        let p = GenefisParams { r_max: 6, ..GenefisParams::new(2) }.check().unwrap();
        let mut m = Genefis::smc(p, SmcParams::default());
        for &(a, b, sigma) in &stream {
            let u = m.predict(&[a, b]).unwrap();
            prop_assert!(u.is_finite());
            m.learn(&[a, b], sigma, a).unwrap();
        }
        let s = m.learner();
        let n = s.dim();
        let g: Vec<f64> = (0..n * n).map(|i| s.g(i / n, i % n)).collect();
        prop_assert!(is_spd(&g, n));
        prop_assert!(s.omega().iter().all(|w| w.is_finite()));
        prop_assert_eq!(s.rules(), m.len());
    }
}

/// Input weighting: on `y = sin(2 x1) x2 + 0.8 x3 − 0.5 x4 + 0.3 x5` the
/// slopes along x3..x5 are the same in every rule, so those inputs lose
/// premise weight to x1 and x2 (the slope spread alone: the weights keep a
/// geometric mean of 1); the residual's moments find that the target bends
/// along x1 and x2 only, so x3..x5 fall to the relevance floor; and the
/// frozen test error falls against the same learner without the weighting.
#[test]
fn input_weighting_spends_the_rules_where_the_function_bends() {
    let f = |x: &[f64; 5]| (2.0 * x[0]).sin() * x[1] + 0.8 * x[2] - 0.5 * x[3] + 0.3 * x[4];
    let mut rng = Rng(0xfeed);
    let mut draw =
        |n: usize| -> Vec<[f64; 5]> { (0..n).map(|_| core::array::from_fn(|_| 2.0 * rng.uniform() - 1.0)).collect() };
    let (train, test) = (draw(3000), draw(1000));
    let mean = test.iter().map(f).sum::<f64>() / 1000.0;
    let var = test.iter().map(|x| (f(x) - mean).powi(2)).sum::<f64>() / 1000.0;
    let run = |weighting: bool, relevance: bool| {
        let p = GenefisParams { input_weighting: weighting, ..GenefisParams::new(5) };
        let reg = Regressor::new(p, FwgrlsParams::default(), Scaling::Online).unwrap();
        let mut reg = if relevance { reg } else { reg.without_input_relevance() };
        for x in &train {
            reg.learn_one(x, f(x)).unwrap();
        }
        let se = test.iter().map(|x| (reg.predict(x).unwrap() - f(x)).powi(2)).sum::<f64>() / 1000.0;
        ((se / var).sqrt(), reg.model().input_weights().to_vec(), reg.model().input_relevance().to_vec())
    };
    let (on, w, rel) = run(true, true);
    let (spread, w_spread, _) = run(true, false);
    let (off, w_off, _) = run(false, true);
    println!(
        "frozen NDEI: default {on:.4} (weights {w:.3?}, relevance {rel:.3?}), slope spread alone {spread:.4} \
         (weights {w_spread:.3?}), no weighting {off:.4}"
    );
    assert!(w_off.iter().all(|&x| x == 1.0));
    let geo = w_spread.iter().map(|x| x.ln()).sum::<f64>() / 5.0;
    assert!(geo.abs() < 1e-12, "geometric mean of the spread weights {}", geo.exp());
    assert!(w_spread[0].min(w_spread[1]) > 1.5 * w_spread[2].max(w_spread[3]).max(w_spread[4]), "{w_spread:?}");
    assert_eq!(&rel[..2], &[1.0, 1.0], "relevance {rel:?}");
    assert!(rel[2..].iter().all(|&r| r == genefis::RELEVANCE_FLOOR), "relevance {rel:?}");
    assert!(w[0].min(w[1]) > 10.0 * w[2].max(w[3]).max(w[4]), "weights {w:?}");
    assert!(on < 0.7 * off, "NDEI {on} with weighting, {off} without");
    assert!(spread < 0.7 * off, "NDEI {spread} with the slope spread alone, {off} without");
}

/// The regressor never predicts more than one target span beyond the
/// targets it has learned: `y = 3x` on x ∈ [0, 1] (targets [0, 3]) is
/// predicted at most 6 far outside the inputs, whatever the consequents.
#[test]
fn predictions_stay_within_one_span_of_the_learned_targets() {
    let mut reg = Regressor::new(GenefisParams::new(1), FwgrlsParams::default(), Scaling::Online).unwrap();
    for i in 0..=200 {
        let x = i as f64 / 200.0;
        reg.learn_one(&[x], 3.0 * x).unwrap();
    }
    let inside = reg.predict(&[0.5]).unwrap();
    assert!((inside - 1.5).abs() < 1e-3, "{inside}");
    for (x, lo, hi) in [(100.0, 3.0, 6.0), (-100.0, -3.0, 0.0)] {
        let p = reg.predict(&[x]).unwrap();
        assert!((lo..=hi).contains(&p), "x = {x}: {p}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The premise update's shortcut (`update_certainly_grows`) never
    /// contradicts the factorisation: whenever it claims that the updated
    /// volume exceeds a bound (or the old volume), the exact `ln det` does,
    /// in f64 and in f32.
    #[test]
    fn volume_shortcut_agrees_with_the_factorisation(
        k in 1usize..7,
        entries in proptest::collection::vec(-1.0..1.0f64, 49),
        floor in proptest::collection::vec(1e-4..0.1f64, 7),
        dv in proptest::collection::vec(-3.0..3.0f64, 7),
        support in 1.0..5000.0f64,
        margin in 0.0..3.0f64,
        scale_exp in -3i32..1,
    ) {
        use genefis::linalg::{invert_spd, update_certainly_grows};
        let scale = 10f64.powi(scale_exp);
        // S = B Bᵀ scaled (positive semi-definite), F = diag(floor).
        let b: Vec<f64> = entries[..k * k].to_vec();
        let mut s = vec![0.0; k * k];
        for r in 0..k {
            for c in 0..k {
                s[r * k + c] = scale * (0..k).map(|p| b[r * k + p] * b[c * k + p]).sum::<f64>();
            }
        }
        let mut sf = s.clone();
        for j in 0..k {
            sf[j * k + j] += floor[j];
        }
        let (mut inv, mut work) = (vec![0.0; k * k], vec![0.0; k * k]);
        let old = invert_spd(&sf, k, &mut inv, &mut work).unwrap();
        let alpha = 1.0 / (support + 1.0);
        let (one_m, aa) = (1.0 - alpha, alpha * (1.0 - alpha));
        let d = &dv[..k];
        let mut m = vec![0.0; k * k];
        for r in 0..k {
            for c in 0..k {
                m[r * k + c] = one_m * s[r * k + c] + aa * d[r] * d[c];
            }
            m[r * k + r] += floor[r];
        }
        let new = log_det_spd(&m, k, &mut work).unwrap();
        // A bound `hi = old + margin` above the old volume, and the old volume itself.
        for x in [-margin, 0.0] {
            if update_certainly_grows(&inv, &floor[..k], d, k, one_m, aa, x) {
                prop_assert!(new > old - x, "k {k}: new {new} <= {}", old - x);
            }
            let inv32: Vec<f32> = inv.iter().map(|&v| v as f32).collect();
            let d32: Vec<f32> = d.iter().map(|&v| v as f32).collect();
            let floor32: Vec<f32> = floor[..k].iter().map(|&v| v as f32).collect();
            if update_certainly_grows(&inv32, &floor32, &d32, k, one_m as f32, aa as f32, x as f32) {
                prop_assert!(new > old - x, "f32, k {k}: new {new} <= {}", old - x);
            }
        }
    }
}

/// The change detector's reference is the rule's converged residual level,
/// not its mean since birth: after a noisy start-up (variance 1) and a
/// quiet stretch (noise 0.01), a shift of the target by 0.3 is detected,
/// and the quiet stretch raises no false alarm. With a reference that
/// still held the start-up (about 0.2 here) the shift (residual² 0.09)
/// would stay below three times it.
#[test]
fn a_change_after_a_noisy_start_up_is_detected() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut gauss = move || {
        let (u1, u2) = (rng.uniform().max(1e-12), rng.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let mut f = genefis::Fwgrls::new(1, 1, FwgrlsParams::default());
    f.add_rule(None);
    let x = [1.0, 0.0];
    for _ in 0..100 {
        f.update(&[1.0], &x, gauss());
    }
    for _ in 0..400 {
        f.update(&[1.0], &x, 0.01 * gauss());
    }
    let quiet = f.drift_resets();
    for _ in 0..50 {
        f.update(&[1.0], &x, 0.3 + 0.01 * gauss());
    }
    assert_eq!(quiet, 0, "false alarm in the quiet stretch");
    assert!(f.drift_resets() >= 1, "the shift went undetected");
}

/// Issue 25: a target or input whose square overflows is refused by name
/// (it used to be learned, and every later prediction was NaN); up to the
/// bound the regressor learns and predicts finitely, in f64 and in f32.
#[test]
fn overflowing_targets_and_inputs_are_refused_by_name() {
    let mut reg = Regressor::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
    let e = reg.learn_one(&[0.1, 0.2], 1e200).unwrap_err();
    assert_eq!(
        e.to_string(),
        "y should be in [-1e150, 1e150] (a larger value overflows the squares of least squares), but is 1e200"
    );
    let e = reg.learn_one(&[-3e151, 0.2], 1.0).unwrap_err();
    assert!(e.to_string().starts_with("x should be in [-1e150, 1e150]"), "{e}");
    for k in 0..50 {
        let x = [k as f64 / 50.0, 1.0 - k as f64 / 50.0];
        let (p, _) = reg.learn_one(&x, 1e140 * x[0]).unwrap();
        assert!(p.is_finite(), "sample {k}: {p}");
    }
    assert!(reg.predict(&[0.5, 0.5]).unwrap().is_finite());
    let mut r32 = Regressor::<f32>::new(GenefisParams::new(1), FwgrlsParams::default(), Scaling::Online).unwrap();
    assert!(r32.learn_one(&[0.0], 1e16).unwrap_err().to_string().starts_with("y should be in [-1e15, 1e15]"));
}

/// The opt-in global refit fits every consequent at once on the last
/// `window` samples only: with one rule it is the least-squares fit of that
/// window (here the second half of a stream whose function changes
/// halfway), while the rule's own least squares (no forgetting, no change
/// detection) stay the fit of the whole stream.
#[test]
fn a_global_refit_is_the_least_squares_fit_of_its_window() {
    let params = GenefisParams { r_max: 1, pruning: genefis::Pruning::Off, ..GenefisParams::new(3) };
    let fw = FwgrlsParams { drift_ratio: 0.0, ..FwgrlsParams::default() };
    let mut reg = Regressor::new(params, fw, Scaling::Fixed(vec![(-1.0, 1.0); 3]))
        .unwrap()
        .with_global_refit(1000, 1000)
        .unwrap();
    let mut rng = Rng(5);
    let mut window = Vec::new();
    for t in 0..2000 {
        let x = [2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0];
        let y = if t < 1000 { 0.3 + 1.5 * x[0] - 0.7 * x[1] } else { -0.5 + 0.4 * x[1] + 2.0 * x[2] }
            + 0.05 * (rng.uniform() - 0.5);
        reg.learn_one(&x, y).unwrap();
        if t >= 1000 {
            window.push((x, y));
        }
    }
    assert_eq!(reg.refits(), 2);
    let w = least_squares_3(&window);
    let learner = reg.model().learner();
    assert!(learner.global_active());
    for (g, want) in learner.weights(0).iter().zip(&w) {
        assert!((g - want).abs() < 1e-4, "refit {:?} vs least squares of the window {w:?}", learner.weights(0));
    }
    // The rule's own least squares saw both halves: far from the window's fit.
    let local = learner.local_weights(0);
    assert!((local[3] - w[3]).abs() > 0.5, "local {local:?} vs window {w:?}");
}

/// The least-squares weights of `y ≈ [1, x] w` over `rows` (Gauss–Jordan).
fn least_squares_3(rows: &[([f64; 3], f64)]) -> Vec<f64> {
    let (mut a, mut w) = ([[0.0f64; 4]; 4], [0.0f64; 4]);
    for (x, y) in rows {
        let xe = [1.0, x[0], x[1], x[2]];
        for r in 0..4 {
            for c in 0..4 {
                a[r][c] += xe[r] * xe[c];
            }
            w[r] += xe[r] * y;
        }
    }
    for p in 0..4 {
        for r in 0..4 {
            if r != p {
                let f = a[r][p] / a[p][p];
                let pivot_row = a[p];
                for (x, y) in a[r].iter_mut().zip(pivot_row.iter()) {
                    *x -= f * y;
                }
                w[r] -= f * w[p];
            }
        }
    }
    (0..4).map(|i| w[i] / a[i][i]).collect()
}

#[test]
fn a_refit_restarts_its_window_at_a_change_and_fits_the_new_function_alone() {
    // One rule, a function that changes at sample 3000, a window longer
    // than the whole stream: without the restart the refit would fit both
    // functions at once.
    let params = GenefisParams { r_max: 1, pruning: genefis::Pruning::Off, ..GenefisParams::new(3) };
    let mut reg = Regressor::new(params, FwgrlsParams::default(), Scaling::Fixed(vec![(-1.0, 1.0); 3]))
        .unwrap()
        .with_global_refit(100, 5000)
        .unwrap();
    let mut rng = Rng(11);
    let (mut rows, mut detected, mut last_refit) = (Vec::new(), Vec::new(), 0);
    for t in 0..4500 {
        let x = [2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0];
        let y = if t < 3000 { 0.3 + 1.5 * x[0] - 0.7 * x[1] } else { -0.5 + 0.4 * x[1] + 2.0 * x[2] }
            + 0.05 * (rng.uniform() - 0.5);
        let (changes, refits) = (reg.refit_changes(), reg.refits());
        reg.learn_one(&x, y).unwrap();
        rows.push((x, y));
        if reg.refit_changes() > changes {
            detected.push(t);
        }
        if reg.refits() > refits {
            last_refit = t;
        }
    }
    // One change, found within a fast window of it; none on the 3000
    // stationary samples before.
    assert_eq!(detected.len(), 1, "changes at {detected:?}");
    let at = detected[0];
    assert!((3000..3000 + genefis::REFIT_CHANGE_FAST as usize).contains(&at), "change detected at {at}");
    assert!(last_refit > at + 100, "last refit at {last_refit}");
    // The installed consequent is the least squares of the samples from the
    // detection to the last refit, and those are the new function's.
    let w = least_squares_3(&rows[at..=last_refit]);
    let learner = reg.model().learner();
    assert!(learner.global_active());
    for (g, want) in learner.weights(0).iter().zip(&w) {
        assert!((g - want).abs() < 1e-4, "refit {:?} vs least squares since the change {w:?}", learner.weights(0));
    }
    for (g, want) in learner.weights(0).iter().zip([-0.5, 0.0, 0.4, 2.0]) {
        assert!((g - want).abs() < 0.01, "refit {:?} vs the new function", learner.weights(0));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The refit's change detector declares no change on a stationary
    /// stream: a smooth function of two inputs plus uniform noise, learned
    /// by the default rule base from its empty start, whose error falls
    /// (a jump it declares is `a_refit_restarts_its_window_at_a_change…`).
    #[test]
    fn the_refits_detector_is_quiet_on_a_stationary_stream(
        seed in 1u64..u64::MAX,
        a in -3.0..3.0f64,
        b in -2.0..2.0f64,
        noise in 0.0..0.3f64,
    ) {
        let mut reg = Regressor::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online)
            .unwrap()
            .with_global_refit(200, 2000)
            .unwrap();
        let mut rng = Rng(seed);
        for _ in 0..4000 {
            let x = [2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0];
            let y = (a * x[0]).sin() + b * x[0] * x[1] + noise * (rng.uniform() - 0.5);
            reg.learn_one(&x, y).unwrap();
        }
        prop_assert!(reg.refits() > 0);
        prop_assert_eq!(reg.refit_changes(), 0);
    }
}

/// Heavy-tailed noise is no change of the function: `sin(x1)·x2` plus
/// Student-t noise (ν = 2, no variance), as the benchmark's `sin-t-noise`,
/// over eight data seeds. (A detector on squared errors restarted the
/// window there 3 times in 5,000 samples.)
#[test]
fn the_refits_detector_ignores_heavy_tailed_noise() {
    for seed in 1..=8u64 {
        let mut reg = Regressor::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online)
            .unwrap()
            .with_global_refit(250, 3000)
            .unwrap();
        let mut rng = Rng(0x9E37_79B9 * seed);
        for _ in 0..5000 {
            let x = [6.0 * rng.uniform() - 3.0, 6.0 * rng.uniform() - 3.0];
            // Student-t, ν = 2: a normal over sqrt(χ²₂ / 2), χ²₂ = −2 ln U.
            let (u1, u2, u3) = (rng.uniform().max(1e-300), rng.uniform(), rng.uniform().max(1e-300));
            let normal = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
            let t = normal / (-u3.ln()).sqrt();
            reg.learn_one(&x, x[0].sin() * x[1] + 0.1 * t).unwrap();
        }
        assert!(reg.refits() > 0, "seed {seed}");
        assert_eq!(reg.refit_changes(), 0, "seed {seed}");
    }
}

/// A refit that never has enough samples per parameter leaves the
/// regressor bit for bit as without it.
#[test]
fn a_refit_that_never_runs_changes_nothing() {
    let mut plain = Regressor::<f64>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
    let mut opt = plain.clone().with_global_refit(50, 10).unwrap();
    let mut rng = Rng(11);
    for _ in 0..800 {
        let (a, b) = (rng.uniform(), rng.uniform());
        let (p1, _) = plain.learn_one(&[a, b], smooth(a, b)).unwrap();
        let (p2, _) = opt.learn_one(&[a, b], smooth(a, b)).unwrap();
        assert_eq!(p1.to_bits(), p2.to_bits());
    }
    assert_eq!(opt.refits(), 0);
}

/// With refits installed, a snapshot continues bit for bit, and the fitted
/// consequents follow the structural changes between refits (predictions
/// stay finite and within the output bound).
#[test]
fn a_refitting_regressor_survives_a_snapshot_and_structural_changes() {
    let mut reg = Regressor::<f64>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online)
        .unwrap()
        .with_global_refit(100, 2000)
        .unwrap();
    let mut rng = Rng(3);
    for _ in 0..3000 {
        let (a, b) = (3.0 * rng.uniform(), 3.0 * rng.uniform());
        let (p, _) = reg.learn_one(&[a, b], smooth(a, b)).unwrap();
        assert!(p.is_finite());
    }
    assert!(reg.refits() > 0 && reg.model().learner().global_active());
    let json = serde_json::to_string(&reg).unwrap();
    let mut copy: Regressor<f64> = serde_json::from_str(&json).unwrap();
    assert_eq!(copy, reg);
    assert!(copy.check_shape().is_ok());
    // A damaged snapshot (the ring's position beyond its window) is refused.
    let damaged = json.replacen("\"head\":", "\"head\":9999999", 1);
    let bad: Regressor<f64> = serde_json::from_str(&damaged).unwrap();
    assert!(bad.check_shape().is_err());
    for _ in 0..500 {
        let (a, b) = (3.0 * rng.uniform(), 3.0 * rng.uniform());
        let y = smooth(a, b);
        let (p1, _) = reg.learn_one(&[a, b], y).unwrap();
        let (p2, _) = copy.learn_one(&[a, b], y).unwrap();
        assert_eq!(p1.to_bits(), p2.to_bits());
    }
}

#[test]
fn bad_refit_settings_are_refused_by_name() {
    let reg = || Regressor::<f64>::new(GenefisParams::new(3), FwgrlsParams::default(), Scaling::Online).unwrap();
    for (period, window, name) in [
        (0, 100, "refit period"),
        (10, 0, "refit window"),
        (20_000_000, 10, "refit period"),
        (10, 40_000_000, "refit window"),
    ] {
        let e = reg().with_global_refit(period, window).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
}

/// The refit solves in f64 whatever the learner's float: an f32 regressor
/// refits, stays finite and tracks the f64 one.
#[test]
fn an_f32_regressor_refits_like_the_f64_one() {
    let mk64 = Regressor::<f64>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
    let mk32 = Regressor::<f32>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
    let (mut r64, mut r32) = (mk64.with_global_refit(200, 2000).unwrap(), mk32.with_global_refit(200, 2000).unwrap());
    let mut rng = Rng(21);
    let (mut e64, mut e32) = (0.0, 0.0);
    for t in 0..3000 {
        let (a, b) = (rng.uniform(), rng.uniform());
        let y = smooth(a, b);
        let (p64, _) = r64.learn_one(&[a, b], y).unwrap();
        let (p32, _) = r32.learn_one(&[a as f32, b as f32], y as f32).unwrap();
        assert!(p32.is_finite());
        if t >= 2000 {
            e64 += (p64 - y).powi(2);
            e32 += (f64::from(p32) - y).powi(2);
        }
    }
    assert!(r32.refits() > 0 && r64.refits() > 0);
    assert!(e32 < 2.0 * e64 + 1e-6, "f32 {e32} vs f64 {e64}");
}

/// The regressor's online linear fit is recursive least squares (this
/// file's own [`Rls`], to rounding), and a re-mapping of its inputs leaves
/// its predictions where they were.
#[test]
fn the_linear_fit_is_recursive_least_squares_and_survives_a_remap() {
    let mut rng = Rng(0x11ea);
    let (mut fit, mut rls) = (genefis::Linear::<f64>::new(3), Rls::new(4));
    for _ in 0..500 {
        let x = [rng.uniform(), 2.0 * rng.uniform() - 1.0, 5.0 * rng.uniform()];
        let y = 1.0 + 2.0 * x[0] - 3.0 * x[1] + 0.5 * x[2] + 0.1 * (rng.uniform() - 0.5);
        let (p, q) = (fit.learn_one(&x, y), rls.learn(&[1.0, x[0], x[1], x[2]], y));
        assert!((p - q).abs() <= 1e-9 * (1.0 + q.abs()), "{p} vs {q}");
    }
    let (a, b) = ([0.5, 0.25, 2.0], [0.1, -0.3, 1.0]);
    let x = [0.3, -0.4, 2.0];
    let before = fit.predict(&x);
    fit.rescale(&a, &b);
    let mapped: Vec<f64> = (0..3).map(|j| a[j] * x[j] + b[j]).collect();
    assert!((fit.predict(&mapped) - before).abs() < 1e-9, "{} vs {before}", fit.predict(&mapped));
    // And it goes on learning as least squares in the new coordinates.
    let y = 1.0 + 2.0 * x[0] - 3.0 * x[1] + 0.5 * x[2];
    assert!((fit.learn_one(&mapped, y) - y).abs() < 0.01);
}

/// Ten inputs, a plane plus noise: every sample is novel to a rule base of
/// 32 rules, each resting on a few points, and alone it is worse than least
/// squares frozen; the linear stack's weight goes to the linear fit and the
/// output is least squares' to a few per cent. On a smooth two-input surface
/// the weight stays with the rule base.
#[test]
fn the_linear_stack_follows_the_better_of_the_rule_base_and_the_linear_fit() {
    let plane = |x: &[f64]| x.iter().enumerate().map(|(j, v)| (j as f64 - 4.5) * v).sum::<f64>();
    let mut rng = Rng(0x57ac);
    let mut data = || -> Vec<(Vec<f64>, f64)> {
        (0..6000)
            .map(|_| {
                let x: Vec<f64> = (0..10).map(|_| rng.uniform()).collect();
                let y = plane(&x) + 0.5 * (rng.uniform() - 0.5);
                (x, y)
            })
            .collect()
    };
    let (train, test) = {
        let d = data();
        (d[..5000].to_vec(), d[5000..].to_vec())
    };
    let mut stacked = Regressor::<f64>::new(GenefisParams::new(10), FwgrlsParams::default(), Scaling::Online).unwrap();
    let mut alone = stacked.clone().without_linear_stack();
    let mut rls = Rls::new(11);
    for (x, y) in &train {
        stacked.learn_one(x, *y).unwrap();
        alone.learn_one(x, *y).unwrap();
        let xe: Vec<f64> = std::iter::once(1.0).chain(x.iter().copied()).collect();
        rls.learn(&xe, *y);
    }
    let mse = |f: &mut dyn FnMut(&[f64]) -> f64| test.iter().map(|(x, y)| (f(x) - y).powi(2)).sum::<f64>() / 1000.0;
    let m_stacked = mse(&mut |x| stacked.predict(x).unwrap());
    let m_alone = mse(&mut |x| alone.predict(x).unwrap());
    let m_ls = mse(&mut |x| rls.w[0] + rls.w[1..].iter().zip(x).map(|(w, v)| w * v).sum::<f64>());
    let w = stacked.stack_weight();
    println!(
        "frozen MSE: stacked {m_stacked:.5}, rule base alone {m_alone:.5}, least squares {m_ls:.5}; weight {w:.3}"
    );
    assert!(m_alone > 1.2 * m_ls, "the rule base alone should lose here: {m_alone} vs {m_ls}");
    assert!(m_stacked < 1.05 * m_ls, "{m_stacked} vs {m_ls}");
    assert!(w < 0.3, "{w}");

    let mut smooth_reg =
        Regressor::<f64>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
    for _ in 0..5000 {
        let (a, b) = (2.0 * rng.uniform() - 1.0, 2.0 * rng.uniform() - 1.0);
        smooth_reg.learn_one(&[a, b], smooth(a, b)).unwrap();
    }
    assert!(smooth_reg.stack_weight() > 0.9, "{}", smooth_reg.stack_weight());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Every prediction lies between the rule base's own and the linear
    /// fit's (or on the output bound), and the weight in [0, 1].
    #[test]
    fn the_stacked_output_lies_between_its_parts(
        seed in 1u64..u64::MAX, k in 1usize..6, noise in 0.0f64..0.5, n in 50usize..600,
    ) {
        let mut rng = Rng(seed);
        let mut reg = Regressor::<f64>::new(GenefisParams::new(k), FwgrlsParams::default(), Scaling::Online).unwrap();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for _ in 0..n {
            let x: Vec<f64> = (0..k).map(|_| 4.0 * rng.uniform() - 2.0).collect();
            let y = x.iter().map(|v| (1.5 * v).sin()).product::<f64>() + noise * (rng.uniform() - 0.5);
            let (p, _) = reg.learn_one(&x, y).unwrap();
            let (r, l) = reg.last_parts();
            let w = reg.stack_weight();
            prop_assert!((0.0..=1.0).contains(&w));
            let on_bound = lo <= hi && ((p - (lo - (hi - lo))).abs() < 1e-12 || (p - (hi + (hi - lo))).abs() < 1e-12);
            let eps = 1e-9 * (1.0 + r.abs() + l.abs());
            prop_assert!(on_bound || (r.min(l) - eps <= p && p <= r.max(l) + eps), "{p} not between {r} and {l}");
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
}

/// Ten inputs, one plane for 3,000 samples and another after: the linear
/// fit's detector declares the change within 300 samples, and the fit then
/// forgets the old plane, so that the stacked output on the new one is as
/// good as least squares trained on the new samples alone.
#[test]
fn the_linear_fits_detector_finds_a_change_and_forgets_the_old_plane() {
    let mut rng = Rng(0xd21f7);
    let a: Vec<f64> = (0..10).map(|j| j as f64 - 4.5).collect();
    let b: Vec<f64> = (0..10).map(|j| 3.0 * ((j * 7) % 10) as f64 / 9.0 - 1.5).collect();
    let plane = |w: &[f64], x: &[f64]| w.iter().zip(x).map(|(w, v)| w * v).sum::<f64>();
    let mut reg = Regressor::<f64>::new(GenefisParams::new(10), FwgrlsParams::default(), Scaling::Online).unwrap();
    let mut after = Rls::new(11);
    let mut first_change = None;
    for i in 0..5000 {
        let x: Vec<f64> = (0..10).map(|_| rng.uniform()).collect();
        let y = plane(if i < 3000 { &a } else { &b }, &x) + 0.3 * (rng.uniform() - 0.5);
        reg.learn_one(&x, y).unwrap();
        if first_change.is_none() && reg.linear_changes() > 0 {
            first_change = Some(i);
        }
        if i >= 3000 {
            after.learn(&std::iter::once(1.0).chain(x.iter().copied()).collect::<Vec<_>>(), y);
        }
    }
    let at = first_change.expect("a change is declared");
    assert!((3000..3300).contains(&at), "declared at sample {at}");
    let (mut se, mut se_after, mut se_old) = (0.0, 0.0, 0.0);
    for _ in 0..1000 {
        let x: Vec<f64> = (0..10).map(|_| rng.uniform()).collect();
        let y = plane(&b, &x);
        se += (reg.predict(&x).unwrap() - y).powi(2);
        se_after += (after.w[0] + plane(&after.w[1..], &x) - y).powi(2);
        se_old += (plane(&a, &x) - y).powi(2);
    }
    println!(
        "declared at {at}; frozen MSE {:.6} against least squares after the change {:.6}",
        se / 1e3,
        se_after / 1e3
    );
    // Noise-free test targets: both errors are the estimation error of a
    // plane from some 2,000 noisy samples, tiny against the old plane's.
    assert!(se < 1.5 * se_after && se < 1e-4 * se_old, "{se} vs {se_after} (old plane {se_old})");
}

/// Stationary linear streams, with Gaussian or Student-t (ν = 2) noise, of
/// 1 to 10 inputs: the linear fit's detector declares no change (16 data
/// seeds; 200 such streams in issue 26's notes, none with an alarm).
#[test]
fn the_linear_fits_detector_is_quiet_on_stationary_linear_streams() {
    for seed in 1..=16u64 {
        let mut rng = Rng(seed * 0x9e37_79b9);
        let k = 1 + (seed as usize % 10);
        let w: Vec<f64> = (0..k).map(|_| 4.0 * rng.uniform() - 2.0).collect();
        let mut reg = Regressor::<f64>::new(GenefisParams::new(k), FwgrlsParams::default(), Scaling::Online).unwrap();
        for _ in 0..3000 {
            let x: Vec<f64> = (0..k).map(|_| 2.0 * rng.uniform() - 1.0).collect();
            let y = w.iter().zip(&x).map(|(w, v)| w * v).sum::<f64>() + 0.2 * noise(&mut rng, seed % 2 == 1);
            reg.learn_one(&x, y).unwrap();
        }
        assert_eq!(reg.linear_changes(), 0, "seed {seed}, k = {k}");
    }
}

/// A Gaussian draw (Box–Muller), or with `heavy` a Student-t with ν = 2 (a
/// Gaussian over the root of a χ²₂ / 2).
fn noise(rng: &mut Rng, heavy: bool) -> f64 {
    let g = (-2.0 * (1.0 - rng.uniform()).ln()).sqrt() * (std::f64::consts::TAU * rng.uniform()).cos();
    if heavy {
        g / (-(1.0 - rng.uniform()).ln()).sqrt()
    } else {
        g
    }
}

/// Learn `n` samples of `f` on `k` inputs uniform in [−1, 1] with noise
/// `s · N(0, 1)`; the regressor.
fn learn_stream(k: usize, n: usize, seed: u64, s: f64, f: impl Fn(&[f64]) -> f64) -> Regressor<f64> {
    let mut rng = Rng(seed);
    let mut reg = Regressor::<f64>::new(GenefisParams::new(k), FwgrlsParams::default(), Scaling::Online).unwrap();
    for _ in 0..n {
        let x: Vec<f64> = (0..k).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let y = f(&x) + s * noise(&mut rng, false);
        reg.learn_one(&x, y).unwrap();
    }
    reg
}

/// The relevance reads the residual's second-order moments (an
/// interaction, a square) and its third-order ones (an odd bend, whose mean
/// curvature is 0): the inputs the target bends along are fully relevant,
/// a linear input and an ignored one fall to the floor.
#[test]
fn the_relevance_finds_the_inputs_the_target_bends_along() {
    let floor = genefis::RELEVANCE_FLOOR;
    type Case = (&'static str, fn(&[f64]) -> f64, [f64; 4]);
    let cases: [Case; 3] = [
        ("odd bend", |x| (std::f64::consts::PI * x[0]).sin() + 0.5 * x[1], [1.0, floor, floor, floor]),
        ("interaction", |x| x[0] * x[1] + 0.5 * x[2], [1.0, 1.0, floor, floor]),
        ("square", |x| x[3] * x[3] - 0.3 * x[0], [floor, floor, floor, 1.0]),
    ];
    for (name, f, want) in cases {
        let reg = learn_stream(4, 4000, 0xbe11d, 0.05, f);
        assert_eq!(reg.model().input_relevance(), &want, "{name}");
    }
}

/// No curvature, no relevance: on linear streams of 1–10 inputs with
/// Gaussian or Student-t (ν = 2) noise, every input stays fully relevant
/// at every sample (16 fixed data seeds; a false alarm is a probability,
/// not an invariant, so these are not a proptest).
#[test]
fn the_relevance_is_quiet_on_linear_streams() {
    for seed in 1..=16u64 {
        let mut rng = Rng(seed * 0x51ed_2701);
        let k = 1 + (seed as usize % 10);
        let w: Vec<f64> = (0..k).map(|_| 4.0 * rng.uniform() - 2.0).collect();
        let mut reg = Regressor::<f64>::new(GenefisParams::new(k), FwgrlsParams::default(), Scaling::Online).unwrap();
        for i in 0..4000 {
            let x: Vec<f64> = (0..k).map(|_| 2.0 * rng.uniform() - 1.0).collect();
            let y = w.iter().zip(&x).map(|(w, v)| w * v).sum::<f64>() + 0.2 * noise(&mut rng, seed % 2 == 1);
            reg.learn_one(&x, y).unwrap();
            let rel = reg.model().input_relevance();
            assert!(rel.iter().all(|&r| r == 1.0), "seed {seed}, k = {k}, sample {i}: {rel:?}");
        }
    }
}

/// Two inputs of ten carry the bend (`sin(3 x1) x2 + 0.5 x3`): with the
/// relevance the rules cover those two, and the frozen NDEI is a fifth of
/// the slope spread's alone, which has to partition ten inputs (0.167
/// against 0.834).
#[test]
fn the_relevance_lets_the_rules_cover_two_inputs_of_ten() {
    let f = |x: &[f64]| (3.0 * x[0]).sin() * x[1] + 0.5 * x[2];
    let mut rng = Rng(0x7e57);
    let test: Vec<Vec<f64>> = (0..1000).map(|_| (0..10).map(|_| 2.0 * rng.uniform() - 1.0).collect()).collect();
    let mean = test.iter().map(|x| f(x)).sum::<f64>() / 1000.0;
    let var = test.iter().map(|x| (f(x) - mean).powi(2)).sum::<f64>() / 1000.0;
    let ndei = |reg: &mut Regressor<f64>| {
        let se = test.iter().map(|x| (reg.predict(x).unwrap() - f(x)).powi(2)).sum::<f64>() / 1000.0;
        (se / var).sqrt()
    };
    let mut with = learn_stream(10, 5000, 0x10d, 0.1, f);
    let mut rng = Rng(0x10d);
    let mut without = Regressor::<f64>::new(GenefisParams::new(10), FwgrlsParams::default(), Scaling::Online)
        .unwrap()
        .without_input_relevance();
    for _ in 0..5000 {
        let x: Vec<f64> = (0..10).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let y = f(&x) + 0.1 * noise(&mut rng, false);
        without.learn_one(&x, y).unwrap();
    }
    let (a, b) = (ndei(&mut with), ndei(&mut without));
    let rel = with.model().input_relevance().to_vec();
    println!("frozen NDEI with the relevance {a:.4} ({rel:.2?}), without {b:.4}");
    assert_eq!(&rel[..2], &[1.0, 1.0]);
    assert!(rel[3..].iter().all(|&r| r == genefis::RELEVANCE_FLOOR), "{rel:?}");
    assert!(a < 0.5 * b, "frozen NDEI {a} with the relevance, {b} without");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Whatever the stream, each input's relevance lies in [floor, 1] and
    /// the predictions stay finite.
    #[test]
    fn the_relevance_stays_within_its_range(
        rows in proptest::collection::vec((-5.0..5.0f64, -5.0..5.0f64, -50.0..50.0f64), 1..1500),
        scale in 0.01..100.0f64,
    ) {
        let mut reg = Regressor::<f64>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online).unwrap();
        for &(a, b, y) in &rows {
            let (p, _) = reg.learn_one(&[a * scale, b], y * (a * b).sin()).unwrap();
            prop_assert!(p.is_finite());
            let rel = reg.model().input_relevance();
            prop_assert!(rel.iter().all(|&r| (genefis::RELEVANCE_FLOOR..=1.0).contains(&r)), "{:?}", rel);
        }
    }
}

/// An abrupt change of the function (`sin(3 x1) x2` becomes
/// `cos(3 x2) x3 + x1` at sample 3,000 of 4,500): the linear fit declares
/// it, a fresh rule base learns beside the old one and replaces it, and the
/// frozen error on the new function is no worse than that of a learner
/// trained on the new function alone; the old rule base adapting alone
/// (the ablation) is worse than both. A snapshot taken while the fresh rule
/// base learns restores it.
#[test]
fn after_a_change_a_fresh_rule_base_replaces_the_old_one() {
    let old = |x: &[f64]| (3.0 * x[0]).sin() * x[1];
    let new = |x: &[f64]| (3.0 * x[1]).cos() * x[2] + x[0];
    // Without the fresh layout at the relevance's verdict (around sample
    // 1,100), so that the change's fresh rule base is the only one.
    let make = || {
        Regressor::<f64>::new(GenefisParams::new(3), FwgrlsParams::default(), Scaling::Online)
            .unwrap()
            .without_relayout()
    };
    let (mut with, mut without, mut after) = (make(), make().without_fresh_rule_base(), make());
    let mut rng = Rng(0xc4a9);
    let mut copy: Option<Regressor<f64>> = None;
    for i in 0..4500 {
        let x: Vec<f64> = (0..3).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let y = if i < 3000 { old(&x) } else { new(&x) } + 0.05 * noise(&mut rng, false);
        let (p, _) = with.learn_one(&x, y).unwrap();
        if let Some(c) = &mut copy {
            assert_eq!(c.learn_one(&x, y).unwrap().0.to_bits(), p.to_bits(), "sample {i}");
        }
        if i == 3150 {
            assert_eq!(with.replacements(), (0, true), "the fresh rule base learns");
            let json = serde_json::to_string(&with).unwrap();
            let c: Regressor<f64> = serde_json::from_str(&json).unwrap();
            assert!(c == with && c.check_shape().is_ok());
            copy = Some(c);
        }
        without.learn_one(&x, y).unwrap();
        if i >= 3000 {
            after.learn_one(&x, y).unwrap();
        }
    }
    let test: Vec<Vec<f64>> = (0..1000).map(|_| (0..3).map(|_| 2.0 * rng.uniform() - 1.0).collect()).collect();
    let mse =
        |reg: &mut Regressor<f64>| test.iter().map(|x| (reg.predict(x).unwrap() - new(x)).powi(2)).sum::<f64>() / 1e3;
    let (a, b, c) = (mse(&mut with), mse(&mut without), mse(&mut after));
    println!("frozen MSE {a:.5} with a fresh rule base, {b:.5} without, {c:.5} trained after the change alone");
    assert_eq!(with.linear_changes(), 1);
    assert_eq!(with.replacements(), (1, false));
    assert_eq!(copy.map(|c| c.replacements()), Some((1, false)));
    assert_eq!(without.replacements(), (0, false));
    assert!(a <= c && a < 0.7 * b, "frozen MSE {a} with, {b} without, {c} after the change alone");
}

/// A rule base cleared after learning is the one `Genefis::fwgrls` makes
/// (every buffer, count and statistic), and learns as it does, bit for bit:
/// the regressor's fresh rule base at a change is a cleared one.
#[test]
fn a_cleared_rule_base_is_a_new_one() {
    let params = GenefisParams { r_max: 8, ..GenefisParams::new(3) }.check().unwrap();
    let fw = FwgrlsParams::default();
    let mut rng = Rng(0x5eed);
    let mut sample = || {
        let x: Vec<f64> = (0..3).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let y = (3.0 * x[0]).sin() * x[1] + x[2] * x[2];
        (x, y)
    };
    let mut used = Genefis::fwgrls(params, fw);
    used.set_input_relevance(&[1.0, 0.5, 0.25]);
    for _ in 0..2000 {
        let (x, y) = sample();
        let p = used.predict(&x).unwrap();
        used.learn(&x, y, y - p).unwrap();
    }
    assert!(used.len() == 8 && used.counts().replacements + used.counts().merges > 0, "{:?}", used.counts());
    used.clear();
    let mut new = Genefis::fwgrls(params, fw);
    assert!(used == new);
    for _ in 0..500 {
        let (x, y) = sample();
        let (p, q) = (used.predict(&x).unwrap(), new.predict(&x).unwrap());
        assert_eq!(p.to_bits(), q.to_bits());
        used.learn(&x, y, y - p).unwrap();
        new.learn(&x, y, y - q).unwrap();
    }
    assert!(used == new);
}

/// On stationary nonlinear streams of 1–6 inputs, with Gaussian or
/// Student-t (ν = 2) noise, no fresh rule base started at a change (the
/// fresh layout at the relevance's verdict is off here) replaces the one that has
/// learned the function, and the predictions are those of the regressor
/// without the mechanism, bit for bit (32 fixed data seeds). A false alarm
/// of the linear fit's detector does start one (seed 4: at sample 1,656 of
/// 3,000): it learns beside the old rule base and never beats it.
#[test]
fn a_fresh_rule_base_replaces_nothing_on_stationary_streams() {
    let mut started = 0;
    for seed in 1..=32u64 {
        let mut rng = Rng(seed * 0x2f0f_1e55);
        let k = 1 + (seed as usize % 6);
        let make = || Regressor::<f64>::new(GenefisParams::new(k), FwgrlsParams::default(), Scaling::Online).unwrap();
        let (mut with, mut without) = (make().without_relayout(), make().without_fresh_rule_base());
        for i in 0..3000 {
            let x: Vec<f64> = (0..k).map(|_| 2.0 * rng.uniform() - 1.0).collect();
            let y = (2.0 * x[0]).sin() * x[k - 1] + 0.5 * x[0] + 0.1 * noise(&mut rng, seed % 2 == 1);
            let (p, _) = with.learn_one(&x, y).unwrap();
            let (q, _) = without.learn_one(&x, y).unwrap();
            assert_eq!(p.to_bits(), q.to_bits(), "seed {seed}, k = {k}, sample {i}");
        }
        assert_eq!(with.replacements().0, 0, "seed {seed}, k = {k}");
        started += with.linear_changes();
    }
    println!("{started} false alarms, none replaced the rule base");
    assert!(started >= 1, "the streams hold the false alarm this test is about");
}

/// The fresh layout: a target that bends along two of six inputs
/// (`sin(3 x1) x2 + 0.5 x3`), twelve data seeds. The relevance's first
/// verdict (around sample 1,100) weighs x3..x6 down to the floor; the
/// rules laid out until then partitioned all six. A fresh rule base laid
/// out with the new weights replaces the old one on 11 of the 12 seeds,
/// and the frozen error after 5,000 samples is lower than that of the old
/// rule base adapting to the weights alone (the ablation) on 9 of them
/// (ratios 0.09–0.90), the same on one, and higher on two: seed 3 (1.7×)
/// and seed 5 (17×: the fresh base, not yet full, added four rules in its
/// last 50 samples and their young consequents spoil the frozen test;
/// 0.5× of the ablation's error 75 samples earlier).
#[test]
fn a_fresh_layout_at_the_relevance_verdict_replaces_the_rules_laid_out_before_it() {
    let f = |x: &[f64]| (3.0 * x[0]).sin() * x[1] + 0.5 * x[2];
    let (mut ratios, mut replaced) = (Vec::new(), 0);
    for seed in 1..=12u64 {
        let mut rng = Rng(seed * 0x9e37_79b9);
        let make = || Regressor::<f64>::new(GenefisParams::new(6), FwgrlsParams::default(), Scaling::Online).unwrap();
        let (mut with, mut without) = (make(), make().without_relayout());
        for _ in 0..5000 {
            let x: Vec<f64> = (0..6).map(|_| 2.0 * rng.uniform() - 1.0).collect();
            let y = f(&x) + 0.1 * noise(&mut rng, false);
            with.learn_one(&x, y).unwrap();
            without.learn_one(&x, y).unwrap();
        }
        let test: Vec<Vec<f64>> = (0..1000).map(|_| (0..6).map(|_| 2.0 * rng.uniform() - 1.0).collect()).collect();
        let mse =
            |reg: &mut Regressor<f64>| test.iter().map(|x| (reg.predict(x).unwrap() - f(x)).powi(2)).sum::<f64>() / 1e3;
        let (a, b) = (mse(&mut with), mse(&mut without));
        println!("seed {seed}: frozen MSE {a:.5} with the fresh layout, {b:.5} without; {:?}", with.replacements());
        assert_eq!(with.linear_changes(), 0, "seed {seed}: a stationary stream");
        assert_eq!(without.replacements().0, 0, "seed {seed}");
        replaced += with.replacements().0;
        ratios.push(a / b);
    }
    ratios.sort_by(f64::total_cmp);
    let wins = ratios.iter().filter(|&&r| r < 0.99).count();
    assert!(replaced >= 10 && wins >= 9, "{replaced} replaced, {wins} of 12 lower: {ratios:?}");
    assert!((ratios[5] + ratios[6]) / 2.0 < 0.8, "median ratio: {ratios:?}");
}
