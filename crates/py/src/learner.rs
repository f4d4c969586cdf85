//! GENEFIS as a scikit-learn-style regressor (`hexafly.Genefis`).

use genefis::{FwgrlsParams, GenefisParams, Regressor, Scaling};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::value_error;

/// The opt-in global refit's keys and defaults: `refit_every` (0: off) and
/// `refit_window` ([`Regressor::with_global_refit`]).
const REFIT_KEYS: [(&str, u64); 2] = [("refit_every", 0), ("refit_window", 3000)];

/// The refit's `(period, window)` from the user's keys (removed from
/// `user`), `None` while `refit_every` is 0.
fn refit_setup(user: &mut serde_json::Map<String, serde_json::Value>) -> PyResult<Option<(usize, usize)>> {
    let mut v = [0u64; 2];
    for (slot, (key, default)) in v.iter_mut().zip(REFIT_KEYS) {
        *slot = match user.remove(key) {
            None => default,
            Some(x) => {
                let lo = if key == "refit_every" { 0 } else { 1 };
                match x.as_u64().filter(|n| (lo..=10_000_000).contains(n)) {
                    Some(n) => n,
                    None => {
                        return Err(value_error(format!(
                            "{key} should be a whole number in [{lo}, 10000000] (its default is {default}), but is {x}"
                        )))
                    }
                }
            }
        };
    }
    Ok((v[0] > 0).then_some((v[0] as usize, v[1] as usize)))
}

/// The linear stack's key and default ([`Regressor::without_linear_stack`]).
const STACK_KEY: (&str, bool) = ("linear_stack", true);

/// The fresh layout's key and default ([`Regressor::without_relayout`]).
const LAYOUT_KEY: (&str, bool) = ("fresh_layout", true);

/// The keys that switch a mechanism on or off.
const SWITCH_KEYS: [(&str, bool); 2] = [STACK_KEY, LAYOUT_KEY];

/// A switch from the user's key (removed from `user`), its default when
/// absent.
fn switch_setup(user: &mut serde_json::Map<String, serde_json::Value>, (key, default): (&str, bool)) -> PyResult<bool> {
    match user.remove(key) {
        None => Ok(default),
        Some(x) => x.as_bool().ok_or_else(|| {
            value_error(format!("{key} should be true or false (its default is {default}), but is {x}"))
        }),
    }
}

type Setup = (GenefisParams<f64>, FwgrlsParams<f64>, Option<(usize, usize)>, bool, bool);

/// `GenefisParams::new(k)` and `FwgrlsParams::default()` overlaid with the
/// user's `params` (a JSON object of flat keys, each a field of one of them
/// or a key of [`REFIT_KEYS`], [`STACK_KEY`] or [`LAYOUT_KEY`]), the refit
/// they ask for, whether the linear stack is on and whether the fresh
/// layout is.
pub(crate) fn genefis_setup(k: usize, params: &str) -> PyResult<Setup> {
    let mut user: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(params).map_err(|e| value_error(format!("parameters: {e}")))?;
    let refit = refit_setup(&mut user)?;
    let stack = switch_setup(&mut user, STACK_KEY)?;
    let layout = switch_setup(&mut user, LAYOUT_KEY)?;
    let mut rules = serde_json::to_value(GenefisParams::<f64>::new(k)).expect("params serialise");
    let mut fw = serde_json::to_value(FwgrlsParams::<f64>::default()).expect("params serialise");
    for (key, v) in user {
        if key == "inputs" {
            return Err(value_error("inputs is set by the data (n_features_in_), not as a parameter"));
        }
        let (r, f) = (rules.as_object_mut().unwrap(), fw.as_object_mut().unwrap());
        // Each key alone over the defaults, so that a bad value is named.
        fn alone<T: serde::de::DeserializeOwned>(
            base: &serde_json::Map<String, serde_json::Value>,
            key: &str,
            v: &serde_json::Value,
        ) -> PyResult<()> {
            let mut m = base.clone();
            m.insert(key.to_string(), v.clone());
            serde_json::from_value::<T>(serde_json::Value::Object(m)).map(|_| ()).map_err(|e| {
                // serde says "expected usize"; say it as the user wrote it.
                let kind = match base.get(key) {
                    Some(d) if d.is_u64() => Some(("a whole number", d)),
                    Some(d) if d.is_number() => Some(("a number", d)),
                    _ => None,
                };
                match kind {
                    Some((kind, d)) => value_error(format!("{key} should be {kind} (its default is {d}), but is {v}")),
                    None => value_error(format!("{key}: {e}")),
                }
            })
        }
        if r.contains_key(&key) {
            alone::<GenefisParams<f64>>(r, &key, &v)?;
            r.insert(key, v);
        } else if f.contains_key(&key) {
            alone::<FwgrlsParams<f64>>(f, &key, &v)?;
            f.insert(key, v);
        } else {
            let mut known: Vec<&str> =
                r.keys().filter(|k| *k != "inputs").chain(f.keys()).map(|s| s.as_str()).collect();
            known.extend(REFIT_KEYS.iter().map(|(key, _)| *key));
            known.extend(SWITCH_KEYS.iter().map(|(key, _)| *key));
            known.sort();
            return Err(value_error(format!("{key} is not a parameter (parameters: {})", known.join(", "))));
        }
    }
    let rules: GenefisParams<f64> =
        serde_json::from_value(rules).map_err(|e| value_error(format!("parameters: {e}")))?;
    let fw: FwgrlsParams<f64> = serde_json::from_value(fw).map_err(|e| value_error(format!("parameters: {e}")))?;
    Ok((rules, fw, refit, stack, layout))
}

