//! `table.json` and its text forms: the rows beside the paper's Table II,
//! the score against a baseline, the ablation and learning tables.

use super::adaptation::Adaptation;
use crate::common::{ControllerKind, FlightStatus, Segment};
use crate::flight::{format_missions, MissionRow, Row, SegmentMetrics};
use serde::Serialize;
use std::fmt::Write as _;

/// The paper's Table II: (RMSE PID, RMSE G, rise PID, rise G, settling PID, settling G).
pub const PAPER_TABLE: [(&str, [f64; 6]); 4] = [
    ("constant", [0.2456, 0.2417, 3.2291, 1.6112, 7.5112, 2.9145]),
    ("step", [0.1535, 0.1445, 3.2221, 1.6111, 12.1211, 3.0100]),
    ("sine", [0.3335, 0.1283, 4.0200, 1.9410, 4.1000, 2.0100]),
    ("triangle", [0.4391, 0.3930, 2.5710, 1.5420, 3.6120, 2.7100]),
];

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
    pub ablation: Option<Ablation>,
    /// The learning demonstration (`hexafly reproduce` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub learning: Option<Vec<LearningCurve>>,
    /// Mission metrics (`hexafly run` on a mission or a plant with a pack).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub missions: Option<Vec<MissionRow>>,
    /// The learning benchmark (`hexafly reproduce` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adaptation: Option<Adaptation>,
}

impl Table {
    /// A table of `rows` alone (schema version 1, the settling band of
    /// the metrics); the optional sections are added by who has them.
    pub fn new(rows: Vec<Row>) -> Self {
        Self {
            version: 1,
            settling_band: crate::flight::SETTLING_BAND,
            rows,
            ablation: None,
            learning: None,
            missions: None,
            adaptation: None,
        }
    }
}

