//! GENEFIS as an online regressor on CSV files (`hexafly learn`).

use crate::common::{read_capped, LabError, MAX_DATA_BYTES};
use genefis::{FwgrlsParams, GenefisParams, Regressor, Scaling};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A numeric table: inputs and one target column.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Input column names.
    pub inputs: Vec<String>,
    /// Target column name.
    pub target: String,
    /// Input rows.
    pub x: Vec<Vec<f64>>,
    /// Targets.
    pub y: Vec<f64>,
}

/// Read a CSV with a header row; the target is the last column unless
/// `target` names one. Every cell must be a finite number.
pub fn load_csv(path: &Path, target: Option<&str>) -> Result<Dataset, LabError> {
    let text = read_capped(path, MAX_DATA_BYTES)?;
    parse_csv(&text, path, target)
}

/// Most input columns of a learning file (GENEFIS's limit on k).
pub const MAX_INPUT_COLUMNS: usize = 64;

/// [`load_csv`] on text already read; `path` names it in messages.
pub fn parse_csv(text: &str, path: &Path, target: Option<&str>) -> Result<Dataset, LabError> {
    let file_err = |what: String| LabError::File { file: path.to_path_buf(), what };
    if text.trim().is_empty() {
        return Err(file_err("the file is empty".into()));
    }
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).flexible(true).from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| file_err(format!("cannot read the header row: {e}")))?
        .iter()
        .map(|s| s.trim().to_string())
        .collect();
    if header.len() < 2 {
        return Err(file_err(format!("needs at least two columns (inputs and a target), found {}", header.len())));
    }
    if header.len() - 1 > MAX_INPUT_COLUMNS {
        return Err(file_err(format!(
            "has {} input columns besides the target; at most {MAX_INPUT_COLUMNS} are allowed",
            header.len() - 1
        )));
    }
    let t = match target {
        None => header.len() - 1,
        Some(name) => header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| file_err(format!("no column named `{name}` (columns: {})", header.join(", "))))?,
    };
    let mut x = Vec::new();
    let mut y = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let line = i as u64 + 2;
        let rec = rec.map_err(|e| file_err(format!("line {line}: {e}")))?;
        if rec.len() != header.len() {
            return Err(LabError::Data {
                file: path.to_path_buf(),
                line,
                column: format!("{}", rec.len().min(header.len()) + 1),
                what: format!("expected {} fields like the header, found {}", header.len(), rec.len()),
            });
        }
        let mut row = Vec::with_capacity(header.len() - 1);
        for (j, cell) in rec.iter().enumerate() {
            let v: f64 = cell
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && v.abs() <= genefis::MAX_MAGNITUDE)
                .ok_or_else(|| LabError::Data {
                    file: path.to_path_buf(),
                    line,
                    column: format!("{} ({})", j + 1, header[j]),
                    what: format!(
                        "`{}` is not a finite number of magnitude at most 1e150 (a larger one overflows the learner's squares)",
                        cell.chars().take(40).collect::<String>()
                    ),
                })?;
            if j == t {
                y.push(v);
            } else {
                row.push(v);
            }
        }
        x.push(row);
    }
    if y.is_empty() {
        return Err(file_err("has a header but no data rows".into()));
    }
    let inputs = header.iter().enumerate().filter(|(j, _)| *j != t).map(|(_, h)| h.clone()).collect();
    Ok(Dataset { inputs, target: header[t].clone(), x, y })
}

/// Scores of one learning run: the model learned in one pass over the
/// training data (test-then-train), then the test data predicted with the
/// model frozen and, on a copy, prequentially (predict, then learn).
#[derive(Debug, Clone, Serialize)]
pub struct Scores {
    /// Samples in the training data.
    pub samples_train: usize,
    /// Samples in the test data (0 without one).
    pub samples_test: usize,
    /// RMSE on the test data, model frozen after training.
    pub rmse_frozen: Option<f64>,
    /// NDEI (RMSE / standard deviation of the targets) of the same.
    pub ndei_frozen: Option<f64>,
    /// RMSE on the test data, predict-then-learn on a copy of the model.
    pub rmse_prequential: Option<f64>,
    /// NDEI of the same.
    pub ndei_prequential: Option<f64>,
    /// Prequential RMSE over the training pass.
    pub rmse_prequential_train: f64,
    /// Prequential NDEI over the training pass.
    pub ndei_prequential_train: f64,
    /// Rules at the end of training.
    pub rules_final: usize,
    /// Most rules at any time during training.
    pub rules_peak: usize,
    /// Rules added during training (replacements included).
    pub additions: u64,
    /// Rules pruned during training.
    pub prunings: u64,
    /// Rules replaced to make room at R_max.
    pub replacements: u64,
    /// Pairs of rules merged to make room at R_max.
    pub merges: u64,
    /// Rules whose consequent was reset on a detected change.
    pub drifts: u64,
    /// Learning throughput over the training pass, samples per second.
    pub samples_per_s: f64,
    /// What a user should know about this fit ([`diagnose`]); empty when
    /// nothing is wrong.
    pub warnings: Vec<String>,
    /// `(target, frozen, prequential)` on the test data, or
    /// `(target, prequential, prequential)` on the training data without one.
    #[serde(skip)]
    pub predictions: Vec<(f64, f64, f64)>,
}

