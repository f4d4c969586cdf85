//! `hexafly._hexafly`: the compiled core of the Python package. The Python
//! layer (`python/hexafly`) gives it scikit-learn and Gymnasium manners;
//! everything that loops runs here, without the GIL where it can.
//!
//! Errors cross as `ValueError` with the command line's messages. A Rust
//! panic would arrive as pyo3's `PanicException`, never as a crash; inputs
//! are checked before anything can panic.

use genefis::{FwgrlsParams, GenefisParams, Regressor, Scaling};
use hexafly_control::{Controller, Measurement, Telemetry};
use hexafly_lab::common::{ControllerKind, Settings};
use hexafly_lab::experiment::scenario::{Scenario, ScenarioEnv};
use hexafly_lab::flight::{Sensed, Stepper, TrackingReward};
use hexafly_sim::{StepStatus, Vehicle, VehicleParams};
use nalgebra::Vector3;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::{Path, PathBuf};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

// ---------------------------------------------------------------- GENEFIS

/// `GenefisParams::new(k)` and `FwgrlsParams::default()` overlaid with the
/// user's `params` (a JSON object of flat keys, each a field of one of them).
fn genefis_setup(k: usize, params: &str) -> PyResult<(GenefisParams<f64>, FwgrlsParams<f64>)> {
    let user: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(params).map_err(|e| value_error(format!("parameters: {e}")))?;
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
            serde_json::from_value::<T>(serde_json::Value::Object(m))
                .map(|_| ())
                .map_err(|e| value_error(format!("{key}: {e}")))
        }
        if r.contains_key(&key) {
            alone::<GenefisParams<f64>>(r, &key, &v)?;
            r.insert(key, v);
        } else if f.contains_key(&key) {
            alone::<FwgrlsParams<f64>>(f, &key, &v)?;
            f.insert(key, v);
        } else {
            let mut known: Vec<&String> = r.keys().filter(|k| *k != "inputs").chain(f.keys()).collect();
            known.sort();
            let known: Vec<&str> = known.iter().map(|s| s.as_str()).collect();
            return Err(value_error(format!("{key} is not a parameter (parameters: {})", known.join(", "))));
        }
    }
    let rules: GenefisParams<f64> =
        serde_json::from_value(rules).map_err(|e| value_error(format!("parameters: {e}")))?;
    let fw: FwgrlsParams<f64> = serde_json::from_value(fw).map_err(|e| value_error(format!("parameters: {e}")))?;
    Ok((rules, fw))
}

/// The default regression parameters as JSON (flat: the rule base's and
/// the consequent learner's fields, without `inputs`).
#[pyfunction]
fn genefis_defaults() -> String {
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
    serde_json::Value::Object(m).to_string()
}

/// An online GENEFIS regressor with online input ranges and exact
/// re-mapping, as `hexafly learn` builds it.
#[pyclass(module = "hexafly._hexafly")]
struct GenefisCore {
    reg: Regressor<f64>,
    k: usize,
}

fn rows(x: &PyReadonlyArray2<f64>, k: usize) -> PyResult<Vec<f64>> {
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
        let (p, fw) = genefis_setup(n_features, params)?;
        let reg = Regressor::new(p, fw, Scaling::Online).map_err(value_error)?;
        Ok(Self { reg, k: n_features })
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
        let reg = &mut self.reg;
        let out = py.allow_threads(move || -> Result<Vec<f64>, genefis::GenefisError> {
            let mut p = Vec::with_capacity(ys.len());
            for (row, &t) in xs.chunks_exact(k).zip(&ys) {
                p.push(reg.learn_one(row, t)?.0);
            }
            Ok(p)
        });
        Ok(out.map_err(value_error)?.into_pyarray(py))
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

    /// Structural events: additions, prunings, replacements, merges, drifts.
    fn counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.reg.model().counts();
        let d = PyDict::new(py);
        d.set_item("additions", c.additions)?;
        d.set_item("prunings", c.prunings)?;
        d.set_item("replacements", c.replacements)?;
        d.set_item("merges", c.merges)?;
        d.set_item("drifts", c.drifts)?;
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
        Ok(Self { reg, k })
    }
}

// ---------------------------------------------------------------- flights

