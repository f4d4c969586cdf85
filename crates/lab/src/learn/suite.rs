//! The learner benchmark suite (`hexafly learn-suite`): standard regression
//! benchmarks generated here, each learned by GENEFIS with its one default
//! parameter set and scored on a frozen test set beside linear least squares
//! computed in closed form.
//!
//! | entry | inputs → target | train / test |
//! |---|---|---|
//! | `mackey-glass-85` | `x(t−18), x(t−12), x(t−6), x(t)` → `x(t+85)` | t = 201…3200 / 5001…5500 |
//! | `mackey-glass-6` | the same inputs → `x(t+6)` (the ANFIS protocol) | t = 118…617 / 618…1117 |
//! | `plant` | `y(k), y(k−1), u(k)` → `y(k+1)` | 5000 samples, `u` uniform / 500, `u` two sines |
//! | `friedman-4` | `x1…x4 ∈ U[0,1]` → `10 sin(πx1x2) + 20(x3−½)² + 10x4 + N(0,1)` | 5000 / 1000 |
//! | `shift` | `x1, x2` in a 0.5-wide square whose centre moves from (−0.75, −0.75) to (0.75, 0.75) → `sin(πx1) cos(πx2) + ½ x1 x2` + N(0, 0.05²) | 20 000 along the path / 1 000 in the last square |
//! | `drift` | `x1, x2 ∈ U[−1,1]` → `f1` then, from sample 5000, `f2`; noise 0.05 | 10 000, prequential |
//!
//! The Mackey–Glass series `ẋ = 0.2 x(t−17)/(1 + x(t−17)¹⁰) − 0.1 x(t)`,
//! `x(0) = 1.2`, `x(t < 0) = 0`, is integrated by RK4 with step 0.1 (the
//! delayed value at a half step is the mean of its two grid neighbours).

use super::data::{self as learn, Dataset, Scores, Setup};
use crate::common::LabError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::f64::consts::PI;
use std::path::Path;

/// One entry of the suite: a train and a test table.
#[derive(Debug, Clone)]
pub struct Benchmark {
    /// Short name (file stem).
    pub name: &'static str,
    /// One line on the protocol.
    pub protocol: &'static str,
    /// Training samples (learned in one pass).
    pub train: Dataset,
    /// Test samples (predicted with the model frozen).
    pub test: Dataset,
}