/// What `hexafly learn` reports.
#[derive(Debug, Clone, Serialize)]
pub struct LearnReport {
    /// Training file.
    pub train: PathBuf,
    /// Test file, if any.
    pub test: Option<PathBuf>,
    /// The scores.
    #[serde(flatten)]
    pub scores: Scores,
}

/// RMSE of `(target, prediction)` pairs.
pub fn rmse(p: &[(f64, f64)]) -> f64 {
    (p.iter().map(|(t, y)| (t - y).powi(2)).sum::<f64>() / p.len() as f64).sqrt()
}

/// NDEI of `(target, prediction)` pairs: RMSE over the targets' standard
/// deviation (NaN for constant targets).
pub fn ndei(p: &[(f64, f64)]) -> f64 {
    let n = p.len() as f64;
    let mean = p.iter().map(|(t, _)| t).sum::<f64>() / n;
    let sd = (p.iter().map(|(t, _)| (t - mean).powi(2)).sum::<f64>() / n).sqrt();
    if sd > 0.0 {
        rmse(p) / sd
    } else {
        f64::NAN
    }
}

fn invalid(e: genefis::GenefisError) -> LabError {
    LabError::Invalid(e.to_string())
}

/// A learner configuration: the rule base's parameters (for any `k`), the
/// consequent learner's and the input scaling.
#[derive(Debug, Clone)]
pub struct Setup {
    /// Makes the rule-base parameters for `k` inputs.
    pub params: fn(usize) -> GenefisParams<f64>,
    /// Consequent learner.
    pub fwgrls: FwgrlsParams<f64>,
    /// Online scaling with exact re-mapping (`true`) or without.
    pub remap: bool,
}

impl Default for Setup {
    /// [`GenefisParams::new`], FWGRLS defaults, online input ranges with
    /// exact re-mapping: what `hexafly learn` uses.
    fn default() -> Self {
        Self { params: GenefisParams::new, fwgrls: FwgrlsParams::default(), remap: true }
    }
}

impl Setup {
    /// A regressor for `k` inputs.
    pub fn regressor(&self, k: usize) -> Result<Regressor<f64>, LabError> {
        let scaling = if self.remap { Scaling::Online } else { Scaling::OnlineUnmapped };
        Regressor::new((self.params)(k), self.fwgrls, scaling).map_err(invalid)
    }
}

/// Learn `d` prequentially; the squared error of each prediction made
/// before its update, and the learned model.
pub fn prequential_errors(setup: &Setup, d: &Dataset) -> Result<(Vec<f64>, Regressor<f64>), LabError> {
    let mut reg = setup.regressor(d.inputs.len())?;
    let mut se = Vec::with_capacity(d.y.len());
    for (x, &y) in d.x.iter().zip(&d.y) {
        let (p, _) = reg.learn_one(x, y).map_err(invalid)?;
        se.push((y - p).powi(2));
    }
    Ok((se, reg))
}

/// Fewest training samples per consequent parameter before a fit is
/// called thin (each rule's linear consequent has k + 1 parameters).
pub const MIN_SAMPLES_PER_PARAMETER: f64 = 2.0;
/// Samples without a new rule before a high error counts as a stall.
pub const STALL_SAMPLES: usize = 500;
/// Prequential NDEI above which a stalled base is reported.
pub const STALL_NDEI: f64 = 0.5;