/// A dict (as JSON) written as TOML text, so that a scenario given as a
/// dict is read by the same parser and checks as a file.
#[pyfunction]
fn toml_from_json(json: &str) -> PyResult<String> {
    let v: serde_json::Value = serde_json::from_str(json).map_err(value_error)?;
    let t = toml::Value::try_from(v).map_err(|e| value_error(format!("the scenario dict cannot be TOML: {e}")))?;
    if !t.is_table() {
        return Err(value_error("a scenario should be a dict"));
    }
    toml::to_string(&t).map_err(|e| value_error(format!("the scenario dict cannot be TOML: {e}")))
}

/// A scenario from TOML text; `path` names it in messages and is the base
/// of its relative file names.
fn scenario_from(text: &str, path: &str) -> PyResult<Scenario> {
    let p = Path::new(path);
    Scenario::parse_str(text, p).map_err(value_error)
}

/// Fly every controller of a scenario; returns `{controller: {column: array}}`
/// with the flight CSV's columns, and `{controller: status}`.
#[pyfunction]
fn fly_scenario<'py>(py: Python<'py>, text: &str, path: &str) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let scn = scenario_from(text, path)?;
    let flights = py.allow_threads(|| hexafly_lab::experiment::scenario::fly_scenario(&scn)).map_err(value_error)?;
    let out = PyDict::new(py);
    let status = PyDict::new(py);
    for (row, f) in flights {
        let cols = PyDict::new(py);
        let vals: Vec<[f64; 16]> = f.samples.iter().map(hexafly_lab::output::sample_values).collect();
        for (j, name) in hexafly_lab::output::FLIGHT_COLUMNS.iter().enumerate() {
            let v: Vec<f64> = vals.iter().map(|r| r[j]).collect();
            cols.set_item(*name, v.into_pyarray(py))?;
        }
        if f.battery {
            // The pack's columns, as the flight CSV carries them.
            let pack: [fn(&hexafly_lab::flight::Sample) -> f64; 4] =
                [|s| s.voltage, |s| s.current, |s| s.soc, |s| s.energy_wh];
            for (name, get) in hexafly_lab::output::BATTERY_COLUMNS.iter().zip(pack) {
                let v: Vec<f64> = f.samples.iter().map(get).collect();
                cols.set_item(*name, v.into_pyarray(py))?;
            }
        }
        out.set_item(&row.controller, cols)?;
        status.set_item(&row.controller, row.status.as_str())?;
    }
    Ok((out, status))
}

/// A campaign (a campaign file, or `scenario` flown `runs` times); returns
/// the summary as JSON, the same as `summary.json`.
#[pyfunction]
#[pyo3(signature = (file=None, scenario=None, runs=None, seed=None, jobs=None))]
fn campaign_summary(
    py: Python<'_>,
    file: Option<PathBuf>,
    scenario: Option<PathBuf>,
    runs: Option<usize>,
    seed: Option<u64>,
    jobs: Option<usize>,
) -> PyResult<String> {
    use hexafly_lab::campaign::{summarise, Campaign, Options};
    let c = match (file, scenario) {
        (Some(f), None) => Campaign::load(&f),
        (None, Some(s)) => Campaign::from_scenario(&s, runs.unwrap_or(100), seed.unwrap_or(0)),
        _ => return Err(value_error("give either a campaign file or scenario=FILE")),
    }
    .map_err(value_error)?;
    if let Some(j) = jobs {
        if !(1..=256).contains(&j) {
            return Err(value_error(format!("jobs should be in [1, 256], but is {j}")));
        }
    }
    if let Some(r) = runs {
        if !(1..=10_000_000).contains(&r) {
            return Err(value_error(format!("runs should be in [1, 10000000], but is {r}")));
        }
    }
    let opts = Options { runs, seed, jobs, shard: None, progress: false };
    let records = py.allow_threads(|| c.fly(&opts)).map_err(value_error)?;
    Ok(serde_json::to_string(&summarise(&records)).expect("summary serialises"))
}

// ---------------------------------------------------------------- the plant

/// A numpy array of the values.
fn array<'a, 'py>(py: Python<'py>, v: impl Iterator<Item = &'a f64>) -> Bound<'py, PyArray1<f64>> {
    v.copied().collect::<Vec<f64>>().into_pyarray(py)
}