/// The default regression parameters as JSON (flat: the rule base's and
/// the consequent learner's fields, without `inputs`).
#[pyfunction]
pub(crate) fn genefis_defaults() -> String {
    let mut m = serde_json::Map::new();
    for v in [
        serde_json::to_value(GenefisParams::<f64>::new(1)).unwrap(),
        serde_json::to_value(FwgrlsParams::<f64>::default()).unwrap(),
    ] {
        for (k, x) in v.as_object().unwrap() {
            if k != "inputs" {
                m.insert(k.clone(), x.clone());
            }
        }
    }
    for (k, d) in REFIT_KEYS {
        m.insert(k.to_string(), d.into());
    }
    for (k, d) in SWITCH_KEYS {
        m.insert(k.to_string(), d.into());
    }
    serde_json::Value::Object(m).to_string()
}

/// An online GENEFIS regressor with online input ranges and exact
/// re-mapping, as `hexafly learn` builds it.
#[pyclass(module = "hexafly._hexafly")]
pub(crate) struct GenefisCore {
    reg: Regressor<f64>,
    k: usize,
    /// Samples learned, the index of the last one that added a rule, and
    /// the last (target, prequential prediction) pairs, for the warnings.
    seen: usize,
    last_added: usize,
    recent: std::collections::VecDeque<(f64, f64)>,
    /// The rule base's own and the online linear fit's predictions for
    /// `recent`'s samples, for the warning that the rules do no better.
    recent_parts: std::collections::VecDeque<(f64, f64)>,
}

/// The most (target, prediction) pairs the warnings look back on.
const RECENT: usize = 100_000;

impl GenefisCore {
    fn with(reg: Regressor<f64>, k: usize) -> Self {
        Self {
            reg,
            k,
            seen: 0,
            last_added: 0,
            recent: std::collections::VecDeque::new(),
            recent_parts: std::collections::VecDeque::new(),
        }
    }
}

pub(crate) fn rows(x: &PyReadonlyArray2<f64>, k: usize) -> PyResult<Vec<f64>> {
    let shape = x.shape();
    if shape[1] != k {
        return Err(value_error(format!("X has {} features, but the model was fitted with {k}", shape[1])));
    }
    let a = x.as_array();
    let mut out = Vec::with_capacity(shape[0] * k);
    for r in a.rows() {
        out.extend(r.iter().copied());
    }
    if let Some(i) = out.iter().position(|v| !v.is_finite()) {
        return Err(value_error(format!("X holds a non-finite value at row {}, column {}", i / k, i % k)));
    }
    Ok(out)
}

#[pymethods]
impl GenefisCore {
    #[new]
    fn new(n_features: usize, params: &str) -> PyResult<Self> {
        let (p, fw, refit, stack, layout) = genefis_setup(n_features, params)?;
        let mut reg = Regressor::new(p, fw, Scaling::Online).map_err(value_error)?;
        if !stack {
            reg = reg.without_linear_stack();
        }
        if !layout {
            reg = reg.without_relayout();
        }
        if let Some((every, window)) = refit {
            reg = reg.with_global_refit(every, window).map_err(value_error)?;
        }
        Ok(Self::with(reg, n_features))
    }

