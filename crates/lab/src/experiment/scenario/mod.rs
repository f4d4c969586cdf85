//! Scenario files (`hexafly run`): one TOML file with the reference, plant
//! overrides and uncertainty, wind, gusts, payload, rotor faults, sensors,
//! controllers, duration and rates. Read once into a [`ScenarioFile`]
//! (unknown keys and wrong types refused), then consumed by
//! `Scenario::try_from`, which checks every value and types it: an
//! out-of-range value or a missing file is an error that names the key and
//! the allowed range. Nothing reads the raw file after that.

mod checked;
mod env;
mod file;
mod hil;
mod run;
mod table;

pub use checked::{check_name, FaultEvent, Scenario, MAX_LIST, MAX_NAME, MAX_RECORDED_SAMPLES};
pub use env::ScenarioEnv;
pub use file::{
    ConstantSpec, ControllersSpec, EstimatorSpec, FaultSpec, GustAxis, GustSpec, PayloadEvents, PayloadSpec, Rates,
    ReferenceSpec, ScenarioFile, SensorSpec, TurbulenceLevel, Uncertainty, WindSpec,
};
pub use hil::{check_scenario as check_hil_scenario, fly_hil, HilFlight, HilOptions, TwinComparison};
pub use run::{fly_each, fly_scenario, run};
pub use table::{load_table, parse_table, MAX_ALTITUDE, MAX_TABLE_TIME};