fn check_dt(dt: f64) -> PyResult<()> {
    if dt.is_finite() && dt > 0.0 && dt <= 1.0 {
        Ok(())
    } else {
        Err(value_error(format!("dt should be in (0, 1] s, but is {dt}")))
    }
}

/// The hexacopter with its attitude loop and allocator: one collective in,
/// the state out.
#[pyclass(module = "hexafly._hexafly")]
struct VehicleCore {
    params: VehicleParams,
    start: f64,
    plant_dt: f64,
    v: Vehicle,
    t: f64,
    crashed: bool,
}

#[pymethods]
impl VehicleCore {
    #[new]
    #[pyo3(signature = (start_altitude=10.0, plant_dt=1e-3))]
    fn new(start_altitude: f64, plant_dt: f64) -> PyResult<Self> {
        if !(start_altitude.is_finite() && (0.0..=10_000.0).contains(&start_altitude)) {
            return Err(value_error(format!("start_altitude should be in [0, 10000] m, but is {start_altitude}")));
        }
        if !(plant_dt.is_finite() && (1e-5..=0.01).contains(&plant_dt)) {
            return Err(value_error(format!("plant_dt should be in [1e-05, 0.01] s, but is {plant_dt}")));
        }
        let params = VehicleParams::default();
        let v = Vehicle::new(params.clone(), start_altitude).map_err(value_error)?;
        Ok(Self { params, start: start_altitude, plant_dt, v, t: 0.0, crashed: false })
    }

    /// Back to trimmed hover at the start altitude.
    fn reset(&mut self) -> PyResult<()> {
        self.v = Vehicle::new(self.params.clone(), self.start).map_err(value_error)?;
        self.t = 0.0;
        self.crashed = false;
        Ok(())
    }

    /// Hold collective `u` (clipped to [0, 1]) for `dt` seconds of plant
    /// steps in earth-axes wind `wind` (m/s); returns whether it still flies.
    #[pyo3(signature = (u, wind=(0.0, 0.0, 0.0), dt=0.01))]
    fn step(&mut self, u: f64, wind: (f64, f64, f64), dt: f64) -> PyResult<bool> {
        check_dt(dt)?;
        if !u.is_finite() {
            return Err(value_error(format!("u should be a finite collective in [0, 1], but is {u}")));
        }
        let w = Vector3::new(wind.0, wind.1, wind.2);
        if !w.iter().all(|x| x.is_finite() && x.abs() <= 100.0) {
            return Err(value_error("wind should be three finite components within ±100 m/s"));
        }
        if self.crashed {
            return Ok(false);
        }
        let n = (dt / self.plant_dt).round().max(1.0) as usize;
        for _ in 0..n {
            match self.v.step(u, w, self.plant_dt) {
                Ok(StepStatus::Flying) => {}
                Ok(StepStatus::Crashed) => {
                    self.crashed = true;
                    break;
                }
                Err(e) => {
                    self.crashed = true;
                    return Err(value_error(e));
                }
            }
            self.t += self.plant_dt;
        }
        Ok(!self.crashed)
    }

    /// Simulated time since the reset, s.
    #[getter]
    fn t(&self) -> f64 {
        self.t
    }
    /// Altitude above the ground, m.
    #[getter]
    fn altitude(&self) -> f64 {
        self.v.plant().state().altitude()
    }
    /// Climb rate, m/s.
    #[getter]
    fn climb_rate(&self) -> f64 {
        self.v.plant().state().climb_rate()
    }
    /// Whether it touched the ground.
    #[getter]
    fn crashed(&self) -> bool {
        self.crashed
    }
    /// The hover collective of this vehicle at its start.
    #[getter]
    fn hover_collective(&self) -> f64 {
        self.v.nominal_hover_collective()
    }
    /// Earth position north-east-down, m.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.v.plant().state().pos.iter())
    }
    /// Body velocity, m/s.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.v.plant().state().vel.iter())
    }
    /// Body rates p, q, r, rad/s.
    #[getter]
    fn rates<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.v.plant().state().rates.iter())
    }
    /// Attitude quaternion, scalar first.
    #[getter]
    fn quaternion<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.v.plant().state().quat.iter())
    }
    /// The six rotor speeds, rad/s.
    #[getter]
    fn rotor_speeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.v.plant().state().omega.iter())
    }
}

