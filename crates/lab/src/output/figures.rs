//! The figures of a group of flights: decimated traces and the SVGs.

use super::csv::write_flight_csv;
use super::plot::{line_chart_events, line_chart_sized, Series};
use crate::common::{ControllerKind, LabError, Reference};
use crate::flight::{Event, Flight, FlightConfig, Sample};
use std::path::Path;

/// Most points drawn per series: longer flights are decimated for the
/// figures (the CSVs keep every sample).
pub const MAX_PLOT_POINTS: usize = 4000;

/// Every `k`-th of `n` points, `k` the smallest that keeps at most
/// [`MAX_PLOT_POINTS`].
fn stride(n: usize) -> usize {
    n.div_ceil(MAX_PLOT_POINTS).max(1)
}

/// What the figures need of one flight, decimated: kept instead of the
/// flight, so that a long scenario holds one flight at a time.
#[derive(Debug, Clone)]
pub struct Traces {
    /// Controller name.
    pub name: String,
    /// `(t, h)`.
    pub altitude: Vec<(f64, f64)>,
    /// `(t, h_d − h)`.
    pub error: Vec<(f64, f64)>,
    /// `(t, u)`.
    pub collective: Vec<(f64, f64)>,
    /// `(t, rules)`.
    pub rules: Vec<(f64, f64)>,
    /// The command's parts `(label, (t, value))`: u_ff, u_arc, u_robust, u_fuzzy, u.
    pub split: Vec<(&'static str, Vec<(f64, f64)>)>,
    /// `(t, V)` and `(t, SoC %)` of the pack, when there is one.
    pub battery: Option<PackTraces>,
}

/// The pack's traces of a flight.
#[derive(Debug, Clone, PartialEq)]
pub struct PackTraces {
    /// `(t, V)`.
    pub voltage: Vec<(f64, f64)>,
    /// `(t, SoC %)`.
    pub soc: Vec<(f64, f64)>,
}

impl Traces {
    /// The traces of flight `f` of controller `name`.
    pub fn of(name: &str, f: &Flight) -> Self {
        let k = stride(f.samples.len());
        let trace = |g: fn(&Sample) -> f64| f.samples.iter().step_by(k).map(|s| (s.t, g(s))).collect();
        Self {
            name: name.to_string(),
            altitude: trace(|s| s.h),
            error: trace(|s| s.h_ref - s.h),
            collective: trace(|s| s.u),
            rules: trace(|s| s.rules as f64),
            split: vec![
                ("u_ff", trace(|s| s.u_ff)),
                ("u_arc", trace(|s| s.u_arc)),
                ("u_robust", trace(|s| s.u_robust)),
                ("u_fuzzy", trace(|s| s.u_fuzzy)),
                ("u", trace(|s| s.u)),
            ],
            battery: f.battery.then(|| PackTraces { voltage: trace(|s| s.voltage), soc: trace(|s| 100.0 * s.soc) }),
        }
    }
}

/// Write one group of flights (one reference or scenario): a CSV per
/// flight and the figures.
pub fn write_group(
    out: &Path,
    group: &str,
    reference: &Reference,
    cfg: &FlightConfig,
    flights: &[(String, Flight)],
) -> Result<(), LabError> {
    let mut traces = Vec::new();
    for (name, f) in flights {
        write_flight_csv(&out.join(format!("{group}-{name}.csv")), f)?;
        traces.push(Traces::of(name, f));
    }
    write_figures(out, group, reference, cfg, &traces, &[])
}

/// The figures of one group, as `{group}-{kind}.svg`: altitude (with the
/// reference on top), error and collective of every controller and, when
/// the G-controller flew, its command split and a compact strip of its rule
/// count.
pub fn write_figures(
    out: &Path,
    group: &str,
    reference: &Reference,
    cfg: &FlightConfig,
    traces: &[Traces],
    events: &[Event],
) -> Result<(), LabError> {
    let events: Vec<(f64, String)> = events.iter().map(|e| (e.time_s, e.label.clone())).collect();
    let line_chart =
        |path: &Path, title: &str, y: &str, series: &[Series]| line_chart_events(path, title, y, series, &events);
    let n = (cfg.duration / cfg.control_dt) as usize;
    let reference_series = Series {
        label: "reference",
        points: (0..=n)
            .step_by(stride(n + 1))
            .map(|k| {
                let t = k as f64 * cfg.control_dt;
                (t, reference.value(t))
            })
            .collect(),
        colour: 0,
        dashed: true,
    };
    let names: Vec<&str> = traces.iter().map(|t| t.name.as_str()).collect();
    let colour = super::plot::colours(&names);
    let per_controller = |pick: fn(&Traces) -> &Vec<(f64, f64)>| -> Vec<Series> {
        traces
            .iter()
            .enumerate()
            .map(|(ci, tr)| Series { label: &tr.name, points: pick(tr).clone(), colour: colour[ci], dashed: false })
            .collect()
    };
    let mut altitude = vec![reference_series];
    altitude.extend(per_controller(|t| &t.altitude));
    line_chart(&out.join(format!("{group}-altitude.svg")), &format!("{group}: altitude"), "h − h0 (m)", &altitude)?;
    line_chart(
        &out.join(format!("{group}-error.svg")),
        &format!("{group}: tracking error e = h_d − h"),
        "e (m)",
        &per_controller(|t| &t.error),
    )?;
    line_chart(
        &out.join(format!("{group}-collective.svg")),
        &format!("{group}: collective"),
        "u (fraction of full thrust)",
        &per_controller(|t| &t.collective),
    )?;
    if traces.iter().any(|t| t.battery.is_some()) {
        let pick = |k: usize| -> Vec<Series> {
            traces
                .iter()
                .enumerate()
                .filter_map(|(ci, tr)| {
                    let pack = tr.battery.as_ref()?;
                    let points = if k == 0 { pack.voltage.clone() } else { pack.soc.clone() };
                    Some(Series { label: &tr.name, points, colour: colour[ci], dashed: false })
                })
                .collect()
        };
        line_chart(&out.join(format!("{group}-voltage.svg")), &format!("{group}: pack voltage"), "V (V)", &pick(0))?;
        line_chart(&out.join(format!("{group}-soc.svg")), &format!("{group}: state of charge"), "SoC (%)", &pick(1))?;
    }
    if let Some(g) = traces.iter().find(|t| t.name == ControllerKind::GController.as_str()) {
        let split: Vec<Series> = g
            .split
            .iter()
            .enumerate()
            .map(|(i, (label, points))| Series { label, points: points.clone(), colour: i, dashed: false })
            .collect();
        line_chart(
            &out.join(format!("{group}-split.svg")),
            &format!("{group}: G-controller command, u = u_ff + u_arc + u_robust + u_fuzzy"),
            "part of u (fraction of full collective)",
            &split,
        )?;
        line_chart_sized(
            &out.join(format!("{group}-rules.svg")),
            &format!("{group}: G-controller rules"),
            "rules",
            &[Series { label: "rules", points: g.rules.clone(), colour: 1, dashed: false }],
            150,
        )?;
    }
    Ok(())
}
