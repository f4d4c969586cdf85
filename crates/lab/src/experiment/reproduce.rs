//! The paper's experiment (`hexafly reproduce`): four references × four
//! controllers on the nominal plant, the table beside the paper's, and the
//! files described in `docs/metrics.md`.

use crate::common::{controller, ControllerKind, LabError, Reference, Settings, PAPER_REFERENCES};
use crate::flight::{fly, nominal_hover, row, Flight, FlightConfig, Nominal, Row};
use crate::output::{config_toml, write_group, write_tables, Provenance, Staged, Table};
use hexafly_sim::VehicleParams;
use std::path::Path;

/// Fly one cell of the table.
pub fn fly_cell(reference: &str, kind: ControllerKind) -> Result<(Row, Flight), LabError> {
    let vp = VehicleParams::default();
    let cfg = FlightConfig::default();
    let r = Reference::paper(reference).ok_or_else(|| LabError::Invalid(format!("unknown reference `{reference}`")))?;
    let u_ff = nominal_hover()?;
    let mut c = controller(kind, u_ff)?;
    let f = fly(&vp, &cfg, &r, c.as_mut(), &mut Nominal, &mut []).map_err(|e| LabError::Invalid(e.to_string()))?;
    Ok((row(reference, kind.as_str(), &r, &f, &cfg), f))
}

/// Fly the whole table and write every file into `out`.
pub fn reproduce(out: &Path) -> Result<Table, LabError> {
    let final_out = out;
    let stage = Staged::begin(out)?;
    let out = stage.dir();
    let cfg = FlightConfig::default();
    let mut rows = Vec::new();
    for reference in PAPER_REFERENCES {
        let r = Reference::paper(reference).expect("paper reference");
        let mut flights = Vec::new();
        for kind in ControllerKind::PAPER_TABLE {
            let (row, f) = fly_cell(reference, kind)?;
            rows.push(row);
            flights.push((kind.to_string(), f));
        }
        write_group(out, reference, &r, &cfg, &flights)?;
    }
    let ablation = super::ablation::run()?;
    let learning = super::ablation::learning()?;
    let adaptation = super::adaptation::run()?;
    let table =
        Table { ablation: Some(ablation), learning: Some(learning), adaptation: Some(adaptation), ..Table::new(rows) };
    let groups: Vec<String> = PAPER_REFERENCES.iter().map(|s| s.to_string()).collect();
    let mut parameters = vec![("flight (every reference)".to_string(), config_toml(&cfg))];
    for kind in ControllerKind::PAPER_TABLE {
        parameters.push((kind.to_string(), Settings::defaults(kind).to_toml(kind)));
    }
    let prov = Provenance { command: format!("hexafly reproduce --out {}", final_out.display()), parameters };
    write_tables(
        out,
        &table,
        &groups,
        "hexafly: the G-controller paper, reproduced",
        "Nominal plant, ideal sensors, start in trimmed hover at 10 m; RK4 at 1 kHz, controllers at 100 Hz. Settling band 2 % of the amplitude. The paper's numbers are for its plant, not ours.",
        &prov,
    )?;
    stage.commit()?;
    Ok(table)
}