// ---------------------------------------------------------------- controllers

/// JSON settings (a `[controllers.<name>]` table's keys) as a TOML table.
fn settings_table(json: &str) -> PyResult<toml::Table> {
    let v: serde_json::Value = serde_json::from_str(json).map_err(value_error)?;
    match toml::Value::try_from(v).map_err(value_error)? {
        toml::Value::Table(t) => Ok(t),
        _ => Err(value_error("settings should be a dict")),
    }
}

fn telemetry_dict<'py>(py: Python<'py>, t: &Telemetry) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("u", t.u)?;
    d.set_item("e", t.e)?;
    d.set_item("e_dot", t.e_dot)?;
    d.set_item("sigma", t.sigma)?;
    d.set_item("u_ff", t.u_ff)?;
    d.set_item("u_arc", t.u_feedback)?;
    d.set_item("u_robust", t.u_robust)?;
    d.set_item("u_fuzzy", t.u_fuzzy)?;
    d.set_item("rules", t.rules)?;
    d.set_item("alpha", t.alpha.to_vec())?;
    d.set_item("held", t.held)?;
    d.set_item("failsafe", t.failsafe)?;
    Ok(d)
}

/// Any of the table's controllers by name (`g-controller`, `pid-paper`,
/// `pid-tuned`, `px4`, `constant`), with settings laid over its defaults.
#[pyclass(module = "hexafly._hexafly")]
struct ControllerCore {
    // A Mutex makes the class Sync, as pyo3 asks; the GIL already orders calls.
    c: std::sync::Mutex<Box<dyn Controller + Send>>,
    last: Telemetry,
}

#[pymethods]
impl ControllerCore {
    #[new]
    #[pyo3(signature = (name, settings="{}", u_ff=None))]
    fn new(name: &str, settings: &str, u_ff: Option<f64>) -> PyResult<Self> {
        let kind: ControllerKind =
            name.parse().map_err(|allowed| value_error(format!("controller name {allowed}, but is `{name}`")))?;
        let table = settings_table(settings)?;
        let s = Settings::parse(Path::new("settings"), kind, &table).map_err(value_error)?;
        let u_ff = match u_ff {
            Some(u) if u.is_finite() && (0.0..=1.0).contains(&u) => u,
            Some(u) => return Err(value_error(format!("u_ff should be in [0, 1], but is {u}"))),
            None => hexafly_lab::flight::nominal_hover().map_err(value_error)?,
        };
        Ok(Self { c: std::sync::Mutex::new(s.build(kind, u_ff).map_err(value_error)?), last: Telemetry::default() })
    }

    /// One controller sample: the collective for reference `h_ref` (m) and
    /// its rate, measured altitude `h` (NaN: a missing sample, held then
    /// fail-safe) and climb rate `h_dot` (NaN: none, differentiated).
    #[pyo3(signature = (h_ref, h_ref_rate, h, h_dot=f64::NAN, dt=0.01))]
    fn step(&mut self, h_ref: f64, h_ref_rate: f64, h: f64, h_dot: f64, dt: f64) -> PyResult<f64> {
        check_dt(dt)?;
        if !(h_ref.is_finite() && h_ref_rate.is_finite()) {
            return Err(value_error("h_ref and h_ref_rate should be finite"));
        }
        let t = self.ctl().step(h_ref, h_ref_rate, &Measurement { h, h_dot }, dt);
        self.last = t;
        Ok(self.last.u)
    }

    /// Forget everything learned; back to the initial state.
    fn reset(&mut self) {
        self.ctl().reset();
        self.last = Telemetry::default();
    }

    /// What the last step did.
    fn telemetry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        telemetry_dict(py, &self.last)
    }

    /// The controller's name.
    #[getter]
    fn name(&self) -> String {
        self.ctl().name().to_string()
    }
}

impl ControllerCore {
    fn ctl(&self) -> std::sync::MutexGuard<'_, Box<dyn Controller + Send>> {
        self.c.lock().unwrap_or_else(|p| p.into_inner())
    }
}