/// The paper's (RMSE, rise, settling) for a row, where the paper has one.
pub(crate) fn paper_cells(r: &Row) -> Option<(f64, f64, f64)> {
    let p = PAPER_TABLE.iter().find(|p| p.0 == r.reference)?.1;
    use ControllerKind as K;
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
pub fn segment_label(s: &Segment) -> String {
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
        let ok = r.status == crate::common::FlightStatus::Ok;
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
                // The text table leaves out the segment's RMSE (cell 3).
                let mut cells = segment_cells(r, m).to_vec();
                cells.remove(3);
                steps.push(cells);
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
    // Every reference of the table, in its order (the paper's four for
    // `reproduce`, the scenario for `run`).
    let mut references: Vec<&str> = Vec::new();
    for r in &t.rows {
        if !references.contains(&r.reference.as_str()) {
            references.push(&r.reference);
        }
    }
    for reference in references {
        let find = |c: &str| t.rows.iter().find(|r| r.reference == reference && r.controller == c);
        let (Some(g), Some(o)) = (find(crate::common::ControllerKind::GController.as_str()), find(other)) else {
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

/// The G-controller against each other controller of the paper's table,
/// one line each ("better in won/cells cells"), and the cells it does not
/// win against `pid-paper` (the paper's claim).
pub fn verdict(t: &Table) -> String {
    let mut s = String::new();
    for other in ControllerKind::PAPER_TABLE.into_iter().filter(|&k| k != ControllerKind::GController) {
        let (won, cells, missed) = score(t, other.as_str());
        if cells == 0 {
            continue;
        }
        let _ = writeln!(
            s,
            "{} vs {:<9}: better in {won}/{cells} cells (RMSE, rise, settling)",
            ControllerKind::GController,
            other.as_str()
        );
        if !missed.is_empty() && other == ControllerKind::PidPaper {
            let _ = writeln!(s, "  not better: {}", missed.join("; "));
        }
    }
    s
}

/// One segment's step-response cells, as the tables print them: reference,
/// segment, controller, RMSE, rise, peak time, overshoot, undershoot,
/// settling, steady-state error.
pub(super) fn segment_cells(r: &Row, m: &SegmentMetrics) -> [String; 10] {
    [
        r.reference.clone(),
        segment_label(&m.segment),
        r.controller.clone(),
        format!("{:.4}", m.rmse_m),
        fmt_opt(m.rise_time_s),
        fmt_opt(m.peak_time_s),
        format!("{:.1}", m.overshoot_pct),
        format!("{:.1}", m.undershoot_pct),
        fmt_settle(m.settling_time_s),
        fmt_signed(m.steady_state_error_m),
    ]
}

pub(super) fn table_md(t: &Table) -> String {
    let mut s = String::from(
        "| reference | controller | status | RMSE (m) | max \\|e\\| (m) | rise (s) | settling (s) | overshoot (%) | rules final/peak |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &t.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.4} | {:.3} | {} | {} | {:.1} | {}/{} |",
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
        );
    }
    s.push_str("\n| reference | segment | controller | RMSE (m) | rise (s) | peak time (s) | overshoot (%) | undershoot (%) | settling (s) | steady-state error (m) | phase lag (s) | phase lag (°) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &t.rows {
        for m in &r.segments {
            let mut cells = segment_cells(r, m).to_vec();
            cells.extend([fmt_opt(m.phase_lag_s), fmt_deg(m.phase_lag_deg)]);
            let _ = writeln!(s, "| {} |", cells.join(" | "));
        }
    }
    if let Some(a) = &t.adaptation {
        s.push_str("\n## Adaptation\n\n");
        s.push_str(&super::adaptation::format_markdown(a));
    }
    if let Some(m) = &t.missions {
        s.push_str("\n## Mission\n\n");
        s.push_str(&format_missions(m));
    }
    s
}

/// The flights whose mean RMSE is the ablation's criterion (issue 11: the
/// sine, triangle, payload, wind-moderate and model-free flights).
pub const CRITERION: [&str; 7] =
    ["sine", "triangle", "payload", "wind-moderate", "model-free-steps", "model-free-sine", "model-free-payload"];

/// One flight of one variant.
#[derive(Debug, Clone, Serialize)]
pub struct AblationRow {
    /// Variant name.
    pub variant: String,
    /// Flight name (a paper reference or a scenario).
    pub flight: String,
    /// `ok`, `crashed` or `diverged`.
    pub status: FlightStatus,
    /// RMSE over the flight, m.
    pub rmse_m: f64,
    /// Largest overshoot of any segment, %.
    pub overshoot_pct: f64,
    /// Share of the correction the rule base supplies over the second half:
    /// `1 − Σ(c − f)² / Σc²` with `c = u_arc + u_robust + u_fuzzy`,
    /// `f = u_fuzzy` (`None` when `Σc²` is negligible).
    pub fuzzy_share: Option<f64>,
    /// The sums behind `fuzzy_share`: `Σ(c − f)²` and `Σc²`.
    #[serde(skip)]
    pub share_sums: (f64, f64),
    /// Rules at the end.
    pub rules_final: usize,
    /// Most rules at any time.
    pub rules_peak: usize,
}

/// The ablation table.
#[derive(Debug, Clone, Serialize)]
pub struct Ablation {
    /// Every variant × flight.
    pub rows: Vec<AblationRow>,
    /// Mean RMSE over the [`CRITERION`] flights, per variant (same order as `experiment::ablation::variants`).
    pub criterion_mean_rmse: Vec<(String, f64)>,
    /// `1 − mean(g-controller) / mean(rule-base-off)` over the criterion flights.
    pub gain_over_rule_base_off: f64,
    /// `1 − mean(oracle-trim) / mean(rule-base-off)`: what a perfectly
    /// learned trim would give the rule-base-off controller.
    pub oracle_trim_gain: f64,
    /// The G-controller's rule-base share with the sums taken over the
    /// second halves of all the [`CRITERION`] flights together.
    pub pooled_share: f64,
}

/// The ablation as a Markdown table: RMSE per variant (rows) and flight
/// (columns), the criterion mean, and the rule base's share per flight.
pub fn format_markdown(a: &Ablation) -> String {
    let flights: Vec<String> = a
        .rows
        .iter()
        .filter(|r| r.variant == crate::common::ControllerKind::GController.as_str())
        .map(|r| r.flight.clone())
        .collect();
    let mut s = String::from("| variant |");
    for f in &flights {
        let _ = write!(s, " {f} |");
    }
    s.push_str(" criterion mean |\n|---|");
    for _ in 0..=flights.len() {
        s.push_str("---|");
    }
    s.push('\n');
    for (v, m) in &a.criterion_mean_rmse {
        let _ = write!(s, "| {v} |");
        for f in &flights {
            let r = a.rows.iter().find(|r| &r.variant == v && &r.flight == f);
            let cell = match r {
                Some(r) if r.status == crate::common::FlightStatus::Ok => format!("{:.4}", r.rmse_m),
                Some(r) => r.status.to_string(),
                None => String::new(),
            };
            let _ = write!(s, " {cell} |");
        }
        let _ = writeln!(s, " {m:.4} |");
    }
    let mut g_row = |label: &str, cell: &dyn Fn(&AblationRow) -> String| {
        let _ = write!(s, "| {label} |");
        for f in &flights {
            let r = a
                .rows
                .iter()
                .find(|r| r.variant == crate::common::ControllerKind::GController.as_str() && &r.flight == f);
            let _ = write!(s, " {} |", r.map_or(String::new(), cell));
        }
        s.push_str(" |\n");
    };
    g_row("rule-base share (g-controller, 2nd half)", &|r| r.fuzzy_share.map_or("—".into(), |x| format!("{x:.2}")));
    g_row("rules final/peak (g-controller)", &|r| format!("{}/{}", r.rules_final, r.rules_peak));
    s
}

/// One controller's errors, period by period, in the learning demonstration.
#[derive(Debug, Clone, Serialize)]
pub struct LearningCurve {
    /// Flight (`triangle-60s` or `payload-40s`).
    pub flight: String,
    /// Controller.
    pub controller: String,
    /// Start of each window, s.
    pub window_start_s: Vec<f64>,
    /// RMSE in each window, m.
    pub rmse_m: Vec<f64>,
    /// Last window's RMSE over the second window's.
    pub last_over_second: f64,
    /// Mean over the last window of the rule base's signed output minus
    /// its mean over the window before the payload (G-controller; 0 for the
    /// others): the extra collective the rule base ends up holding.
    pub fuzzy_holds: f64,
    /// The same for the conventional and robust terms together.
    pub feedback_holds: f64,
}

/// The learning curves as a Markdown table.
pub fn format_learning(curves: &[LearningCurve]) -> String {
    let mut s = String::from(
        "| flight | controller | RMSE per window (m) | last / second | extra collective held: rule base / feedback |\n|---|---|---|---|---|\n",
    );
    for c in curves {
        let w: Vec<String> = c.rmse_m.iter().map(|x| format!("{x:.4}")).collect();
        let held =
            if c.flight.starts_with("payload") && c.controller == crate::common::ControllerKind::GController.as_str() {
                format!("{:.4} / {:.4}", c.fuzzy_holds, c.feedback_holds)
            } else {
                String::new()
            };
        let _ =
            writeln!(s, "| {} | {} | {} | {:.2} | {held} |", c.flight, c.controller, w.join(" "), c.last_over_second);
    }
    s
}
