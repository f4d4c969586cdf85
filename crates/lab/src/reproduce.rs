//! The paper's experiment (`hexafly reproduce`): four references × four
//! controllers on the nominal plant, the table beside the paper's, and the
//! files described in `docs/metrics.md`.

use crate::error::LabError;
use crate::flight::{fly, Flight, FlightConfig, Nominal};
use crate::metrics::{median_u64, rmse, segment_metrics, SegmentMetrics};
use crate::plot::Series;
use crate::reference::Reference;
use hexafly_control::Controller;
use hexafly_sim::{Vehicle, VehicleParams};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// The references of the table, in order.
pub const REFERENCES: [&str; 4] = ["constant", "step", "sine", "triangle"];
/// The controllers of the table, in order.
pub const CONTROLLERS: [&str; 4] = {
    let k = crate::kind::ControllerKind::PAPER_TABLE;
    [k[0].as_str(), k[1].as_str(), k[2].as_str(), k[3].as_str()]
};
/// The settling band of the table (fraction of the amplitude).
pub const SETTLING_BAND: f64 = 0.02;

/// The paper's Table II: (RMSE PID, RMSE G, rise PID, rise G, settling PID, settling G).
pub const PAPER_TABLE: [(&str, [f64; 6]); 4] = [
    ("constant", [0.2456, 0.2417, 3.2291, 1.6112, 7.5112, 2.9145]),
    ("step", [0.1535, 0.1445, 3.2221, 1.6111, 12.1211, 3.0100]),
    ("sine", [0.3335, 0.1283, 4.0200, 1.9410, 4.1000, 2.0100]),
    ("triangle", [0.4391, 0.3930, 2.5710, 1.5420, 3.6120, 2.7100]),
];

/// A controller by its table name, with its default settings and hover
/// feed-forward `u_ff`.
pub fn controller(name: &str, u_ff: f64) -> Option<Box<dyn Controller + Send>> {
    crate::settings::Settings::defaults(name).map(|s| s.build(name, u_ff))
}

/// One row of `table.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Reference name.
    pub reference: String,
    /// Controller name.
    pub controller: String,
    /// `ok`, `crashed` (touched the ground) or `diverged` (non-finite state).
    pub status: crate::flight::FlightStatus,
    /// RMSE over the flight, m.
    pub rmse_m: f64,
    /// Rise time of the first segment, s.
    pub rise_time_s: Option<f64>,
    /// Settling time of the first segment, s.
    pub settling_time_s: Option<f64>,
    /// Overshoot of the first segment, %.
    pub overshoot_pct: f64,
    /// ∫|e| dt, m·s.
    pub iae: f64,
    /// ∫ t|e| dt, m·s².
    pub itae: f64,
    /// Mean |Δu| per controller sample.
    pub effort: f64,
    /// Integrated shaft power of all rotors, J.
    pub energy_j: f64,
    /// Rules at the end.
    pub rules_final: usize,
    /// Most rules at any time.
    pub rules_peak: usize,
    /// Median controller compute time per step, ns.
    pub step_ns_median: u64,
    /// Worst |e| over the flight, m.
    pub max_abs_error_m: f64,
    /// Phase lag of a moving reference (first segment), s.
    pub phase_lag_s: Option<f64>,
    /// Every segment's metrics.
    pub segments: Vec<SegmentMetrics>,
}

/// `table.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Table {
    /// Schema version (1).
    pub version: u32,
    /// Settling band used.
    pub settling_band: f64,
    /// The rows.
    pub rows: Vec<Row>,
    /// The G-controller's ablation (`hexafly reproduce` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ablation: Option<crate::ablation::Ablation>,
    /// The learning demonstration (`hexafly reproduce` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub learning: Option<Vec<crate::ablation::LearningCurve>>,
    /// Mission metrics (`hexafly run` on a mission or a plant with a pack).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub missions: Option<Vec<crate::mission::MissionRow>>,
}

