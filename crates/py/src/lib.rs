//! `hexafly._hexafly`: the compiled core of the Python package. The Python
//! layer (`python/hexafly`) gives it scikit-learn and Gymnasium manners;
//! everything that loops runs here, without the GIL where it can.
//!
//! Errors cross as `ValueError` with the command line's messages. A Rust
//! panic would arrive as pyo3's `PanicException`, never as a crash; inputs
//! are checked before anything can panic.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod controllers;
mod flights;
mod learner;
mod plant;
mod tasks;

use controllers::ControllerCore;
use flights::{campaign_summary, fly_scenario, read_scenario, toml_from_json};
use learner::{genefis_defaults, GenefisCore};
use plant::VehicleCore;
use tasks::{TaskBatch, TaskCore};

pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(hexafly_lab::common::bounded_message(&e.to_string()))
}

#[pymodule]
fn _hexafly(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(genefis_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(fly_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(toml_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(read_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_summary, m)?)?;
    m.add_class::<GenefisCore>()?;
    m.add_class::<VehicleCore>()?;
    m.add_class::<ControllerCore>()?;
    m.add_class::<TaskCore>()?;
    m.add_class::<TaskBatch>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