// ---------------------------------------------------------------- environments

/// The altitude task of a scenario, for reinforcement learning: the agent
/// commands the collective; reference, disturbances, faults and sensors come
/// from the scenario. The flight loop is the lab's [`Stepper`], scored by
/// its [`TrackingReward`] (`−(e² + 0.1 Δu²)` per sample, −100 on a crash).
struct Task {
    st: Stepper<ScenarioEnv, TrackingReward>,
    sensed: Sensed,
}

impl Task {
    fn new(scn: &Scenario, seed: Option<u64>) -> PyResult<Self> {
        let mut scn = scn.clone();
        if let Some(s) = seed {
            scn.wind_seed = s;
            scn.sensors.seed = s.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1);
        }
        let env = scn.environment();
        let mut st = Stepper::new(&scn.flown, &scn.config, scn.reference, env, TrackingReward::default())
            .map_err(value_error)?;
        let sensed = st.sense();
        Ok(Self { st, sensed })
    }

    fn time(&self) -> f64 {
        self.st.time()
    }

    /// `[e, ė, h, ḣ, h_d, ḣ_d]` from the measurement (NaN where missing).
    fn observe(&self, out: &mut [f64]) {
        let x = &self.sensed;
        let (r, rd) = (x.h_ref, x.h_ref_rate);
        let (h, hd) = (x.measurement.h, x.measurement.h_dot);
        out.copy_from_slice(&[r - h, rd - hd, h, hd, r, rd]);
    }

    /// One control sample with collective `u` (clamped to [0, 1]; a
    /// non-finite one holds the last): (reward, terminated, truncated).
    fn step(&mut self, u: f64) -> (f64, bool, bool) {
        let u = if u.is_finite() { u.clamp(0.0, 1.0) } else { f64::NAN };
        let out = match self.st.step(u) {
            Ok(s) => (s.reward, s.terminated(), s.truncated),
            // A refused input ends the episode as a crash would.
            Err(_) => (TrackingReward::default().crash_penalty, true, false),
        };
        self.sensed = self.st.sense();
        out
    }
}

/// One altitude task (the core of `hexafly.gym.AltitudeEnv`).
#[pyclass(module = "hexafly._hexafly")]
struct TaskCore {
    base: Scenario,
    task: Task,
    obs: [f64; 6],
}

#[pymethods]
impl TaskCore {
    #[new]
    fn new(text: &str, path: &str) -> PyResult<Self> {
        let base = scenario_from(text, path)?;
        let task = Task::new(&base, None)?;
        let mut t = Self { base, task, obs: [0.0; 6] };
        t.task.observe(&mut t.obs);
        Ok(t)
    }

    /// Start again; `seed` reseeds turbulence and sensor noise.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.task = Task::new(&self.base, seed)?;
        self.task.observe(&mut self.obs);
        Ok(self.obs.to_vec().into_pyarray(py))
    }

    /// One control sample: (observation, reward, terminated, truncated).
    fn step<'py>(&mut self, py: Python<'py>, u: f64) -> (Bound<'py, PyArray1<f64>>, f64, bool, bool) {
        let (r, term, trunc) = self.task.step(u);
        self.task.observe(&mut self.obs);
        (self.obs.to_vec().into_pyarray(py), r, term, trunc)
    }

    /// The time of the next sample, s.
    #[getter]
    fn t(&self) -> f64 {
        self.task.time()
    }
    /// Control samples in an episode.
    #[getter]
    fn horizon(&self) -> usize {
        self.task.st.horizon()
    }
    /// The control period, s.
    #[getter]
    fn control_dt(&self) -> f64 {
        self.base.config.control_dt
    }
    /// The hover collective of the designed vehicle (what the baselines are told).
    #[getter]
    fn hover_collective(&self) -> f64 {
        self.base.feed_forward()
    }
}

/// Many altitude tasks stepped in one call (the core of
/// `hexafly.gym.AltitudeVectorEnv`), with automatic reset of finished ones.
#[pyclass(module = "hexafly._hexafly")]
struct TaskBatch {
    base: Scenario,
    tasks: Vec<Task>,
    episodes: Vec<u64>,
    seed: u64,
}