/// The Mackey–Glass series at integer times `0..=t_end`.
pub fn mackey_glass(t_end: usize) -> Vec<f64> {
    let h = 0.1;
    let lag = 170; // τ = 17 / h
    let steps = t_end * 10;
    let mut x = vec![0.0; steps + 1];
    x[0] = 1.2;
    let f = |x: f64, xd: f64| 0.2 * xd / (1.0 + xd.powi(10)) - 0.1 * x;
    let past = |x: &[f64], i: isize| if i < 0 { 0.0 } else { x[i as usize] };
    for n in 0..steps {
        let d0 = past(&x, n as isize - lag);
        let d1 = past(&x, n as isize - lag + 1);
        let dm = 0.5 * (d0 + d1);
        let xn = x[n];
        let k1 = f(xn, d0);
        let k2 = f(xn + 0.5 * h * k1, dm);
        let k3 = f(xn + 0.5 * h * k2, dm);
        let k4 = f(xn + h * k3, d1);
        x[n + 1] = xn + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    (0..=t_end).map(|t| x[t * 10]).collect()
}

/// Samples `(inputs, target)`.
type Rows = Vec<(Vec<f64>, f64)>;

fn table(inputs: &[&str], target: &str, rows: Rows) -> Dataset {
    Dataset::from_rows(inputs.iter().map(|s| s.to_string()).collect(), target.into(), rows)
}

fn mg_rows(s: &[f64], ts: std::ops::RangeInclusive<usize>, ahead: usize) -> Vec<(Vec<f64>, f64)> {
    ts.map(|t| (vec![s[t - 18], s[t - 12], s[t - 6], s[t]], s[t + ahead])).collect()
}

const MG_INPUTS: [&str; 4] = ["x_t-18", "x_t-12", "x_t-6", "x_t"];

/// Narendra's plant `y(k+1) = 0.3 y(k) + 0.6 y(k−1) + f(u(k))`,
/// `f(u) = 0.6 sin πu + 0.3 sin 3πu + 0.1 sin 5πu`, driven by `u`.
fn plant_rows(u: impl Iterator<Item = f64>) -> Vec<(Vec<f64>, f64)> {
    let f = |u: f64| 0.6 * (PI * u).sin() + 0.3 * (3.0 * PI * u).sin() + 0.1 * (5.0 * PI * u).sin();
    let (mut y, mut y1) = (0.0, 0.0);
    let mut rows = Vec::new();
    for u in u {
        let next = 0.3 * y + 0.6 * y1 + f(u);
        rows.push((vec![y, y1, u], next));
        y1 = y;
        y = next;
    }
    rows
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let (a, b): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
    (-2.0 * a.ln()).sqrt() * (2.0 * PI * b).cos()
}

fn friedman(rng: &mut ChaCha8Rng, n: usize) -> Vec<(Vec<f64>, f64)> {
    (0..n)
        .map(|_| {
            let x: Vec<f64> = (0..4).map(|_| rng.gen()).collect();
            let y = 10.0 * (PI * x[0] * x[1]).sin() + 20.0 * (x[2] - 0.5).powi(2) + 10.0 * x[3] + normal(rng);
            (x, y)
        })
        .collect()
}

/// The target of the covariate-shift entry.
pub fn shift_target(x1: f64, x2: f64) -> f64 {
    (PI * x1).sin() * (PI * x2).cos() + 0.5 * x1 * x2
}

/// Covariate shift: the inputs' region moves across the input space while
/// the function stays; `(train, test)`. Rules the data has left behind
/// should give way to rules where it is now.
fn shift(rng: &mut ChaCha8Rng) -> (Rows, Rows) {
    let n = 20_000;
    let draw = |c: f64, rng: &mut ChaCha8Rng| {
        let (a, b) = (c + 0.5 * (rng.gen::<f64>() - 0.5), c + 0.5 * (rng.gen::<f64>() - 0.5));
        (vec![a, b], shift_target(a, b) + 0.05 * normal(rng))
    };
    let train = (0..n).map(|i| draw(-0.75 + 1.5 * i as f64 / (n - 1) as f64, rng)).collect();
    let test = (0..1000)
        .map(|_| {
            let (x, _) = draw(0.75, rng);
            let y = shift_target(x[0], x[1]);
            (x, y)
        })
        .collect();
    (train, test)
}

/// The two functions of the drift stream (before and after the change).
pub fn drift_target(x1: f64, x2: f64, after: bool) -> f64 {
    if after {
        (0.5 * PI * x1).cos() * x2 - 0.6 * x1 * x1 + 0.4 * (PI * x2).sin()
    } else {
        (PI * x1).sin() * (0.5 * PI * x2).cos() + 0.3 * x2 * x2
    }
}

/// Samples of the drift stream, and where the function changes.
pub const DRIFT_SAMPLES: usize = 10_000;
/// Index of the first sample of the second function.
pub const DRIFT_AT: usize = 5_000;
/// Re-learning window after the change, samples, before the error is scored.
pub const DRIFT_WINDOW: usize = 1000;

fn drift_stream(rng: &mut ChaCha8Rng) -> Vec<(Vec<f64>, f64)> {
    (0..DRIFT_SAMPLES)
        .map(|i| {
            let (a, b) = (2.0 * rng.gen::<f64>() - 1.0, 2.0 * rng.gen::<f64>() - 1.0);
            (vec![a, b], drift_target(a, b, i >= DRIFT_AT) + 0.05 * normal(rng))
        })
        .collect()
}

/// The frozen-test entries of the suite (everything but the drift stream).
pub fn benchmarks() -> Vec<Benchmark> {
    let s = mackey_glass(5600);
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let plant_train = plant_rows((0..5000).map(|_| 2.0 * rng.gen::<f64>() - 1.0));
    let plant_test = plant_rows(
        (0..500).map(|k| 0.5 * (2.0 * PI * k as f64 / 250.0).sin() + 0.5 * (2.0 * PI * k as f64 / 25.0).sin()),
    );
    let fr_train = friedman(&mut rng, 5000);
    let fr_test = friedman(&mut rng, 1000);
    let (sh_train, sh_test) = shift(&mut rng);
    vec![
        Benchmark {
            name: "mackey-glass-85",
            protocol: "x(t+85) from x(t-18), x(t-12), x(t-6), x(t); train t = 201..3200, test t = 5001..5500",
            train: table(&MG_INPUTS, "x_t+85", mg_rows(&s, 201..=3200, 85)),
            test: table(&MG_INPUTS, "x_t+85", mg_rows(&s, 5001..=5500, 85)),
        },
        Benchmark {
            name: "mackey-glass-6",
            protocol: "x(t+6) from the same inputs; train t = 118..617, test t = 618..1117 (ANFIS)",
            train: table(&MG_INPUTS, "x_t+6", mg_rows(&s, 118..=617, 6)),
            test: table(&MG_INPUTS, "x_t+6", mg_rows(&s, 618..=1117, 6)),
        },
        Benchmark {
            name: "plant",
            protocol: "y(k+1) = 0.3y(k) + 0.6y(k-1) + f(u); train u ~ U[-1,1] (5000), test u = two sines (500)",
            train: table(&["y_k", "y_k-1", "u_k"], "y_k+1", plant_train),
            test: table(&["y_k", "y_k-1", "u_k"], "y_k+1", plant_test),
        },
        Benchmark {
            name: "friedman-4",
            protocol: "10 sin(pi x1 x2) + 20 (x3 - 0.5)^2 + 10 x4 + N(0, 1), x ~ U[0,1]^4; 5000 / 1000",
            train: table(&["x1", "x2", "x3", "x4"], "y", fr_train),
            test: table(&["x1", "x2", "x3", "x4"], "y", fr_test),
        },
        Benchmark {
            name: "shift",
            protocol: "sin(pi x1) cos(pi x2) + x1 x2 / 2; the input square moves corner to corner (20 000) / test in the last square, noise-free (1000)",
            train: table(&["x1", "x2"], "y", sh_train),
            test: table(&["x1", "x2"], "y", sh_test),
        },
    ]
}

/// The drift stream as one table.
pub fn drift() -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    table(&["x1", "x2"], "y", drift_stream(&mut rng))
}