/// The metrics row of a finished flight.
pub fn row(reference: &str, controller: &str, r: &Reference, f: &Flight, cfg: &FlightConfig) -> Row {
    let t: Vec<f64> = f.samples.iter().map(|s| s.t).collect();
    let rr: Vec<f64> = f.samples.iter().map(|s| s.h_ref).collect();
    let y: Vec<f64> = f.samples.iter().map(|s| s.h).collect();
    let e: Vec<f64> = rr.iter().zip(&y).map(|(a, b)| a - b).collect();
    let segments: Vec<SegmentMetrics> =
        r.segments(cfg.duration).iter().map(|s| segment_metrics(&t, &rr, &y, s, SETTLING_BAND)).collect();
    let first = segments.first().copied();
    let dt = cfg.control_dt;
    let du: Vec<f64> = f.samples.windows(2).map(|w| (w[1].u - w[0].u).abs()).collect();
    let ns: Vec<u64> = f.samples.iter().map(|s| s.step_ns).collect();
    Row {
        reference: reference.into(),
        controller: controller.into(),
        status: f.status(),
        rmse_m: rmse(&e),
        rise_time_s: first.and_then(|m| m.rise_time_s),
        settling_time_s: first.and_then(|m| m.settling_time_s),
        overshoot_pct: first.map_or(0.0, |m| m.overshoot_pct),
        iae: e.iter().map(|x| x.abs() * dt).sum(),
        itae: t.iter().zip(&e).map(|(t, x)| t * x.abs() * dt).sum(),
        effort: if du.is_empty() { 0.0 } else { du.iter().sum::<f64>() / du.len() as f64 },
        energy_j: f.samples.iter().map(|s| s.power * dt).sum(),
        rules_final: f.samples.last().map_or(0, |s| s.rules),
        rules_peak: f.samples.iter().map(|s| s.rules).max().unwrap_or(0),
        step_ns_median: median_u64(&ns),
        max_abs_error_m: e.iter().fold(0.0, |m, x| m.max(x.abs())),
        phase_lag_s: first.and_then(|m| m.phase_lag_s),
        segments,
    }
}

/// The exact hover feed-forward of the table's flights: the default
/// vehicle's hover collective at the default start altitude.
pub fn nominal_hover() -> Result<f64, LabError> {
    Vehicle::new(VehicleParams::default(), FlightConfig::default().start_altitude)
        .map(|v| v.nominal_hover_collective())
        .map_err(|e| LabError::Invalid(e.to_string()))
}

/// Fly one cell of the table.
pub fn fly_cell(reference: &str, controller_name: &str) -> Result<(Row, Flight), LabError> {
    let vp = VehicleParams::default();
    let cfg = FlightConfig::default();
    let r = Reference::paper(reference).ok_or_else(|| LabError::Invalid(format!("unknown reference `{reference}`")))?;
    let u_ff = nominal_hover()?;
    let mut c = controller(controller_name, u_ff)
        .ok_or_else(|| LabError::Invalid(format!("unknown controller `{controller_name}`")))?;
    let f = fly(&vp, &cfg, &r, c.as_mut(), &mut Nominal, &mut []).map_err(|e| LabError::Invalid(e.to_string()))?;
    Ok((row(reference, controller_name, &r, &f, &cfg), f))
}

fn werr(path: &Path) -> impl Fn(std::io::Error) -> LabError + '_ {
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
pub fn sample_values(s: &crate::flight::Sample) -> [f64; 16] {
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

/// Write one flight as CSV with the [`FLIGHT_COLUMNS`].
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
        w.write_record(values.map(|v| v.to_string())).map_err(|e| werr(path)(e.into()))?;
    }
    w.flush().map_err(werr(path))
}

/// The paper's (RMSE, rise, settling) for a row, where the paper has one.
pub(crate) fn paper_cells(r: &Row) -> Option<(f64, f64, f64)> {
    let p = PAPER_TABLE.iter().find(|p| p.0 == r.reference)?.1;
    use crate::kind::ControllerKind as K;
    match r.controller.parse::<K>().ok()? {
        K::PidPaper => Some((p[0], p[2], p[4])),
        K::GController => Some((p[1], p[3], p[5])),
        _ => None,
    }
}

pub(crate) fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("—".into(), |x| format!("{x:.3}"))
}

/// A settling time, or `not settled`.
pub(crate) fn fmt_settle(v: Option<f64>) -> String {
    v.map_or("not settled".into(), |x| format!("{x:.3}"))
}

