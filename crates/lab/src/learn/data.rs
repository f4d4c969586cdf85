//! GENEFIS as an online regressor on CSV files (`hexafly learn`).

use crate::common::{open_capped, LabError, MAX_DATA_BYTES};
use genefis::{FwgrlsParams, GenefisParams, Regressor, Scaling};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A numeric table: inputs and one target column, the inputs held
/// row-major in one vector (`inputs.len()` values a row), so that a row
/// costs its numbers and nothing else.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Input column names.
    pub inputs: Vec<String>,
    /// Target column name.
    pub target: String,
    /// Input rows, row-major.
    pub x: Vec<f64>,
    /// Targets.
    pub y: Vec<f64>,
}

impl Dataset {
    /// A table from `(inputs, target)` rows of `inputs.len()` values each.
    pub fn from_rows(inputs: Vec<String>, target: String, rows: impl IntoIterator<Item = (Vec<f64>, f64)>) -> Self {
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for (r, t) in rows {
            debug_assert_eq!(r.len(), inputs.len());
            x.extend_from_slice(&r);
            y.push(t);
        }
        Self { inputs, target, x, y }
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    /// Row `i`'s inputs.
    pub fn row(&self, i: usize) -> &[f64] {
        let k = self.inputs.len();
        &self.x[i * k..(i + 1) * k]
    }

    /// Every row's inputs, in order.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.x.chunks_exact(self.inputs.len().max(1)).take(self.y.len())
    }

    /// Rows `r` as a table of their own.
    pub fn slice(&self, r: std::ops::Range<usize>) -> Self {
        let k = self.inputs.len();
        Self {
            inputs: self.inputs.clone(),
            target: self.target.clone(),
            x: self.x[r.start * k..r.end * k].to_vec(),
            y: self.y[r].to_vec(),
        }
    }
}

/// Bytes `hexafly learn` holds per row of `k` inputs besides the rows
/// themselves: the prequential pair (16) and the written predictions (24);
/// a test row also its frozen and online pairs (32). Used to refuse a file
/// that cannot fit before reading it.
const LEARN_BYTES_PER_ROW: u64 = 16 + 24 + 32;

/// Read a CSV with a header row; the target is the last column unless
/// `target` names one. Every cell must be a finite number. The file is
/// read as a stream (never whole in memory): once to count its lines, so
/// that a file whose rows cannot fit in the memory this process may use
/// is refused before any work, then to parse it into row-major `f64`s.
pub fn load_csv(path: &Path, target: Option<&str>) -> Result<Dataset, LabError> {
    let file_err = |what: String| LabError::File { file: path.to_path_buf(), what };
    let (file, bytes) = open_capped(path, MAX_DATA_BYTES)?;
    let lines = count_lines(file).map_err(|e| file_err(format!("cannot read: {e}")))?;
    let (file, _) = open_capped(path, MAX_DATA_BYTES)?;
    // Work stays bounded if the file grows while it is read.
    let mut rdr = std::io::BufReader::with_capacity(1 << 16, std::io::Read::take(file, MAX_DATA_BYTES + 1));
    let header = first_line(&mut rdr).map_err(|e| file_err(format!("cannot read: {e}")))?;
    // A row holds at most as many numbers as the header has columns.
    let columns = header.split(',').count().max(2) as u64;
    let need = lines.saturating_mul(8 * columns + LEARN_BYTES_PER_ROW);
    if let Some(room) = memory_room() {
        if need > room {
            return Err(file_err(format!(
                "has {lines} lines of {columns} columns ({}): learning them needs about {} of memory, and this process may use about {} (its address-space limit or the memory available)",
                mb(bytes),
                mb(need),
                mb(room)
            )));
        }
    }
    let chained = std::io::Read::chain(std::io::Cursor::new(header.into_bytes()), rdr);
    parse_reader(chained, path, target, lines as usize)
}

fn mb(n: u64) -> String {
    format!("{:.0} MB", n as f64 / 1e6)
}

fn count_lines(f: std::fs::File) -> std::io::Result<u64> {
    use std::io::Read;
    let mut buf = vec![0u8; 1 << 16];
    let (mut n, mut r, mut last) = (0u64, f.take(MAX_DATA_BYTES + 1), b'\n');
    loop {
        let k = r.read(&mut buf)?;
        if k == 0 {
            break;
        }
        n += buf[..k].iter().filter(|&&b| b == b'\n').count() as u64;
        last = buf[k - 1];
    }
    Ok(n + u64::from(last != b'\n'))
}