/// Linear least squares `y ≈ w0 + wᵀx` fitted in closed form (SVD of the
/// design matrix) on `train`.
pub fn least_squares(train: &Dataset) -> Vec<f64> {
    let k = train.inputs.len();
    let n = train.y.len();
    let a = nalgebra::DMatrix::from_fn(n, k + 1, |r, c| if c == 0 { 1.0 } else { train.row(r)[c - 1] });
    let b = nalgebra::DVector::from_column_slice(&train.y);
    let w = a.svd(true, true).solve(&b, 1e-12).expect("SVD with both factors solves");
    w.iter().copied().collect()
}

/// Prediction of a linear model `[w0, w]`.
pub fn linear(w: &[f64], x: &[f64]) -> f64 {
    w[0] + x.iter().zip(&w[1..]).map(|(a, b)| a * b).sum::<f64>()
}

/// One row of the suite's table.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteRow {
    /// Entry name.
    pub name: &'static str,
    /// Protocol.
    pub protocol: &'static str,
    /// GENEFIS scores (frozen test, prequential, rules, counts, speed).
    pub genefis: Scores,
    /// NDEI of linear least squares on the test set.
    pub ndei_least_squares: f64,
}

/// The drift entry's figures.
#[derive(Debug, Clone, Serialize)]
pub struct DriftRow {
    /// Prequential RMSE over the 500 samples before the change.
    pub rmse_before: f64,
    /// Prequential RMSE over the 500 samples after the re-learning window.
    pub rmse_after: f64,
    /// `rmse_after / rmse_before` (the target is ≤ 1.5).
    pub ratio: f64,
    /// Re-learning window, samples.
    pub window: usize,
    /// The same ratio for linear least squares learned online (RLS).
    pub ratio_least_squares: f64,
    /// Rules at the end.
    pub rules_final: usize,
    /// Consequent resets on detected change (by the rule base at the end).
    pub drifts: u64,
    /// Rule bases replaced by a fresh one after a declared change.
    pub rule_bases_replaced: u64,
}

/// The whole suite.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteReport {
    /// Frozen-test entries.
    pub rows: Vec<SuiteRow>,
    /// The drift stream.
    pub drift: DriftRow,
}