/// What the learner says about a fit, so that a bad one is not silent:
///
/// - the rule base stopped growing (no rule added in the last
///   max(500, n/4) samples, below R_max) while the prequential NDEI over
///   those samples is at least 0.5;
/// - fewer than 2 training samples per consequent parameter
///   (`n / (R (k + 1))`): the rules' linear models are fit to few points;
/// - the prequential NDEI over the last quarter of the stream is at least
///   1: no better than predicting the mean.
///
/// `recent` holds (target, prediction before learning) of the samples
/// since the last rule was added, at most the last `n` of them.
pub fn diagnose(
    k: usize,
    r_max: usize,
    rules: usize,
    samples: usize,
    since_added: usize,
    recent: &[(f64, f64)],
    last_quarter: &[(f64, f64)],
) -> Vec<String> {
    let mut out = Vec::new();
    let window = STALL_SAMPLES.max(samples / 4);
    if rules < r_max && since_added >= window && recent.len() >= window {
        let e = ndei(recent);
        if e >= STALL_NDEI {
            out.push(format!(
                "the rule base stopped growing at {rules} rules {since_added} samples ago while the prequential NDEI since then is {e:.3}: the growth test does not fire where the error is high (a smaller coverage lets it)"
            ));
        }
    }
    let per = samples as f64 / (rules.max(1) * (k + 1)) as f64;
    if per < MIN_SAMPLES_PER_PARAMETER {
        out.push(format!(
            "{samples} samples for {rules} rules of {} parameters each ({per:.1} per parameter, fewer than {MIN_SAMPLES_PER_PARAMETER}): the local models rest on few points; fewer rules (r_max) or more data",
            k + 1
        ));
    }
    if last_quarter.len() >= 20 {
        let e = ndei(last_quarter);
        if e >= 1.0 {
            out.push(format!(
                "the prequential NDEI over the last {} samples is {e:.3}: no better than predicting their mean",
                last_quarter.len()
            ));
        }
    }
    out
}

/// Learn `train` in one pass, then score `test` frozen and prequentially.
pub fn evaluate(setup: &Setup, train: &Dataset, test: Option<&Dataset>) -> Result<Scores, LabError> {
    let mut reg = setup.regressor(train.inputs.len())?;
    let mut preq = Vec::with_capacity(train.y.len());
    let mut last_added = 0;
    let start = Instant::now();
    for (i, (x, &y)) in train.x.iter().zip(&train.y).enumerate() {
        let (p, info) = reg.learn_one(x, y).map_err(invalid)?;
        if info.added {
            last_added = i;
        }
        preq.push((y, p));
    }
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    let m = reg.model();
    let (counts, rules_final, rules_peak, r_max) = (*m.counts(), m.len(), m.peak_rules(), m.params().r_max());
    let (mut frozen, mut online) = (Vec::new(), Vec::new());
    if let Some(te) = test {
        let mut copy = reg.clone();
        for (x, &y) in te.x.iter().zip(&te.y) {
            frozen.push((y, reg.predict(x).map_err(invalid)?));
            online.push((y, copy.learn_one(x, y).map_err(invalid)?.0));
        }
    }
    let some = |p: &[(f64, f64)], f: fn(&[(f64, f64)]) -> f64| (!p.is_empty()).then(|| f(p));
    let n = preq.len();
    let mut warnings = diagnose(
        train.inputs.len(),
        r_max,
        rules_final,
        n,
        n.saturating_sub(last_added + 1),
        &preq[(last_added + 1).min(n)..],
        &preq[n - n / 4..],
    );
    if let Some(e) = some(&frozen, ndei).filter(|e| *e >= 1.0) {
        warnings
            .push(format!("the frozen model's test NDEI is {e:.3}: worse on the test data than predicting its mean"));
    }
    let predictions = if test.is_some() {
        frozen.iter().zip(&online).map(|(a, b)| (a.0, a.1, b.1)).collect()
    } else {
        preq.iter().map(|&(t, p)| (t, p, p)).collect()
    };
    Ok(Scores {
        samples_train: train.y.len(),
        samples_test: test.map_or(0, |t| t.y.len()),
        rmse_frozen: some(&frozen, rmse),
        ndei_frozen: some(&frozen, ndei),
        rmse_prequential: some(&online, rmse),
        ndei_prequential: some(&online, ndei),
        rmse_prequential_train: rmse(&preq),
        ndei_prequential_train: ndei(&preq),
        rules_final,
        rules_peak,
        additions: counts.additions,
        prunings: counts.prunings,
        replacements: counts.replacements,
        merges: counts.merges,
        drifts: counts.drifts,
        samples_per_s: train.y.len() as f64 / secs,
        warnings,
        predictions,
    })
}

/// `hexafly learn`: read the files, learn, score. Input ranges are learned
/// online from the training data (exactly re-mapped, see
/// [`genefis::Scaling::Online`]).
pub fn run(train: &Path, test: Option<&Path>, target: Option<&str>) -> Result<LearnReport, LabError> {
    let tr = load_csv(train, target)?;
    let te = test.map(|p| load_csv(p, target)).transpose()?;
    if let Some(te) = &te {
        if te.inputs != tr.inputs || te.target != tr.target {
            return Err(LabError::File {
                file: test.unwrap().to_path_buf(),
                what: format!(
                    "columns differ from the training file ({} → {} vs {} → {})",
                    te.inputs.join(","),
                    te.target,
                    tr.inputs.join(","),
                    tr.target
                ),
            });
        }
    }
    let scores = evaluate(&Setup::default(), &tr, te.as_ref())?;
    Ok(LearnReport { train: train.to_path_buf(), test: test.map(Path::to_path_buf), scores })
}