fn first_line(r: &mut impl std::io::BufRead) -> std::io::Result<String> {
    let mut bytes = Vec::new();
    r.read_until(b'\n', &mut bytes)?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// The memory this process may still take, bytes: the smaller of the
/// address-space limit less what it has mapped (`/proc/self/limits`,
/// `/proc/self/status`) and the memory available (`/proc/meminfo`); `None`
/// where neither can be read.
fn memory_room() -> Option<u64> {
    let field = |text: &str, key: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        line[key.len()..].split_whitespace().next()?.parse().ok()
    };
    let available =
        std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| field(&t, "MemAvailable:")).map(|kb| kb * 1024);
    let limit = std::fs::read_to_string("/proc/self/limits").ok().and_then(|t| field(&t, "Max address space"));
    let mapped =
        std::fs::read_to_string("/proc/self/status").ok().and_then(|t| field(&t, "VmSize:")).map(|kb| kb * 1024);
    let by_limit = limit.map(|l| l.saturating_sub(mapped.unwrap_or(0)));
    match (available, by_limit) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Most input columns of a learning file (GENEFIS's limit on k).
pub const MAX_INPUT_COLUMNS: usize = 64;

/// [`load_csv`] on text already read; `path` names it in messages.
pub fn parse_csv(text: &str, path: &Path, target: Option<&str>) -> Result<Dataset, LabError> {
    parse_reader(text.as_bytes(), path, target, 0)
}

/// [`parse_csv`] from a reader, with room reserved for `rows` rows.
fn parse_reader(r: impl std::io::Read, path: &Path, target: Option<&str>, rows: usize) -> Result<Dataset, LabError> {
    let file_err = |what: String| LabError::File { file: path.to_path_buf(), what };
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).flexible(true).from_reader(r);
    let header: Vec<String> = match rdr.headers() {
        Ok(h) if h.iter().all(|c| c.trim().is_empty()) && h.len() <= 1 => {
            return Err(file_err("the file is empty".into()));
        }
        Ok(h) => h.iter().map(|s| s.trim().to_string()).collect(),
        Err(e) => return Err(file_err(format!("cannot read the header row: {e}"))),
    };
    if header.len() < 2 {
        return Err(file_err(format!("needs at least two columns (inputs and a target), found {}", header.len())));
    }
    if header.len() - 1 > MAX_INPUT_COLUMNS {
        return Err(file_err(format!(
            "has {} input columns besides the target; at most {MAX_INPUT_COLUMNS} are allowed",
            header.len() - 1
        )));
    }
    for (j, h) in header.iter().enumerate() {
        if let Some(k) = header[..j].iter().position(|g| g == h) {
            return Err(file_err(format!(
                "columns {} and {} of the header are both named `{}`: name each column once (--target picks a column by name)",
                k + 1,
                j + 1,
                h.chars().take(40).collect::<String>()
            )));
        }
    }
    let t = match target {
        None => header.len() - 1,
        Some(name) => header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| file_err(format!("no column named `{name}` (columns: {})", header.join(", "))))?,
    };
    let mut x = Vec::with_capacity(rows * (header.len() - 1));
    let mut y = Vec::with_capacity(rows);
    let mut rec = csv::StringRecord::new();
    let mut i = 0u64;
    loop {
        let line = i + 2;
        match rdr.read_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(file_err(format!("line {line}: {e}"))),
        }
        i += 1;
        // A field that holds a line break can only be quoted, and in numbers
        // a quoted line break is a quote left open: it swallowed the lines
        // after it (reported as a field count or a bad number otherwise).
        if let Some(j) = rec.iter().position(|c| c.contains(['\n', '\r'])) {
            return Err(LabError::Data {
                file: path.to_path_buf(),
                line,
                column: format!("{} ({})", j + 1, header.get(j).map_or("?", String::as_str)),
                what: "a `\"` opens a quoted field that is not closed on its line (it runs over the lines after it)"
                    .into(),
            });
        }
        if rec.len() != header.len() {
            return Err(LabError::Data {
                file: path.to_path_buf(),
                line,
                column: format!("{}", rec.len().min(header.len()) + 1),
                what: format!("expected {} fields like the header, found {}", header.len(), rec.len()),
            });
        }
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
                x.push(v);
            }
        }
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
    /// Global refits of the consequents installed during training (0 unless
    /// the refit is on, [`Setup::global_refit`]).
    pub refits: u64,
    /// Changes of the function the refit's detector declared (each restarted
    /// its window).
    pub refit_changes: u64,
    /// The rule base's weight in the output at the end of training, against
    /// the online linear fit's ([`Regressor::stack_weight`]).
    pub stack_weight: f64,
    /// Changes the linear fit's detector declared during training.
    pub linear_changes: u64,
    /// Fresh rule bases, started at those changes, that replaced the rule
    /// base ([`Regressor::replacements`]); the structure counts above are
    /// then the last one's.
    pub rule_bases_replaced: u64,
    /// Each input column and its relevance at the end of training, in
    /// [0.02, 1]: whether the target bends along it
    /// ([`genefis::Genefis::input_relevance`]).
    pub input_relevance: Vec<(String, f64)>,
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
    /// Opt-in global refit of the consequents, `(period, window)`
    /// ([`Regressor::with_global_refit`]); `None` by default.
    pub global_refit: Option<(usize, usize)>,
    /// The output stacks the rule base with the online linear fit
    /// ([`Regressor::stack_weight`]); `false` is the rule base alone.
    pub linear_stack: bool,
    /// The premise weights include each input's relevance, from the
    /// target's curvature ([`Regressor::without_input_relevance`] is
    /// `false`).
    pub input_relevance: bool,
    /// A fresh rule base starts at a declared change of the function and
    /// replaces the old one when it predicts better
    /// ([`Regressor::without_fresh_rule_base`] is `false`).
    pub fresh_rule_base: bool,
}