/// A signed error with four decimals, `0.0000` for what rounds to zero.
pub(crate) fn fmt_signed(v: f64) -> String {
    if !v.is_finite() {
        "—".into()
    } else if v.abs() < 5e-5 {
        "0.0000".into()
    } else {
        format!("{v:+.4}")
    }
}

/// A phase lag in degrees with one decimal, or `—`.
pub(crate) fn fmt_deg(v: Option<f64>) -> String {
    v.map_or("—".into(), |d| format!("{d:.1}"))
}

/// A segment as `[start, end) from → target m`.
pub fn segment_label(s: &crate::reference::Segment) -> String {
    format!("[{}, {}) {} → {} m", s.start, s.end, s.from, s.target)
}

/// Columns as wide as their widest cell, the first `left` of them
/// left-aligned, a rule under the header.
fn aligned(header: &[&str], rows: &[Vec<String>], left: usize) -> String {
    let mut w: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (i, c) in r.iter().enumerate() {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let line = |cells: &mut dyn Iterator<Item = &str>| {
        let mut out = String::new();
        for (i, c) in cells.enumerate() {
            let pad = w[i].saturating_sub(c.chars().count());
            if i > 0 {
                out.push(' ');
            }
            if i < left {
                out.push_str(c);
                out.push_str(&" ".repeat(pad));
            } else {
                out.push_str(&" ".repeat(pad));
                out.push_str(c);
            }
        }
        out.trim_end().to_string() + "\n"
    };
    let mut s = line(&mut header.iter().copied());
    s.push_str(&"-".repeat(w.iter().sum::<usize>() + w.len() - 1));
    s.push('\n');
    for r in rows {
        s.push_str(&line(&mut r.iter().map(|c| c.as_str())));
    }
    s
}

/// The aligned text table, ours beside the paper's (`—` for a metric that
/// does not exist, such as rules of a controller without a rule base), then
/// every step segment's step-response metrics and every moving
/// reference's tracking metrics.
pub fn format_table(t: &Table) -> String {
    let mut main = Vec::new();
    for r in &t.rows {
        let (pr, pt, ps) = paper_cells(r).map_or((String::new(), String::new(), String::new()), |(a, b, c)| {
            (format!("{a:.4}"), format!("{b:.3}"), format!("{c:.3}"))
        });
        let ok = r.status == crate::flight::FlightStatus::Ok;
        let rules = if r.rules_peak == 0 { "—".to_string() } else { format!("{}/{}", r.rules_final, r.rules_peak) };
        main.push(vec![
            r.reference.clone(),
            r.controller.clone(),
            if ok { format!("{:.4}", r.rmse_m) } else { r.status.to_string() },
            format!("{:.3}", r.max_abs_error_m),
            fmt_opt(r.rise_time_s),
            fmt_settle(r.settling_time_s),
            rules,
            "|".into(),
            pr,
            pt,
            ps,
        ]);
    }
    let mut s = aligned(
        &[
            "reference",
            "controller",
            "RMSE m",
            "max|e| m",
            "rise s",
            "settle s",
            "rules",
            "|",
            "paper RMSE",
            "rise",
            "settle",
        ],
        &main,
        2,
    );
    s.push_str("(rise and settling of the first segment; on a moving reference they are the paper's definitions)\n");
    let mut steps = Vec::new();
    let mut tracks = Vec::new();
    for r in &t.rows {
        for m in &r.segments {
            if m.segment.tracking {
                tracks.push(vec![
                    r.reference.clone(),
                    r.controller.clone(),
                    format!("{:.4}", m.rmse_m),
                    format!("{:.3}", m.max_abs_error_m),
                    fmt_opt(m.phase_lag_s),
                    fmt_deg(m.phase_lag_deg),
                ]);
            } else {
                steps.push(vec![
                    r.reference.clone(),
                    segment_label(&m.segment),
                    r.controller.clone(),
                    fmt_opt(m.rise_time_s),
                    fmt_opt(m.peak_time_s),
                    format!("{:.1}", m.overshoot_pct),
                    format!("{:.1}", m.undershoot_pct),
                    fmt_settle(m.settling_time_s),
                    fmt_signed(m.steady_state_error_m),
                ]);
            }
        }
    }
    if !steps.is_empty() {
        s.push_str("\nstep responses, every segment (settling: 2 % band, held ≥ 1 s before the segment ends):\n");
        s.push_str(&aligned(
            &[
                "reference",
                "segment",
                "controller",
                "rise s",
                "peak t s",
                "over %",
                "under %",
                "settle s",
                "ss error m",
            ],
            &steps,
            3,
        ));
    }
    if !tracks.is_empty() {
        s.push_str("\ntracking (phase lag: the delay that best aligns h with h_d over the second half):\n");
        s.push_str(&aligned(&["reference", "controller", "RMSE m", "max|e| m", "lag s", "lag °"], &tracks, 2));
    }
    s
}

/// How the G-controller stands against `other` on RMSE, rise and settling
/// (a cell is won when the G value is smaller, or exists where the other's
/// does not): (won, cells, list of lost or tied cells).
pub fn score(t: &Table, other: &str) -> (usize, usize, Vec<String>) {
    let mut won = 0;
    let mut cells = 0;
    let mut missed = Vec::new();
    for reference in REFERENCES {
        let find = |c: &str| t.rows.iter().find(|r| r.reference == reference && r.controller == c);
        let (Some(g), Some(o)) = (find(crate::kind::ControllerKind::GController.as_str()), find(other)) else {
            continue;
        };
        let pairs = [
            ("RMSE", Some(g.rmse_m), Some(o.rmse_m)),
            ("rise", g.rise_time_s, o.rise_time_s),
            ("settling", g.settling_time_s, o.settling_time_s),
        ];
        for (what, a, b) in pairs {
            cells += 1;
            let win = match (a, b) {
                (Some(a), Some(b)) => a < b,
                (Some(_), None) => true,
                _ => false,
            };
            if win {
                won += 1;
            } else {
                missed.push(format!("{reference} {what} ({} vs {})", fmt_opt(a), fmt_opt(b)));
            }
        }
    }
    (won, cells, missed)
}

fn table_md(t: &Table) -> String {
    let mut s = String::from(
        "| reference | controller | status | RMSE (m) | max \\|e\\| (m) | rise (s) | settling (s) | overshoot (%) | rules final/peak | step (ns, median) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &t.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.4} | {:.3} | {} | {} | {:.1} | {}/{} | {} |",
            r.reference,
            r.controller,
            r.status,
            r.rmse_m,
            r.max_abs_error_m,
            fmt_opt(r.rise_time_s),
            fmt_settle(r.settling_time_s),
            r.overshoot_pct,
            r.rules_final,
            r.rules_peak,
            r.step_ns_median
        );
    }
    s.push_str("\n| reference | segment | controller | RMSE (m) | rise (s) | peak time (s) | overshoot (%) | undershoot (%) | settling (s) | steady-state error (m) | phase lag (s) | phase lag (°) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &t.rows {
        for m in &r.segments {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.4} | {} | {} | {:.1} | {:.1} | {} | {} | {} | {} |",
                r.reference,
                segment_label(&m.segment),
                r.controller,
                m.rmse_m,
                fmt_opt(m.rise_time_s),
                fmt_opt(m.peak_time_s),
                m.overshoot_pct,
                m.undershoot_pct,
                fmt_settle(m.settling_time_s),
                fmt_signed(m.steady_state_error_m),
                fmt_opt(m.phase_lag_s),
                fmt_deg(m.phase_lag_deg),
            );
        }
    }
    if let Some(m) = &t.missions {
        s.push_str("\n## Mission\n\n");
        s.push_str(&crate::mission::format_markdown(m));
    }
    s
}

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
        let trace = |g: fn(&crate::flight::Sample) -> f64| f.samples.iter().step_by(k).map(|s| (s.t, g(s))).collect();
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
    events: &[crate::mission::Event],
) -> Result<(), LabError> {
    let events: Vec<(f64, String)> = events.iter().map(|e| (e.time_s, e.label.clone())).collect();
    let line_chart = |path: &Path, title: &str, y: &str, series: &[Series]| {
        crate::plot::line_chart_events(path, title, y, series, &events)
    };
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
    let per_controller = |pick: fn(&Traces) -> &Vec<(f64, f64)>| -> Vec<Series> {
        traces
            .iter()
            .enumerate()
            .map(|(ci, tr)| Series { label: &tr.name, points: pick(tr).clone(), colour: ci + 1, dashed: false })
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
                    Some(Series { label: &tr.name, points, colour: ci + 1, dashed: false })
                })
                .collect()
        };
        line_chart(&out.join(format!("{group}-voltage.svg")), &format!("{group}: pack voltage"), "V (V)", &pick(0))?;
        line_chart(&out.join(format!("{group}-soc.svg")), &format!("{group}: state of charge"), "SoC (%)", &pick(1))?;
    }
    if let Some(g) = traces.iter().find(|t| t.name == crate::kind::ControllerKind::GController.as_str()) {
        let split: Vec<Series> = g
            .split
            .iter()
            .enumerate()
            .map(|(i, (label, points))| Series { label, points: points.clone(), colour: i, dashed: false })
            .collect();
        line_chart(
            &out.join(format!("{group}-split.svg")),
            &format!("{group}: G-controller command, u = u_ff + u_arc + u_robust + u_fuzzy"),
            "collective",
            &split,
        )?;
        crate::plot::line_chart_sized(
            &out.join(format!("{group}-rules.svg")),
            &format!("{group}: G-controller rules"),
            "rules",
            &[Series { label: "rules", points: g.rules.clone(), colour: 1, dashed: false }],
            150,
        )?;
    }
    Ok(())
}