    /// Learn every row of `x` with its target in `y`, in order (predict,
    /// then learn, each sample); returns the predictions made before each
    /// update. The whole batch runs without the GIL.
    fn partial_fit<'py>(
        &mut self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
        y: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let xs = rows(&x, self.k)?;
        let ys: Vec<f64> = y.as_array().iter().copied().collect();
        if ys.len() * self.k != xs.len() {
            return Err(value_error(format!("X has {} rows but y has {}", xs.len() / self.k.max(1), ys.len())));
        }
        if let Some(i) = ys.iter().position(|v| !v.is_finite()) {
            return Err(value_error(format!("y holds a non-finite value at row {i}")));
        }
        let k = self.k;
        let (reg, seen, last_added, recent) = (&mut self.reg, &mut self.seen, &mut self.last_added, &mut self.recent);
        let recent_parts = &mut self.recent_parts;
        let out = py.allow_threads(move || -> Result<Vec<f64>, genefis::GenefisError> {
            let mut p = Vec::with_capacity(ys.len());
            for (row, &t) in xs.chunks_exact(k).zip(&ys) {
                let (y, info) = reg.learn_one(row, t)?;
                if info.added {
                    *last_added = *seen;
                }
                *seen += 1;
                if recent.len() == RECENT {
                    recent.pop_front();
                    recent_parts.pop_front();
                }
                recent.push_back((t, y));
                recent_parts.push_back(reg.last_parts());
                p.push(y);
            }
            Ok(p)
        });
        Ok(out.map_err(value_error)?.into_pyarray(py))
    }

    /// What the learner says about the fit so far (`hexafly learn`'s
    /// warnings; docs/learner.md): a stalled rule base with a high error,
    /// too few samples per consequent parameter, no better than the mean or
    /// than an online linear fit.
    fn warnings(&mut self) -> Vec<String> {
        let n = self.seen;
        let since = n.saturating_sub(self.last_added + 1);
        let recent: &[(f64, f64)] = self.recent.make_contiguous();
        let tail = |m: usize| &recent[recent.len() - m.min(recent.len())..];
        let parts: &[(f64, f64)] = self.recent_parts.make_contiguous();
        let parts_tail = &parts[parts.len() - (n / 4).min(parts.len())..];
        let shape = hexafly_lab::learn::Shape {
            k: self.k,
            r_max: self.reg.model().params().r_max(),
            rules: self.reg.model().len(),
        };
        hexafly_lab::learn::diagnose(shape, n, since, tail(since), tail(n / 4), parts_tail)
    }

    /// Predict every row of `x` with the model frozen.
    fn predict<'py>(&mut self, py: Python<'py>, x: PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let xs = rows(&x, self.k)?;
        let k = self.k;
        let reg = &mut self.reg;
        let out = py.allow_threads(move || -> Result<Vec<f64>, genefis::GenefisError> {
            xs.chunks_exact(k).map(|row| reg.predict(row)).collect()
        });
        Ok(out.map_err(value_error)?.into_pyarray(py))
    }

    /// Samples learned so far.
    #[getter]
    fn n_samples_seen(&self) -> usize {
        self.seen
    }

    /// Rules now.
    #[getter]
    fn n_rules(&self) -> usize {
        self.reg.model().len()
    }

    /// Most rules at any time.
    #[getter]
    fn peak_rules(&self) -> usize {
        self.reg.model().peak_rules()
    }

    /// The rule base's weight in the output, against the online linear
    /// fit's ([`Regressor::stack_weight`]).
    #[getter]
    fn stack_weight(&self) -> f64 {
        self.reg.stack_weight()
    }

    /// Each input's relevance in [0.02, 1], from the target's curvature
    /// along it (`genefis::Genefis::input_relevance`).
    #[getter]
    fn input_relevance(&self) -> Vec<f64> {
        self.reg.model().input_relevance().to_vec()
    }

    /// Structural events: additions, prunings, replacements, merges, drifts
    /// (the current rule base's), refits, changes declared, rule bases
    /// replaced by a fresh one.
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.reg.model().counts();
        let d = PyDict::new(py);
        d.set_item("additions", c.additions)?;
        d.set_item("prunings", c.prunings)?;
        d.set_item("replacements", c.replacements)?;
        d.set_item("merges", c.merges)?;
        d.set_item("drifts", c.drifts)?;
        d.set_item("refits", self.reg.refits())?;
        d.set_item("refit_changes", self.reg.refit_changes())?;
        d.set_item("linear_changes", self.reg.linear_changes())?;
        d.set_item("rule_bases_replaced", self.reg.replacements().0)?;
        Ok(d)
    }

    /// The whole model as bytes (postcard), for pickling.
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = postcard::to_allocvec(&(self.k, &self.reg)).map_err(value_error)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// A model from [`snapshot`](Self::snapshot) bytes.
    #[staticmethod]
    fn restore(bytes: &[u8]) -> PyResult<Self> {
        let (k, reg): (usize, Regressor<f64>) =
            postcard::from_bytes(bytes).map_err(|e| value_error(format!("not a GENEFIS snapshot: {e}")))?;
        // Decoding checks types, not shapes: a damaged snapshot must not
        // reach an index out of range (a PanicException) later.
        reg.check_shape().map_err(|e| value_error(format!("not a GENEFIS snapshot: {e}")))?;
        if k != reg.model().params().inputs() {
            return Err(value_error("not a GENEFIS snapshot: its input count does not fit its model"));
        }
        Ok(Self::with(reg, k))
    }
}