impl Default for Setup {
    /// [`GenefisParams::new`], FWGRLS defaults, online input ranges with
    /// exact re-mapping, the linear stack: what `hexafly learn` uses.
    fn default() -> Self {
        Self {
            params: GenefisParams::new,
            fwgrls: FwgrlsParams::default(),
            remap: true,
            global_refit: None,
            linear_stack: true,
            input_relevance: true,
            fresh_rule_base: true,
        }
    }
}

impl Setup {
    /// A regressor for `k` inputs.
    pub fn regressor(&self, k: usize) -> Result<Regressor<f64>, LabError> {
        let scaling = if self.remap { Scaling::Online } else { Scaling::OnlineUnmapped };
        let reg = Regressor::new((self.params)(k), self.fwgrls, scaling).map_err(invalid)?;
        let reg = if self.linear_stack { reg } else { reg.without_linear_stack() };
        let reg = if self.input_relevance { reg } else { reg.without_input_relevance() };
        let reg = if self.fresh_rule_base { reg } else { reg.without_fresh_rule_base() };
        match self.global_refit {
            Some((period, window)) => reg.with_global_refit(period, window).map_err(invalid),
            None => Ok(reg),
        }
    }
}

/// Learn `d` prequentially; the squared error of each prediction made
/// before its update, and the learned model.
pub fn prequential_errors(setup: &Setup, d: &Dataset) -> Result<(Vec<f64>, Regressor<f64>), LabError> {
    let mut reg = setup.regressor(d.inputs.len())?;
    let mut se = Vec::with_capacity(d.y.len());
    for (x, &y) in d.rows().zip(&d.y) {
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

/// The shape of a fitted rule base, for [`diagnose`].
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    /// Inputs k.
    pub k: usize,
    /// Most rules R_max.
    pub r_max: usize,
    /// Rules now.
    pub rules: usize,
}

/// What the learner says about a fit, so that a bad one is not silent:
///
/// - the rule base stopped growing (no rule added in the last
///   max(500, n/4) samples, below R_max) while the prequential NDEI over
///   those samples is at least 0.5;
/// - fewer than 2 training samples per consequent parameter
///   (`n / (R (k + 1))`): the rules' linear models are fit to few points;
/// - the prequential NDEI over the last quarter of the stream is at least
///   1: no better than predicting the mean;
/// - the rule base's own prequential NDEI over them is no lower than the
///   online linear least-squares fit's (`parts`: the two predictions
///   before learning each of `last_quarter`'s samples,
///   [`genefis::Regressor::last_parts`]): the rule base does not pay for
///   itself, and the output leans on the linear fit.
///
/// `recent` holds (target, prediction before learning) of the samples
/// since the last rule was added, at most the last `n` of them.
pub fn diagnose(
    Shape { k, r_max, rules }: Shape,
    samples: usize,
    since_added: usize,
    recent: &[(f64, f64)],
    last_quarter: &[(f64, f64)],
    parts: &[(f64, f64)],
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
        if parts.len() == last_quarter.len() {
            let of = |f: fn(&(f64, f64)) -> f64| -> f64 {
                let v: Vec<(f64, f64)> = last_quarter.iter().zip(parts).map(|(&(t, _), p)| (t, f(p))).collect();
                ndei(&v)
            };
            let (r, l) = (of(|p| p.0), of(|p| p.1));
            if r >= l {
                out.push(format!(
                    "the rule base's own prequential NDEI over the last {} samples is {r:.3}, no better than an online linear least-squares fit's {l:.3}: the rule base does not pay for itself here (with many inputs every sample is novel and each rule rests on few points), and the output leans on the linear fit; a linear model, fewer inputs or more data",
                    last_quarter.len()
                ));
            }
        }
    }
    out
}