fn window_rmse(se: &[f64]) -> f64 {
    (se.iter().sum::<f64>() / se.len() as f64).sqrt()
}

/// Recursive least squares on `[1, x]` (the online linear baseline of the
/// drift entry).
fn rls_squared_errors(d: &Dataset) -> Vec<f64> {
    let mut fit = genefis::Linear::<f64>::new(d.inputs.len());
    d.rows().zip(&d.y).map(|(x, &y)| (y - fit.learn_one(x, y)).powi(2)).collect()
}

/// Run every entry with the default parameters.
pub fn run() -> Result<SuiteReport, LabError> {
    run_with(&Setup::default())
}

/// Run every entry with one learner configuration.
pub fn run_with(setup: &Setup) -> Result<SuiteReport, LabError> {
    let mut rows = Vec::new();
    for b in benchmarks() {
        let scores = learn::evaluate(setup, &b.train, Some(&b.test))?;
        let w = least_squares(&b.train);
        let ls: Vec<(f64, f64)> = b.test.rows().zip(&b.test.y).map(|(x, &y)| (y, linear(&w, x))).collect();
        rows.push(SuiteRow {
            name: b.name,
            protocol: b.protocol,
            genefis: scores,
            ndei_least_squares: learn::ndei(&ls),
        });
    }
    let d = drift();
    let (se, reg) = learn::prequential_errors(setup, &d)?;
    let ratio_of = |se: &[f64]| {
        let before = window_rmse(&se[DRIFT_AT - 500..DRIFT_AT]);
        let after = window_rmse(&se[DRIFT_AT + DRIFT_WINDOW..DRIFT_AT + DRIFT_WINDOW + 500]);
        (before, after, after / before)
    };
    let (rmse_before, rmse_after, ratio) = ratio_of(&se);
    let drift = DriftRow {
        rmse_before,
        rmse_after,
        ratio,
        window: DRIFT_WINDOW,
        ratio_least_squares: ratio_of(&rls_squared_errors(&d)).2,
        rules_final: reg.model().len(),
        drifts: reg.model().counts().drifts,
        rule_bases_replaced: reg.replacements().0,
    };
    Ok(SuiteReport { rows, drift })
}

fn paper_growth(k: usize) -> genefis::GenefisParams<f64> {
    let p = genefis::GenefisParams::paper_literal(k);
    genefis::GenefisParams { growth: p.growth, resolution: 0.0, sigma0: p.sigma0, ..genefis::GenefisParams::new(k) }
}

fn ers_pruning(k: usize) -> genefis::GenefisParams<f64> {
    genefis::GenefisParams { pruning: genefis::Pruning::PaperErs, ..genefis::GenefisParams::new(k) }
}

fn no_pruning(k: usize) -> genefis::GenefisParams<f64> {
    genefis::GenefisParams { pruning: genefis::Pruning::Off, ..genefis::GenefisParams::new(k) }
}

/// The ablation: the default learner, the paper-literal one, and the
/// default with one mechanism switched back or off at a time.
pub fn ablation_setups() -> Vec<(&'static str, Setup)> {
    let d = Setup::default();
    let fw = d.fwgrls;
    vec![
        ("default", d.clone()),
        (
            "paper-literal (all)",
            Setup {
                params: genefis::GenefisParams::paper_literal,
                fwgrls: genefis::FwgrlsParams::paper_literal(),
                remap: false,
                global_refit: None,
                linear_stack: false,
                input_relevance: false,
                fresh_rule_base: false,
            },
        ),
        ("growth: paper datum significance", Setup { params: paper_growth, ..d.clone() }),
        ("pruning: paper ERS", Setup { params: ers_pruning, ..d.clone() }),
        ("pruning off", Setup { params: no_pruning, ..d.clone() }),
        (
            "utility: mean since birth (no window)",
            Setup {
                params: |k| genefis::GenefisParams { utility_window: 0, ..genefis::GenefisParams::new(k) },
                ..d.clone()
            },
        ),
        ("scaling: online, no re-mapping", Setup { remap: false, ..d.clone() }),
        (
            "premises: no input weighting",
            Setup {
                params: |k| genefis::GenefisParams { input_weighting: false, ..genefis::GenefisParams::new(k) },
                ..d.clone()
            },
        ),
        ("premises: no input relevance (slope spread alone)", Setup { input_relevance: false, ..d.clone() }),
        ("consequents: decay 1e-3", Setup { fwgrls: genefis::FwgrlsParams { decay: 1e-3, ..fw }, ..d.clone() }),
        ("drift: no fresh rule base at a change", Setup { fresh_rule_base: false, ..d.clone() }),
        ("change detection off", Setup { fwgrls: genefis::FwgrlsParams { drift_ratio: 0.0, ..fw }, ..d.clone() }),
        ("output: rule base alone (no linear stack)", Setup { linear_stack: false, ..d.clone() }),
        ("opt-in: global refit every 250 over 3000", Setup { global_refit: Some((250, 3000)), ..d }),
    ]
}