/// Write `table.json`, `table.md` and the report page `index.html`
/// (see [`crate::report`]), which links every CSV of `table`'s rows.
pub fn write_tables(
    out: &Path,
    table: &Table,
    groups: &[String],
    title: &str,
    intro: &str,
    prov: &crate::report::Provenance,
) -> Result<(), LabError> {
    let json = serde_json::to_string_pretty(table).expect("table serialises");
    let mut files = vec!["table.json".to_string(), "table.md".to_string()];
    files.extend(table.rows.iter().map(|r| format!("{}-{}.csv", r.reference, r.controller)));
    let page = crate::report::page(table, groups, title, intro, prov, &files);
    for (name, text) in [("table.json", json), ("table.md", table_md(table)), ("index.html", page)] {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(werr(&path))?;
    }
    Ok(())
}

/// The flight settings as TOML, for the page's parameter listing.
pub fn config_toml(cfg: &FlightConfig) -> String {
    format!(
        "duration = {}        # s\nplant_dt = {}        # s, RK4\ncontrol_dt = {}      # s, zero-order hold\nstart_altitude = {}  # m above the ground\n",
        cfg.duration, cfg.plant_dt, cfg.control_dt, cfg.start_altitude
    )
}

/// Fly the whole table and write every file into `out`.
pub fn reproduce(out: &Path) -> Result<Table, LabError> {
    let final_out = out;
    let stage = crate::output::Staged::begin(out)?;
    let out = stage.dir();
    let cfg = FlightConfig::default();
    let mut rows = Vec::new();
    for reference in REFERENCES {
        let r = Reference::paper(reference).expect("paper reference");
        let mut flights = Vec::new();
        for name in CONTROLLERS {
            let (row, f) = fly_cell(reference, name)?;
            rows.push(row);
            flights.push((name.to_string(), f));
        }
        write_group(out, reference, &r, &cfg, &flights)?;
    }
    let ablation = crate::ablation::run()?;
    let learning = crate::ablation::learning()?;
    let table = Table {
        version: 1,
        settling_band: SETTLING_BAND,
        rows,
        ablation: Some(ablation),
        learning: Some(learning),
        missions: None,
    };
    let groups: Vec<String> = REFERENCES.iter().map(|s| s.to_string()).collect();
    let mut parameters = vec![("flight (every reference)".to_string(), config_toml(&cfg))];
    for name in CONTROLLERS {
        let s = crate::settings::Settings::defaults(name).expect("a table controller");
        parameters.push((name.to_string(), s.to_toml(name)));
    }
    let prov =
        crate::report::Provenance { command: format!("hexafly reproduce --out {}", final_out.display()), parameters };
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