/// Learn `train` in one pass, then score `test` frozen and prequentially.
pub fn evaluate(setup: &Setup, train: &Dataset, test: Option<&Dataset>) -> Result<Scores, LabError> {
    let mut reg = setup.regressor(train.inputs.len())?;
    let mut preq = Vec::with_capacity(train.y.len());
    // The rule base's and the linear fit's own predictions over the last
    // quarter, for the warnings.
    let quarter = train.y.len() - train.y.len() / 4;
    let mut parts = Vec::with_capacity(train.y.len() / 4);
    let mut last_added = 0;
    let start = Instant::now();
    for (i, (x, &y)) in train.rows().zip(&train.y).enumerate() {
        let (p, info) = reg.learn_one(x, y).map_err(invalid)?;
        if info.added {
            last_added = i;
        }
        preq.push((y, p));
        if i >= quarter {
            parts.push(reg.last_parts());
        }
    }
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    let n = preq.len();
    let m = reg.model();
    let (counts, rules_final, rules_peak, r_max) = (*m.counts(), m.len(), m.peak_rules(), m.params().r_max());
    let (mut frozen, mut online) = (Vec::new(), Vec::new());
    if let Some(te) = test {
        let mut copy = reg.clone();
        for (x, &y) in te.rows().zip(&te.y) {
            frozen.push((y, reg.predict(x).map_err(invalid)?));
            online.push((y, copy.learn_one(x, y).map_err(invalid)?.0));
        }
    }
    let some = |p: &[(f64, f64)], f: fn(&[(f64, f64)]) -> f64| (!p.is_empty()).then(|| f(p));
    let mut warnings = diagnose(
        Shape { k: train.inputs.len(), r_max, rules: rules_final },
        n,
        n.saturating_sub(last_added + 1),
        &preq[(last_added + 1).min(n)..],
        &preq[n - n / 4..],
        &parts,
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
        refits: reg.refits(),
        refit_changes: reg.refit_changes(),
        stack_weight: reg.stack_weight(),
        linear_changes: reg.linear_changes(),
        rule_bases_replaced: reg.replacements().0,
        input_relevance: train.inputs.iter().cloned().zip(reg.model().input_relevance().iter().copied()).collect(),
        samples_per_s: train.y.len() as f64 / secs,
        warnings,
        predictions,
    })
}

/// `hexafly learn`: read the files, learn, score. Input ranges are learned
/// online from the training data (exactly re-mapped, see
/// [`genefis::Scaling::Online`]).
/// `refit`: the opt-in global refit of the consequents, `(period, window)`
/// ([`Setup::global_refit`]).
pub fn run(
    train: &Path,
    test: Option<&Path>,
    target: Option<&str>,
    refit: Option<(usize, usize)>,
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
    let scores = evaluate(&Setup { global_refit: refit, ..Setup::default() }, &tr, te.as_ref())?;
    Ok(LearnReport { train: train.to_path_buf(), test: test.map(Path::to_path_buf), scores })
}