/// The ablation as a Markdown table: frozen NDEI per entry (rules final),
/// and the drift ratio, for every variant.
pub fn ablation() -> Result<String, LabError> {
    let names: Vec<&str> = benchmarks().iter().map(|b| b.name).collect();
    let mut s = format!("| variant | {} | drift ratio |\n|---|{}---|\n", names.join(" | "), "---|".repeat(names.len()));
    for (name, setup) in ablation_setups() {
        let r = run_with(&setup)?;
        s += &format!("| {name} |");
        for row in &r.rows {
            s += &format!(" {:.4} ({}) |", row.genefis.ndei_frozen.unwrap_or(f64::NAN), row.genefis.rules_final);
        }
        s += &format!(" {:.2} |\n", r.drift.ratio);
    }
    Ok(s)
}

/// The default parameters and seven small perturbations of them (1–3 % on
/// the resolution and the coverage, 1 % on the utility window): the
/// structure learning is path dependent, and one run can move by 10 % or
/// more under such a change.
pub fn perturbations() -> Vec<(&'static str, Setup)> {
    use genefis::GenefisParams as P;
    let d = Setup::default();
    let with = |params: fn(usize) -> P<f64>| Setup { params, ..d.clone() };
    vec![
        ("default", d.clone()),
        ("resolution 0.149", with(|k| P { resolution: 0.149, ..P::new(k) })),
        ("resolution 0.151", with(|k| P { resolution: 0.151, ..P::new(k) })),
        ("resolution 0.145", with(|k| P { resolution: 0.145, ..P::new(k) })),
        ("coverage 1.49", with(|k| P { coverage: 1.49, ..P::new(k) })),
        ("coverage 1.51", with(|k| P { coverage: 1.51, ..P::new(k) })),
        ("coverage 1.55", with(|k| P { coverage: 1.55, ..P::new(k) })),
        ("utility window 990", with(|k| P { utility_window: 990, ..P::new(k) })),
    ]
}

/// The suite under [`perturbations`], as a Markdown table: per entry the
/// default run's frozen NDEI and the mean, median, minimum and maximum
/// over all eight runs; the drift ratio likewise. The runs are independent
/// and run in parallel; the figures do not depend on the thread count.
pub fn spread() -> Result<String, LabError> {
    use rayon::prelude::*;
    let setups = perturbations();
    let runs: Vec<SuiteReport> = setups.par_iter().map(|(_, setup)| run_with(setup)).collect::<Result<Vec<_>, _>>()?;
    // `(default, mean, median, min, max)` of one figure over the runs.
    let stats = |v: Vec<f64>| {
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median = if n % 2 == 0 { 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]) } else { sorted[n / 2] };
        (v[0], v.iter().sum::<f64>() / n as f64, median, sorted[0], sorted[n - 1])
    };
    let mut s = format!(
        "Frozen NDEI over {} runs: the default and {}.\n\n| entry | default | mean | median | min | max |\n|---|---|---|---|---|---|\n",
        runs.len(),
        setups[1..].iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
    );
    for (i, row) in runs[0].rows.iter().enumerate() {
        let (d, mean, median, lo, hi) =
            stats(runs.iter().map(|r| r.rows[i].genefis.ndei_frozen.unwrap_or(f64::NAN)).collect());
        s += &format!("| {} | {d:.4} | {mean:.4} | {median:.4} | {lo:.4} | {hi:.4} |\n", row.name);
    }
    let (d, mean, median, lo, hi) = stats(runs.iter().map(|r| r.drift.ratio).collect());
    s += &format!("| drift ratio | {d:.2} | {mean:.2} | {median:.2} | {lo:.2} | {hi:.2} |\n");
    Ok(s)
}

