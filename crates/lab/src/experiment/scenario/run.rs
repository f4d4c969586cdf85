//! Flying a scenario's controllers and writing `hexafly run`'s files.

use super::checked::Scenario;
use super::hil::{self, HilFlight, HilOptions};
use crate::common::{ControllerKind, LabError};
use crate::flight::{fly, mission_row, row, Flight, Row};
use crate::output::{config_toml, write_figures, write_flight_csv, write_tables, Provenance, Staged, Table, Traces};
use std::path::Path;

/// Fly every controller of a scenario (each with a fresh environment, so
/// all see the same wind and sensor noise) and return the rows and flights.
pub fn fly_scenario(scn: &Scenario) -> Result<Vec<(Row, Flight)>, LabError> {
    let mut out = Vec::new();
    fly_each(scn, &mut |_, row, f| {
        out.push((row, f));
        Ok(())
    })?;
    Ok(out)
}

/// Fly every controller of a scenario in turn and hand each flight to
/// `visit` (name, metrics row, flight), so that a caller can write it and
/// let it go before the next one flies.
pub fn fly_each(
    scn: &Scenario,
    visit: &mut dyn FnMut(ControllerKind, Row, Flight) -> Result<(), LabError>,
) -> Result<(), LabError> {
    let u_ff = scn.feed_forward();
    for &(kind, ref settings) in &scn.controllers {
        let mut c = settings.build(kind, u_ff)?;
        let mut env = scn.environment();
        let f = fly(&scn.flown, &scn.config, &scn.reference, c.as_mut(), &mut env, &mut [])
            .map_err(|e| LabError::Invalid(format!("{}: the flight failed: {e}", scn.name)))?;
        visit(kind, row(&scn.name, kind.as_str(), &scn.reference, &f, &scn.config), f)?;
    }
    Ok(())
}

/// `hexafly run`: validate (nothing is written if the file is bad), fly,
/// write the same kinds of files as `reproduce` into `out`. With `hil`,
/// every controller flies through the firmware (and `hil.json` records the
/// link and the comparison with the host twin).
pub fn run(path: &Path, out: &Path, hil: Option<&HilOptions>) -> Result<(Table, Vec<HilFlight>), LabError> {
    let final_out = out;
    let scn = Scenario::load(path)?;
    if hil.is_some() {
        hil::check_scenario(&scn)?;
    }
    let stage = Staged::begin(out)?;
    let out = stage.dir();
    // One flight in memory at a time: its CSV is written, its figures'
    // traces (decimated) and metrics kept.
    let (mut rows, mut traces, mut missions) = (Vec::new(), Vec::new(), Vec::new());
    let events = scn.events();
    let mut keep = |name: ControllerKind, row: Row, f: Flight| -> Result<(), LabError> {
        write_flight_csv(&out.join(format!("{}-{name}.csv", scn.name)), &f)?;
        traces.push(Traces::of(name.as_str(), &f));
        if scn.is_mission() {
            missions.push(mission_row(&scn.name, name.as_str(), &f, &events, scn.config.duration));
        }
        rows.push(row);
        Ok(())
    };
    let mut hil_flights = Vec::new();
    match hil {
        None => fly_each(&scn, &mut keep)?,
        Some(h) => hil::fly_hil(&scn, h, |name, row, f, rec| {
            hil_flights.push(rec);
            keep(name, row, f)
        })?,
    }
    if let Some(h) = hil {
        let json = serde_json::json!({
            "firmware": h.firmware.display().to_string(),
            "machine": h.qemu.machine,
            "timeout_s": h.qemu.timeout.as_secs_f64(),
            "flights": hil_flights,
        });
        let text = serde_json::to_string_pretty(&json).expect("the HIL record serialises") + "\n";
        std::fs::write(out.join("hil.json"), text)
            .map_err(|e| LabError::Invalid(format!("{}: {e}", out.join("hil.json").display())))?;
    }
    write_figures(out, &scn.name, &scn.reference, &scn.config, &traces, &events)?;
    let table = Table { missions: scn.is_mission().then_some(missions), ..Table::new(rows) };
    let mut parameters = Vec::new();
    if let Ok(text) = std::fs::read_to_string(path) {
        parameters.push((format!("scenario file {}", path.display()), text));
    }
    parameters.push(("flight".to_string(), config_toml(&scn.config)));
    for &(kind, ref settings) in &scn.controllers {
        parameters.push((format!("{kind}, as flown"), settings.to_toml(kind)));
    }
    let hil_arg = hil.map(|h| format!(" --hil {}", h.firmware.display())).unwrap_or_default();
    let prov = Provenance {
        command: format!("hexafly run {}{hil_arg} --out {}", path.display(), final_out.display()),
        parameters,
    };
    write_tables(
        out,
        &table,
        std::slice::from_ref(&scn.name),
        &format!("hexafly run: {}", scn.name),
        &format!("Scenario file {}.", path.display()),
        &prov,
    )?;
    stage.commit()?;
    Ok((table, hil_flights))
}
