//! The controllers on their own (`hexafly.GController`, `Pid`, `Px4`).

use hexafly_control::{Controller, Measurement, Telemetry};
use hexafly_lab::common::{ControllerKind, Settings};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::Path;

use crate::plant::check_dt;
use crate::value_error;

/// JSON settings (a `[controllers.<name>]` table's keys) as a TOML table.
pub(crate) fn settings_table(json: &str) -> PyResult<toml::Table> {
    let v: serde_json::Value = serde_json::from_str(json).map_err(value_error)?;
    match toml::Value::try_from(v).map_err(value_error)? {
        toml::Value::Table(t) => Ok(t),
        _ => Err(value_error("settings should be a dict")),
    }
}

pub(crate) fn telemetry_dict<'py>(py: Python<'py>, t: &Telemetry) -> PyResult<Bound<'py, PyDict>> {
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
/// `pid-tuned`, `px4`, `ardupilot`, `constant`), with settings laid over its defaults.
#[pyclass(module = "hexafly._hexafly")]
pub(crate) struct ControllerCore {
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
    /// fail-safe) and climb rate `h_dot` (NaN: none, differentiated), and
    /// the pack `voltage` (V; NaN: none) for the autopilots' battery
    /// compensation, and the vertical acceleration `acc_z` (m/s², gravity
    /// removed; NaN: none, the autopilots differentiate the climb rate).
    #[pyo3(signature = (h_ref, h_ref_rate, h, h_dot=f64::NAN, dt=0.01, voltage=f64::NAN, acc_z=f64::NAN))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        h_ref: f64,
        h_ref_rate: f64,
        h: f64,
        h_dot: f64,
        dt: f64,
        voltage: f64,
        acc_z: f64,
    ) -> PyResult<f64> {
        check_dt(dt)?;
        if !(h_ref.is_finite() && h_ref_rate.is_finite()) {
            return Err(value_error("h_ref and h_ref_rate should be finite"));
        }
        let t = self.ctl().step(h_ref, h_ref_rate, &Measurement { h, h_dot, voltage, acc_z }, dt);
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
