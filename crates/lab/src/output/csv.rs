//! Flight CSVs: the columns, one sample's values, the writer, and the
//! flight settings as TOML for the page.

use crate::common::LabError;
use crate::flight::{Flight, FlightConfig, Sample};
use std::path::Path;

pub(super) fn werr(path: &Path) -> impl Fn(std::io::Error) -> LabError + '_ {
    move |e| LabError::Write { path: path.to_path_buf(), source: e }
}

/// The columns of a flight CSV, in order. Headers carry their unit as a
/// suffix: `_s` seconds, `_m` metres, `_mps` metres per second, `_w` watts;
/// no suffix is dimensionless (the collective `u` and its parts are
/// fractions of full throttle, σ and α are in collective units).
pub const FLIGHT_COLUMNS: [&str; 16] = [
    "t_s",
    "h_ref_m",
    "h_m",
    "h_dot_mps",
    "h_meas_m",
    "u",
    "power_w",
    "rules",
    "sigma",
    "alpha1",
    "alpha2",
    "alpha3",
    "u_ff",
    "u_arc",
    "u_robust",
    "u_fuzzy",
];

/// One sample as the values of [`FLIGHT_COLUMNS`].
pub fn sample_values(s: &Sample) -> [f64; 16] {
    [
        s.t,
        s.h_ref,
        s.h,
        s.h_dot,
        s.h_meas,
        s.u,
        s.power,
        s.rules as f64,
        s.sigma,
        s.alpha[0],
        s.alpha[1],
        s.alpha[2],
        s.u_ff,
        s.u_arc,
        s.u_robust,
        s.u_fuzzy,
    ]
}

/// `v` as a CSV cell: the shortest text that reads back as `v`, in plain
/// decimals (`0.0123`, `5`) unless that takes more than 24 characters
/// (`1e-300` was written as a 302-character decimal), then in exponent
/// form (`1e-300`, `3.2e-17`).
pub fn number(v: f64) -> String {
    let plain = v.to_string();
    if plain.len() > 24 {
        format!("{v:e}")
    } else {
        plain
    }
}

/// The columns a flight with a pack adds after [`FLIGHT_COLUMNS`].
pub const BATTERY_COLUMNS: [&str; 4] = ["voltage_v", "current_a", "soc", "energy_wh"];

/// Write one flight as CSV with the [`FLIGHT_COLUMNS`] (and the
/// [`BATTERY_COLUMNS`] when the plant has a pack).
pub fn write_flight_csv(path: &Path, f: &Flight) -> Result<(), LabError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| werr(path)(e.into()))?;
    let extra: &[&str] = if f.battery { &BATTERY_COLUMNS } else { &[] };
    w.write_record(FLIGHT_COLUMNS.iter().chain(extra)).map_err(|e| werr(path)(e.into()))?;
    for s in &f.samples {
        let battery = [s.voltage, s.current, s.soc, s.energy_wh];
        let values = sample_values(s).into_iter().chain(battery.into_iter().take(extra.len()));
        w.write_record(values.map(number)).map_err(|e| werr(path)(e.into()))?;
    }
    w.flush().map_err(werr(path))
}

/// The flight settings as TOML, for the page's parameter listing.
pub fn config_toml(cfg: &FlightConfig) -> String {
    format!(
        "duration = {}        # s\nplant_dt = {}        # s, RK4\ncontrol_dt = {}      # s, zero-order hold\nstart_altitude = {}  # m above the ground\n",
        cfg.duration, cfg.plant_dt, cfg.control_dt, cfg.start_altitude
    )
}

#[cfg(test)]
mod tests {
    use super::number;
    use proptest::prelude::*;

    #[test]
    fn cells_are_short_and_plain_where_plain_is_short() {
        assert_eq!(number(1e-300), "1e-300");
        assert_eq!(number(-3.2e-25), "-3.2e-25");
        assert_eq!(number(-3.2e-17), "-0.000000000000000032");
        assert_eq!(number(1e300), "1e300");
        assert_eq!(number(0.0123), "0.0123");
        assert_eq!(number(5.0), "5");
        assert_eq!(number(0.1 + 0.2), "0.30000000000000004");
    }

    proptest! {
        /// Every finite value reads back exactly, in at most 24 characters.
        #[test]
        fn every_cell_reads_back_exactly(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            let s = number(v);
            prop_assert!(s.len() <= 24, "{s}");
            prop_assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits());
        }
    }
}
