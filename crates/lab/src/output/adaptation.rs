//! `table.json`'s `adaptation` and its Markdown: the long flights with
//! events on which a controller has to learn, every controller's mission
//! metrics on each, and the summary against the questions.

use crate::flight::{opt_cell, recovery_cell, MissionRow, EVENT_WINDOW_S};
use serde::Serialize;
use std::fmt::Write as _;

/// One flight of the adaptation section.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdaptationFlight {
    /// Scenario name.
    pub name: String,
    /// The scenario file it comes from, relative to the repository.
    pub file: String,
    /// Whether it flies the realistic plant.
    pub realistic: bool,
    /// Planned duration, s.
    pub duration_s: f64,
    /// The settled-step floor of the second half, m: no controller settled
    /// before each step flies a lower RMSE there (`None` but for a step
    /// reference on no wind; `flight::settled_step_floor`).
    pub settled_step_floor_m: Option<f64>,
}

/// The G-controller against one other controller over the flights.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Versus {
    /// The other controller.
    pub other: String,
    /// Flights on which the G-controller's second-half RMSE is lower (a
    /// flight the other does not complete and the G-controller does counts
    /// as won).
    pub won: usize,
    /// Flights compared.
    pub flights: usize,
    /// The flights not won.
    pub not_won: Vec<String>,
}

/// The summary of the adaptation section (`docs/results.md`, "Adaptation").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdaptationSummary {
    /// Per flight: the G-controller's second-half RMSE over the rule-base-off
    /// variant's (`None` if either did not complete).
    pub g_over_rule_base_off: Vec<(String, Option<f64>)>,
    /// Flights whose settled-step floor is above half the rule-base-off
    /// variant's second-half RMSE: no controller halves that error there.
    pub halving_unreachable: Vec<String>,
    /// The same over the one-rule variant (R_max = 1).
    pub g_over_one_rule: Vec<(String, Option<f64>)>,
    /// The G-controller against each other controller.
    pub versus: Vec<Versus>,
    /// Flights the G-controller does not complete although some other
    /// controller does.
    pub g_fails_where_others_fly: Vec<String>,
    /// Events after which the G-controller's recovery is the shortest of
    /// all controllers (ties count), and the events.
    pub shortest_recovery: (usize, usize),
    /// The same against the baselines alone (its rule-base-off and
    /// one-rule variants left out), and the events.
    pub shortest_recovery_baselines: (usize, usize),
    /// Events after which the G-controller's windowed RMSE never rises from
    /// one window to the next (by more than [`RISE_TOLERANCE_M`]), and the
    /// events with at least two windows.
    pub falling_after_events: (usize, usize),
}

/// A window counts as "not rising" when it is at most this much (m) above
/// the one before: the sensor noise floor of the flights.
pub const RISE_TOLERANCE_M: f64 = 0.001;

/// `table.json`'s `adaptation`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Adaptation {
    /// The flights.
    pub flights: Vec<AdaptationFlight>,
    /// The controllers, in table order.
    pub controllers: Vec<String>,
    /// One row per flight and controller (`scenario` is the flight).
    pub rows: Vec<MissionRow>,
    /// The summary.
    pub summary: AdaptationSummary,
}

impl Adaptation {
    /// The recovery band its events were measured with, m (0 without events).
    pub fn recovery_band_m(&self) -> f64 {
        self.rows.iter().flat_map(|r| &r.events).map(|e| e.recovery_band_m).next().unwrap_or(0.0)
    }
}

