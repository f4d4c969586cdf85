//! The vehicle on its own (`hexafly.Vehicle`).

use hexafly_sim::{StepStatus, Vehicle, VehicleParams};
use nalgebra::Vector3;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;

use crate::value_error;

/// A numpy array of the values.
pub(crate) fn array<'a, 'py>(py: Python<'py>, v: impl Iterator<Item = &'a f64>) -> Bound<'py, PyArray1<f64>> {
    v.copied().collect::<Vec<f64>>().into_pyarray(py)
}

pub(crate) fn check_dt(dt: f64) -> PyResult<()> {
    if dt.is_finite() && dt > 0.0 && dt <= 1.0 {
        Ok(())
    } else {
        Err(value_error(format!("dt should be in (0, 1] s, but is {dt}")))
    }
}

/// The hexacopter with its attitude loop and allocator: one collective in,
/// the state out.
#[pyclass(module = "hexafly._hexafly")]
pub(crate) struct VehicleCore {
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