/// The suite as a Markdown table.
pub fn markdown(r: &SuiteReport) -> String {
    let mut s = String::from(
        "| entry | GENEFIS NDEI frozen | prequential (train) | rules final/peak | added/pruned/replaced/merged | linear LS NDEI | samples/s |\n|---|---|---|---|---|---|---|\n",
    );
    for row in &r.rows {
        let g = &row.genefis;
        s += &format!(
            "| {} | {:.4} | {:.4} | {}/{} | {}/{}/{}/{} | {:.4} | {:.0} |\n",
            row.name,
            g.ndei_frozen.unwrap_or(f64::NAN),
            g.ndei_prequential_train,
            g.rules_final,
            g.rules_peak,
            g.additions,
            g.prunings,
            g.replacements,
            g.merges,
            row.ndei_least_squares,
            g.samples_per_s
        );
    }
    let d = &r.drift;
    s += &format!(
        "\nDrift stream (function changes at sample {DRIFT_AT}): prequential RMSE {:.4} over the 500 samples before the change, {:.4} over the 500 after a {}-sample window: ratio {:.2} (online linear LS: {:.2}); {} rules; consequent resets on detected change: {}; rule bases replaced by a fresh one: {}.\n",
        d.rmse_before,
        d.rmse_after,
        d.window,
        d.ratio,
        d.ratio_least_squares,
        d.rules_final,
        d.drifts,
        d.rule_bases_replaced
    );
    s
}

/// Write the suite's data as CSV files (`<name>-train.csv`, `<name>-test.csv`,
/// `drift.csv`) into `dir`, for `hexafly learn` and for other learners.
pub fn write_data(dir: &Path) -> Result<(), LabError> {
    let werr = |path: &Path, e: std::io::Error| LabError::Write { path: path.to_path_buf(), source: e };
    let stage = crate::output::Staged::begin(dir)?;
    let dir = stage.dir();
    let write = |name: String, d: &Dataset| -> Result<(), LabError> {
        let path = dir.join(name);
        let mut w = csv::Writer::from_path(&path).map_err(|e| werr(&path, e.into()))?;
        let mut header = d.inputs.clone();
        header.push(d.target.clone());
        w.write_record(&header).map_err(|e| werr(&path, e.into()))?;
        for (x, y) in d.rows().zip(&d.y) {
            let row: Vec<String> = x.iter().chain(std::iter::once(y)).map(|v| format!("{v:?}")).collect();
            w.write_record(&row).map_err(|e| werr(&path, e.into()))?;
        }
        w.flush().map_err(|e| werr(&path, e))
    };
    for b in benchmarks() {
        write(format!("{}-train.csv", b.name), &b.train)?;
        write(format!("{}-test.csv", b.name), &b.test)?;
    }
    write("drift.csv".into(), &drift())?;
    stage.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mackey_glass_has_its_known_range_and_period() {
        let s = mackey_glass(3000);
        let tail = &s[500..];
        let (lo, hi) = tail.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        // The τ = 17 attractor lives in about [0.42, 1.32].
        assert!(lo > 0.38 && lo < 0.46 && hi > 1.28 && hi < 1.36, "range [{lo}, {hi}]");
        // Aperiodic, with a dominant period near 50: the series comes back
        // close to itself after about 50 steps far more than after 25.
        let lag = |l: usize| tail.windows(l + 1).map(|w| (w[l] - w[0]).abs()).sum::<f64>();
        assert!(lag(50) < 0.6 * lag(25), "lag 50: {}, lag 25: {}", lag(50), lag(25));
        assert!((s[0] - 1.2).abs() < 1e-15);
    }

    #[test]
    fn least_squares_recovers_a_linear_map() {
        let rows = (0..50).map(|i| {
            let (a, b) = (i as f64 * 0.1, (i * i % 7) as f64);
            (vec![a, b], 1.5 - 2.0 * a + 0.25 * b)
        });
        let w = least_squares(&table(&["a", "b"], "y", rows.collect()));
        for (got, want) in w.iter().zip([1.5, -2.0, 0.25]) {
            assert!((got - want).abs() < 1e-10, "{got} vs {want}");
        }
    }
}
