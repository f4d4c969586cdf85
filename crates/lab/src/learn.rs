//! GENEFIS as an online regressor on CSV files (`hexafly learn`).

use crate::error::LabError;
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
    let file_err = |what: String| LabError::File { file: path.to_path_buf(), what };
    let text = std::fs::read_to_string(path).map_err(|e| file_err(format!("cannot read: {e}")))?;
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
            let v: f64 = cell.trim().parse().ok().filter(|v: &f64| v.is_finite()).ok_or_else(|| LabError::Data {
                file: path.to_path_buf(),
                line,
                column: format!("{} ({})", j + 1, header[j]),
                what: format!("`{cell}` is not a finite number"),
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

/// What `hexafly learn` reports.
#[derive(Debug, Clone, Serialize)]
pub struct LearnReport {
    /// Training file.
    pub train: PathBuf,
    /// Test file, if any.
    pub test: Option<PathBuf>,
    /// Which predictions the error refers to: `prequential-train`,
    /// `test-frozen` or `test-prequential`.
    pub evaluated_on: &'static str,
    /// Samples in the training file.
    pub samples_train: usize,
    /// Samples in the test file.
    pub samples_test: usize,
    /// Root mean square error of the evaluated predictions.
    pub rmse: f64,
    /// RMSE divided by the standard deviation of the evaluated targets.
    pub ndei: f64,
    /// Rules at the end.
    pub rules_final: usize,
    /// Most rules at any time.
    pub rules_peak: usize,
    /// Learning throughput over the training pass, samples per second.
    pub samples_per_s: f64,
    /// `(target, prediction)` of the evaluated samples.
    #[serde(skip)]
    pub predictions: Vec<(f64, f64)>,
}

fn rmse_ndei(p: &[(f64, f64)]) -> (f64, f64) {
    let n = p.len() as f64;
    let rmse = (p.iter().map(|(t, y)| (t - y).powi(2)).sum::<f64>() / n).sqrt();
    let mean = p.iter().map(|(t, _)| t).sum::<f64>() / n;
    let sd = (p.iter().map(|(t, _)| (t - mean).powi(2)).sum::<f64>() / n).sqrt();
    (rmse, if sd > 0.0 { rmse / sd } else { f64::NAN })
}

/// Learn on `train` in one pass (test-then-train), then predict `test`
/// frozen, or prequentially when `prequential`. Input ranges are learned
/// online from the training data. Uses [`GenefisParams::regression`].
pub fn run(
    train: &Path,
    test: Option<&Path>,
    target: Option<&str>,
    prequential: bool,
) -> Result<LearnReport, LabError> {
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
    let k = tr.inputs.len();
    let mut reg = Regressor::new(GenefisParams::regression(k), FwgrlsParams::default(), Scaling::Online)
        .map_err(|e| LabError::Invalid(e.to_string()))?;
    let mut preq = Vec::with_capacity(tr.y.len());
    let start = Instant::now();
    for (x, &y) in tr.x.iter().zip(&tr.y) {
        let (p, _) = reg.learn_one(x, y).map_err(|e| LabError::Invalid(e.to_string()))?;
        preq.push((y, p));
    }
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    let samples_per_s = tr.y.len() as f64 / secs;
    let (evaluated_on, predictions) = match &te {
        None => ("prequential-train", preq),
        Some(te) => {
            let mut out = Vec::with_capacity(te.y.len());
            for (x, &y) in te.x.iter().zip(&te.y) {
                let p = if prequential { reg.learn_one(x, y).map(|r| r.0) } else { reg.predict(x) };
                out.push((y, p.map_err(|e| LabError::Invalid(e.to_string()))?));
            }
            (if prequential { "test-prequential" } else { "test-frozen" }, out)
        }
    };
    let (rmse, ndei) = rmse_ndei(&predictions);
    Ok(LearnReport {
        train: train.to_path_buf(),
        test: test.map(Path::to_path_buf),
        evaluated_on,
        samples_train: tr.y.len(),
        samples_test: te.as_ref().map_or(0, |t| t.y.len()),
        rmse,
        ndei,
        rules_final: reg.model().len(),
        rules_peak: reg.model().peak_rules(),
        samples_per_s,
        predictions,
    })
}

/// Write `dir/predictions.csv` (`target,prediction`), creating `dir`.
pub fn write_predictions(dir: &Path, report: &LearnReport) -> Result<PathBuf, LabError> {
    let werr = |path: &Path, e: std::io::Error| LabError::Write { path: path.to_path_buf(), source: e };
    std::fs::create_dir_all(dir).map_err(|e| werr(dir, e))?;
    let path = dir.join("predictions.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| werr(&path, e.into()))?;
    w.write_record(["target", "prediction"]).map_err(|e| werr(&path, e.into()))?;
    for (t, p) in &report.predictions {
        w.write_record([t.to_string(), p.to_string()]).map_err(|e| werr(&path, e.into()))?;
    }
    w.flush().map_err(|e| werr(&path, e))?;
    Ok(path)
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