/// Write `dir/predictions.csv`, creating `dir`: `target,frozen,prequential`
/// with a test file, `target,prequential` (the training pass) without.
pub fn write_predictions(dir: &Path, report: &LearnReport) -> Result<PathBuf, LabError> {
    let werr = |path: &Path, e: std::io::Error| LabError::Write { path: path.to_path_buf(), source: e };
    let stage = crate::output::Staged::begin(dir)?;
    let path = stage.dir().join("predictions.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| werr(&path, e.into()))?;
    let with_test = report.test.is_some();
    let header: &[&str] = if with_test { &["target", "frozen", "prequential"] } else { &["target", "prequential"] };
    w.write_record(header).map_err(|e| werr(&path, e.into()))?;
    for &(t, a, b) in &report.scores.predictions {
        let row = if with_test {
            vec![t.to_string(), a.to_string(), b.to_string()]
        } else {
            vec![t.to_string(), a.to_string()]
        };
        w.write_record(&row).map_err(|e| werr(&path, e.into()))?;
    }
    w.flush().map_err(|e| werr(&path, e))?;
    drop(w);
    stage.commit()?;
    Ok(dir.join("predictions.csv"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str, body: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hexafly-learn-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        p
    }

    #[test]
    fn bad_files_name_file_line_and_column() {
        let e = load_csv(&tmp("ragged.csv", "a,b,y\n1,2,3\n4,5\n"), None).unwrap_err().to_string();
        assert!(e.contains("ragged.csv: line 3"), "{e}");
        let e = load_csv(&tmp("nan.csv", "a,b,y\n1,2,3\n4,x,6\n"), None).unwrap_err().to_string();
        assert!(e.contains("line 3, column 2 (b)") && e.contains("`x`"), "{e}");
        let e = load_csv(&tmp("empty.csv", ""), None).unwrap_err().to_string();
        assert!(e.contains("empty"), "{e}");
        let e = load_csv(Path::new("/nonexistent/file.csv"), None).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/file.csv: cannot read"), "{e}");
        let e = load_csv(&tmp("t.csv", "a,b,y\n1,2,3\n"), Some("z")).unwrap_err().to_string();
        assert!(e.contains("no column named `z`"), "{e}");
    }

    #[test]
    fn target_column_by_name() {
        let d = load_csv(&tmp("named.csv", "y,a,b\n3,1,2\n6,4,5\n"), Some("y")).unwrap();
        assert_eq!(d.inputs, vec!["a", "b"]);
        assert_eq!(d.y, vec![3.0, 6.0]);
        assert_eq!(d.x[1], vec![4.0, 5.0]);
    }
}

#[cfg(test)]
mod diagnose_tests {
    use super::*;

    /// Predictions with a given NDEI: targets ±1 alternating, predictions
    /// off by `e` (the NDEI is `e`, the targets' deviation being 1).
    fn pairs(n: usize, e: f64) -> Vec<(f64, f64)> {
        (0..n).map(|i| if i % 2 == 0 { (1.0, 1.0 - e) } else { (-1.0, -1.0 + e) }).collect()
    }

    #[test]
    fn a_good_fit_says_nothing() {
        let p = pairs(4000, 0.1);
        assert!(diagnose(4, 32, 20, 4000, 3000, &p[1000..], &p[3000..]).is_empty());
    }

    #[test]
    fn a_stall_with_a_high_error_is_named_but_not_a_full_base_or_a_short_stall() {
        let p = pairs(4000, 0.6);
        let w = diagnose(4, 32, 5, 4000, 3000, &p[1000..], &p[3900..]);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("stopped growing at 5 rules 3000 samples ago") && w[0].contains("0.600"), "{w:?}");
        assert!(diagnose(4, 5, 5, 4000, 3000, &p[1000..], &p[3900..]).is_empty(), "at R_max growth cannot go on");
        assert!(diagnose(4, 32, 5, 4000, 900, &p[3100..], &p[3900..]).is_empty(), "900 < max(500, n/4)");
    }

    #[test]
    fn thin_data_and_worse_than_the_mean_are_named() {
        let p = pairs(354, 1.5);
        let w = diagnose(10, 32, 32, 354, 10, &p[344..], &p[266..]);
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("1.0 per parameter"), "{w:?}");
        assert!(w[1].contains("1.500") && w[1].contains("no better than predicting their mean"), "{w:?}");
    }
}