/// Write `dir/predictions.csv`, creating `dir`: `target,frozen,prequential`
/// with a test file, `target,prequential` (the training pass) without.
pub fn write_predictions(dir: &Path, report: &LearnReport) -> Result<PathBuf, LabError> {
    use crate::output::csv_number as number;
    let werr = |path: &Path, e: std::io::Error| LabError::Write { path: path.to_path_buf(), source: e };
    let stage = crate::output::Staged::begin(dir)?;
    let path = stage.dir().join("predictions.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| werr(&path, e.into()))?;
    let with_test = report.test.is_some();
    let header: &[&str] = if with_test { &["target", "frozen", "prequential"] } else { &["target", "prequential"] };
    w.write_record(header).map_err(|e| werr(&path, e.into()))?;
    for &(t, a, b) in &report.scores.predictions {
        let row = if with_test { vec![number(t), number(a), number(b)] } else { vec![number(t), number(a)] };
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
        // Issue 25: duplicate names were accepted (`--target y` took the first).
        let e = load_csv(&tmp("dup.csv", "x,y,y\n1,2,3\n"), Some("y")).unwrap_err().to_string();
        assert!(e.contains("columns 2 and 3 of the header are both named `y`"), "{e}");
        // Issue 25: a quote left open was reported as a field count or a bad number.
        for (name, body, at) in [
            ("quote3.csv", "a,b,y\n1,2,3\n4,\"5,6\n7,8,9\n", "line 3, column 2 (b)"),
            ("quote2.csv", "t,h\n0,0\n1,\"2\n", "line 3, column 2 (h)"),
        ] {
            let e = load_csv(&tmp(name, body), None).unwrap_err().to_string();
            assert!(e.contains(at) && e.contains("quoted field that is not closed"), "{e}");
        }
        // A quoted number on its line is still a number.
        assert_eq!(load_csv(&tmp("q.csv", "a,y\n\"1\",2\n"), None).unwrap().y, vec![2.0]);
    }

    #[test]
    fn target_column_by_name() {
        let d = load_csv(&tmp("named.csv", "y,a,b\n3,1,2\n6,4,5\n"), Some("y")).unwrap();
        assert_eq!(d.inputs, vec!["a", "b"]);
        assert_eq!(d.y, vec![3.0, 6.0]);
        assert_eq!(d.row(1), [4.0, 5.0]);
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
        assert!(diagnose(Shape { k: 4, r_max: 32, rules: 20 }, 4000, 3000, &p[1000..], &p[3000..], &[]).is_empty());
    }

    #[test]
    fn a_stall_with_a_high_error_is_named_but_not_a_full_base_or_a_short_stall() {
        let p = pairs(4000, 0.6);
        let w = diagnose(Shape { k: 4, r_max: 32, rules: 5 }, 4000, 3000, &p[1000..], &p[3900..], &[]);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("stopped growing at 5 rules 3000 samples ago") && w[0].contains("0.600"), "{w:?}");
        assert!(
            diagnose(Shape { k: 4, r_max: 5, rules: 5 }, 4000, 3000, &p[1000..], &p[3900..], &[]).is_empty(),
            "at R_max growth cannot go on"
        );
        assert!(
            diagnose(Shape { k: 4, r_max: 32, rules: 5 }, 4000, 900, &p[3100..], &p[3900..], &[]).is_empty(),
            "900 < max(500, n/4)"
        );
    }

    #[test]
    fn thin_data_and_worse_than_the_mean_are_named() {
        let p = pairs(354, 1.5);
        let w = diagnose(Shape { k: 10, r_max: 32, rules: 32 }, 354, 10, &p[344..], &p[266..], &[]);
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("1.0 per parameter"), "{w:?}");
        assert!(w[1].contains("1.500") && w[1].contains("no better than predicting their mean"), "{w:?}");
    }

    #[test]
    fn a_rule_base_no_better_than_a_linear_fit_is_named() {
        let p = pairs(4000, 0.3);
        // The rule base's own predictions and a linear fit's off by e.
        let parts = |e: f64| -> Vec<(f64, f64)> { p[3000..].iter().map(|&(t, r)| (r, t * (1.0 - e))).collect() };
        let w = diagnose(Shape { k: 4, r_max: 32, rules: 32 }, 4000, 10, &p[3990..], &p[3000..], &parts(0.25));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("own prequential NDEI over the last 1000 samples is 0.300, no better than an online linear least-squares fit's 0.250"), "{w:?}");
        assert!(
            diagnose(Shape { k: 4, r_max: 32, rules: 32 }, 4000, 10, &p[3990..], &p[3000..], &parts(0.35)).is_empty(),
            "better than linear"
        );
    }
}