/// The adaptation section's summary as Markdown: second-half RMSE per
/// flight and controller (best in bold), the G-controller over its
/// variants, and the summary lines.
pub fn format_summary(a: &Adaptation) -> String {
    let mut s = String::from("Second-half RMSE (m), lowest in bold; `—` marks a flight not completed (its status is in the details).\n\n| flight |");
    for c in &a.controllers {
        let _ = write!(s, " {c} |");
    }
    let _ = writeln!(s, "\n|---|{}", "---|".repeat(a.controllers.len()));
    for f in &a.flights {
        let cells: Vec<Option<f64>> = a
            .controllers
            .iter()
            .map(|c| {
                let r = a.rows.iter().find(|r| r.scenario == f.name && &r.controller == c);
                r.filter(|r| r.status == "ok").and_then(|r| r.second_half_rmse_m)
            })
            .collect();
        let best = cells.iter().flatten().copied().fold(f64::INFINITY, f64::min);
        let _ = write!(s, "| {} |", f.name);
        for v in cells {
            match v {
                Some(x) if x == best => {
                    let _ = write!(s, " **{x:.4}** |");
                }
                v => {
                    let _ = write!(s, " {} |", opt_cell(v, 4));
                }
            }
        }
        s.push('\n');
    }
    let m = &a.summary;
    s.push_str("\n| flight | G / rule-base-off | G / one-rule | settled-step floor (m) |\n|---|---|---|---|\n");
    for (((f, r), (_, o)), fl) in m.g_over_rule_base_off.iter().zip(&m.g_over_one_rule).zip(&a.flights) {
        let _ = writeln!(
            s,
            "| {f} | {} | {} | {} |",
            opt_cell(*r, 3),
            opt_cell(*o, 3),
            opt_cell(fl.settled_step_floor_m, 4)
        );
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "- no controller can halve rule-base-off's error (the floor is above half of it) on: {}",
        if m.halving_unreachable.is_empty() { "none".to_string() } else { m.halving_unreachable.join(", ") }
    );
    for v in &m.versus {
        let _ = write!(s, "- g-controller better than {} on {}/{} flights", v.other, v.won, v.flights);
        if !v.not_won.is_empty() {
            let _ = write!(s, " (not: {})", v.not_won.join(", "));
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "- g-controller fails where another controller completes: {}",
        if m.g_fails_where_others_fly.is_empty() { "never".to_string() } else { m.g_fails_where_others_fly.join(", ") }
    );
    let band = a.recovery_band_m();
    let _ = writeln!(
        s,
        "- shortest recovery to ±{} cm (ties count): {}/{} events",
        band * 100.0,
        m.shortest_recovery.0,
        m.shortest_recovery.1
    );
    let _ = writeln!(
        s,
        "- shortest recovery to ±{} cm against the baselines alone (its two variants left out): {}/{} events",
        band * 100.0,
        m.shortest_recovery_baselines.0,
        m.shortest_recovery_baselines.1
    );
    let _ = writeln!(
        s,
        "- windowed RMSE ({EVENT_WINDOW_S} s windows) never rising by more than {} mm after an event: {}/{} events",
        RISE_TOLERANCE_M * 1000.0,
        m.falling_after_events.0,
        m.falling_after_events.1
    );
    s
}

/// The adaptation section as Markdown: [`format_summary`], then per-flight
/// details (status, effort, energy) and the events.
pub fn format_markdown(a: &Adaptation) -> String {
    let mut s = format_summary(a);
    s.push_str(
        "\n| flight | controller | status | RMSE (m) | Σ\\|Δu\\| | shaft energy (Wh) | pack energy (Wh) |\n|---|---|---|---|---|---|---|\n",
    );
    for r in &a.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.4} | {:.2} | {:.2} | {} |",
            r.scenario,
            r.controller,
            r.status,
            r.rmse_m,
            r.effort_total,
            r.shaft_energy_wh,
            opt_cell(r.energy_wh, 2)
        );
    }
    let _ = write!(
        s,
        "\n| flight | controller | event | at (s) | recovery (s) | RMSE per {EVENT_WINDOW_S} s window from the event (m) |\n|---|---|---|---|---|---|\n"
    );
    for r in &a.rows {
        for e in &r.events {
            let w: Vec<String> = e.window_rmse_m.iter().map(|x| format!("{x:.4}")).collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.1} | {} | {} |",
                r.scenario,
                r.controller,
                e.label,
                e.time_s,
                recovery_cell(e.recovery_s),
                w.join(" → ")
            );
        }
    }
    s
}
