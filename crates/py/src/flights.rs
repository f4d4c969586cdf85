//! Scenario flights and campaigns as the command line flies them.

use hexafly_lab::experiment::scenario::Scenario;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

use crate::value_error;

/// A dict (as JSON) written as TOML text, so that a scenario given as a
/// dict is read by the same parser and checks as a file.
#[pyfunction]
pub(crate) fn toml_from_json(json: &str) -> PyResult<String> {
    let v: serde_json::Value = serde_json::from_str(json).map_err(value_error)?;
    let t = toml::Value::try_from(v).map_err(|e| value_error(format!("the scenario dict cannot be TOML: {e}")))?;
    if !t.is_table() {
        return Err(value_error("a scenario should be a dict"));
    }
    toml::to_string(&t).map_err(|e| value_error(format!("the scenario dict cannot be TOML: {e}")))
}

/// A scenario file's text, read as the command line reads it: a regular
/// file (a device or a FIFO is refused before it is read) of at most 1 MiB
/// of UTF-8.
#[pyfunction]
pub(crate) fn read_scenario(path: &str) -> PyResult<String> {
    hexafly_lab::common::read_capped(Path::new(path), hexafly_lab::common::MAX_CONFIG_BYTES).map_err(value_error)
}

/// A scenario from TOML text; `path` names it in messages and is the base
/// of its relative file names.
pub(crate) fn scenario_from(text: &str, path: &str) -> PyResult<Scenario> {
    let p = Path::new(path);
    Scenario::parse_str(text, p).map_err(value_error)
}

/// Fly every controller of a scenario; returns `{controller: {column: array}}`
/// with the flight CSV's columns, and `{controller: status}`.
#[pyfunction]
pub(crate) fn fly_scenario<'py>(
    py: Python<'py>,
    text: &str,
    path: &str,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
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
pub(crate) fn campaign_summary(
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