#[pymethods]
impl TaskBatch {
    #[new]
    fn new(text: &str, path: &str, n: usize) -> PyResult<Self> {
        if !(1..=100_000).contains(&n) {
            return Err(value_error(format!("num_envs should be in [1, 100000], but is {n}")));
        }
        let base = scenario_from(text, path)?;
        let tasks = (0..n).map(|i| Task::new(&base, Some(i as u64))).collect::<PyResult<Vec<_>>>()?;
        Ok(Self { base, tasks, episodes: vec![0; n], seed: 0 })
    }

    /// Reset every task; task i's noise comes from `seed` and i.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.seed = seed.unwrap_or(self.seed);
        let n = self.tasks.len();
        for i in 0..n {
            self.tasks[i] =
                Task::new(&self.base, Some(self.seed.wrapping_mul(1_000_003).wrapping_add(i as u64)))?;
            self.episodes[i] = 0;
        }
        let mut obs = vec![0.0; 6 * n];
        for (t, o) in self.tasks.iter().zip(obs.chunks_exact_mut(6)) {
            t.observe(o);
        }
        Ok(obs.into_pyarray(py))
    }

    /// Step every task with its collective in `u` (length num_envs):
    /// observations (num_envs × 6, flat), rewards, terminated, truncated
    /// (bool arrays), and the final observations (num_envs × 6, flat; NaN
    /// rows for tasks that go on), or None when no episode ended. A
    /// finished task is reset (new noise) in the same call and its row of
    /// observations is its new episode's first.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Option<Bound<'py, PyArray1<f64>>>,
    )> {
        let n = self.tasks.len();
        let u: Vec<f64> = u.as_array().iter().copied().collect();
        if u.len() != n {
            return Err(value_error(format!("actions should have length {n}, but have {}", u.len())));
        }
        let base = &self.base;
        let seed = self.seed;
        let tasks = &mut self.tasks;
        let episodes = &mut self.episodes;
        let (obs, rew, term, trunc, fin) = py.allow_threads(move || {
            use rayon::prelude::*;
            let mut obs = vec![0.0; 6 * n];
            let mut fin = vec![f64::NAN; 6 * n];
            let mut out = vec![(0.0, false, false); n];
            // Tasks are independent: stepped in parallel, the same numbers
            // whatever the thread count.
            tasks
                .par_iter_mut()
                .zip(episodes.par_iter_mut())
                .zip(obs.par_chunks_mut(6).zip(fin.par_chunks_mut(6)))
                .zip(out.par_iter_mut().zip(u.par_iter()))
                .enumerate()
                .for_each(|(i, (((task, ep), (o, f)), (res, &ui)))| {
                    let (r, a, b) = task.step(ui);
                    *res = (r, a, b);
                    if a || b {
                        task.observe(f);
                        *ep += 1;
                        let s = seed.wrapping_mul(1_000_003).wrapping_add(i as u64).wrapping_add(*ep << 32);
                        if let Ok(t) = Task::new(base, Some(s)) {
                            *task = t;
                        }
                    }
                    task.observe(o);
                });
            let rew = out.iter().map(|x| x.0).collect::<Vec<f64>>();
            let term = out.iter().map(|x| x.1).collect::<Vec<bool>>();
            let trunc = out.iter().map(|x| x.2).collect::<Vec<bool>>();
            (obs, rew, term, trunc, fin)
        });
        // The final observations only when an episode ended.
        let fin = (term.iter().zip(&trunc).any(|(a, b)| *a || *b)).then(|| fin.into_pyarray(py));
        Ok((obs.into_pyarray(py), rew.into_pyarray(py), term.into_pyarray(py), trunc.into_pyarray(py), fin))
    }

    /// Number of tasks.
    #[getter]
    fn num_envs(&self) -> usize {
        self.tasks.len()
    }
}

#[pymodule]
fn _hexafly(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(genefis_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(fly_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(toml_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_summary, m)?)?;
    m.add_class::<GenefisCore>()?;
    m.add_class::<VehicleCore>()?;
    m.add_class::<ControllerCore>()?;
    m.add_class::<TaskCore>()?;
    m.add_class::<TaskBatch>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
