//! Mission metrics (`docs/metrics.md`, "Missions"): for long flights with
//! events on the realistic plant, the RMSE per window and after each event,
//! the time to recover after each event, the energy drawn, the final state
//! of charge and the touchdown speed.

use super::fly::Flight;
use crate::common::Segment;
use serde::Serialize;
use std::fmt::Write as _;

/// Window length of the per-window RMSE, s.
pub const WINDOW_S: f64 = 30.0;
/// Span after an event over which its RMSE is taken, s.
pub const AFTER_EVENT_S: f64 = 10.0;
/// The recovery band: back inside ±this (m) ...
pub const RECOVERY_BAND_M: f64 = 0.05;
/// ... and staying inside for this long (s).
pub const RECOVERY_HOLD_S: f64 = 1.0;

/// Window length of the RMSE windows after an event, s ...
pub const EVENT_WINDOW_S: f64 = 10.0;
/// ... and at most this many of them (fewer when the next event or the end comes first).
pub const EVENT_WINDOWS: usize = 6;

/// On the ground this far (m) below the reference is not where the controller was asked to be.
pub const UNPLANNED_LANDING_M: f64 = 0.2;

/// An event of a scenario: something done to the vehicle at a time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// When, s.
    pub time_s: f64,
    /// What, e.g. `payload 1 kg`, `rotor 2 at 70 %`.
    pub label: String,
}

/// One event's metrics for one flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventMetrics {
    /// The event.
    pub label: String,
    /// When, s.
    pub time_s: f64,
    /// RMSE over the [`AFTER_EVENT_S`] after it, m (`None` if the flight ended first).
    pub rmse_after_m: Option<f64>,
    /// Time until |e| is back inside the recovery band ([`RECOVERY_BAND_M`]
    /// unless set otherwise) for [`RECOVERY_HOLD_S`], s (`None`: never
    /// within the flight).
    pub recovery_s: Option<f64>,
    /// The recovery band used, m.
    pub recovery_band_m: f64,
    /// RMSE of each whole [`EVENT_WINDOW_S`] window from the event, up to
    /// [`EVENT_WINDOWS`] of them, before the next event, the next cut (a
    /// jump of the reference) and the end, m.
    pub window_rmse_m: Vec<f64>,
}

/// A mission row of `table.json` (`missions`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MissionRow {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// `ok`, or what ended the flight.
    pub status: String,
    /// RMSE over the whole flight, m.
    pub rmse_m: f64,
    /// RMSE over the second half of the planned flight, m (`None` if it ended before).
    pub second_half_rmse_m: Option<f64>,
    /// RMSE of each [`WINDOW_S`] window from the start, m.
    pub window_rmse_m: Vec<f64>,
    /// Every event.
    pub events: Vec<EventMetrics>,
    /// Σ|Δu| over the flight.
    pub effort_total: f64,
    /// Shaft energy of all rotors, ∫ power dt, Wh (every plant has it).
    pub shaft_energy_wh: f64,
    /// Energy drawn from the pack, Wh (`None` without a pack).
    pub energy_wh: Option<f64>,
    /// State of charge at the end (`None` without a pack).
    pub final_soc: Option<f64>,
    /// Fastest touchdown on the gear, m/s (`None`: no touchdown).
    pub touchdown_mps: Option<f64>,
}

/// [`super::metrics::rmse`] of the errors, `None` when there are none.
fn rmse(e: impl Iterator<Item = f64>) -> Option<f64> {
    let e: Vec<f64> = e.collect();
    (!e.is_empty()).then(|| super::metrics::rmse(&e))
}

/// The settled-step floor: a lower bound of the RMSE over the samples of
/// `f` at or after `from_s` of any controller that has settled at each
/// level of a step reference (its [`Segment`]s) before the next step (on a
/// plant climbing at most `a_up` and descending at most `a_down`, m/s²).
///
/// No controller sees a step before it comes, so after a step of height
/// `D` at `t_s` a settled vehicle has moved at most `a τ² / 2` by
/// `t_s + τ`, and `|e| ≥ |D| − a τ² / 2` until that reaches 0. The bound
/// leaves out the deceleration, the motors' lag and the overshoot, so it
/// is below what can be flown. `None` for a flight with no samples there.
pub fn settled_step_floor(steps: &[Segment], f: &Flight, from_s: f64, a_up: f64, a_down: f64) -> Option<f64> {
    let bound = |t: f64| {
        let Some(seg) = steps[..steps.partition_point(|g| g.start <= t)].last() else { return 0.0 };
        let d = seg.target - seg.from;
        let a = if d > 0.0 { a_up } else { a_down };
        let tau = t - seg.start;
        (d.abs() - 0.5 * a.max(0.0) * tau * tau).max(0.0)
    };
    rmse(f.samples.iter().filter(|s| s.t >= from_s).map(|s| bound(s.t)))
}

/// How the metrics after an event are taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AfterEvent<'a> {
    /// The recovery band, m.
    pub recovery_band_m: f64,
    /// Times where the windows after an event stop although no event
    /// happens (the reference's jumps), s.
    pub cuts: &'a [f64],
}

impl Default for AfterEvent<'_> {
    fn default() -> Self {
        Self { recovery_band_m: RECOVERY_BAND_M, cuts: &[] }
    }
}

/// The mission metrics of flight `f` of `controller` in `scenario`, planned
/// to last `duration` s, with the default [`AfterEvent`].
pub fn mission_row(scenario: &str, controller: &str, f: &Flight, events: &[Event], duration: f64) -> MissionRow {
    mission_row_with(scenario, controller, f, events, duration, AfterEvent::default())
}

/// [`mission_row`] with the metrics after each event taken as `after` says.
pub fn mission_row_with(
    scenario: &str,
    controller: &str,
    f: &Flight,
    events: &[Event],
    duration: f64,
    after: AfterEvent<'_>,
) -> MissionRow {
    let err = |lo: f64, hi: f64| f.samples.iter().filter(move |s| s.t >= lo && s.t < hi).map(|s| s.h_ref - s.h);
    let ended = f.samples.last().map_or(0.0, |s| s.t);
    let complete = !f.crashed;
    let windows = (duration / WINDOW_S).ceil() as usize;
    let window_rmse_m =
        (0..windows).map_while(|k| rmse(err(k as f64 * WINDOW_S, (k as f64 + 1.0) * WINDOW_S))).collect();
    let events = events
        .iter()
        .map(|ev| {
            let t0 = ev.time_s;
            // Whole windows before the next event (any later one: the list need
            // not be sorted), the next cut and the end of the samples.
            let next = events
                .iter()
                .map(|e| e.time_s)
                .chain(after.cuts.iter().copied())
                .filter(|&t| t > t0)
                .fold(f64::INFINITY, f64::min);
            let stop = next.min(if complete { duration.max(ended) } else { ended });
            let window_rmse_m = (0..EVENT_WINDOWS)
                .map(|k| t0 + k as f64 * EVENT_WINDOW_S)
                .take_while(|&a| a + EVENT_WINDOW_S <= stop + 1e-9)
                .filter_map(|a| rmse(err(a, a + EVENT_WINDOW_S)))
                .collect();
            let rmse_after_m =
                if complete || ended >= t0 + AFTER_EVENT_S { rmse(err(t0, t0 + AFTER_EVENT_S)) } else { None };
            // The first sample from which |e| stays inside the band for the hold time.
            let mut start: Option<f64> = None;
            let mut recovery_s = None;
            for s in f.samples.iter().filter(|s| s.t >= t0) {
                if (s.h_ref - s.h).abs() <= after.recovery_band_m {
                    let t_in = *start.get_or_insert(s.t);
                    if s.t - t_in >= RECOVERY_HOLD_S {
                        recovery_s = Some(t_in - t0);
                        break;
                    }
                } else {
                    start = None;
                }
            }
            EventMetrics {
                label: ev.label.clone(),
                time_s: t0,
                rmse_after_m,
                recovery_s,
                recovery_band_m: after.recovery_band_m,
                window_rmse_m,
            }
        })
        .collect();
    // On the ground with the reference well above: the controller could not take off or hold it up.
    let grounded =
        f.samples.iter().find(|s| s.on_ground && s.h_ref - s.h > UNPLANNED_LANDING_M).map(|s| (s.t, s.h_ref - s.h));
    let status = match (&f.diverged, f.crash_cause, f.pack_empty_at, grounded) {
        _ if f.failure.is_some() => format!("failed: {}", f.failure.as_deref().unwrap_or_default()),
        (Some(d), ..) => format!("diverged: {d}"),
        (None, Some(c), ..) => format!("crashed at {ended:.2} s: {c}"),
        (None, None, ..) if f.crashed => format!("crashed at {ended:.2} s"),
        (.., Some(t), g) if g.is_none_or(|g| t <= g.0) => format!("pack empty at {t:.1} s"),
        (.., Some((t, below))) => format!("on the ground at {t:.1} s, {below:.2} m below the reference"),
        _ => "ok".to_string(),
    };
    let last = f.samples.last();
    MissionRow {
        scenario: scenario.to_string(),
        controller: controller.to_string(),
        status,
        rmse_m: rmse(err(0.0, f64::INFINITY)).unwrap_or(0.0),
        second_half_rmse_m: if complete { rmse(err(duration / 2.0, f64::INFINITY)) } else { None },
        window_rmse_m,
        events,
        effort_total: f.samples.windows(2).map(|w| (w[1].u - w[0].u).abs()).sum(),
        // The power is held over each control sample (trapezoids would
        // need the plant's steps), in Wh.
        shaft_energy_wh: f.samples.windows(2).map(|w| w[0].power * (w[1].t - w[0].t)).sum::<f64>() / 3600.0,
        energy_wh: if f.battery { last.map(|s| s.energy_wh) } else { None },
        final_soc: if f.battery { last.map(|s| s.soc) } else { None },
        touchdown_mps: f.touchdowns.iter().map(|t| t.1).fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v)))),
    }
}

/// A metric with `digits` decimals, `—` when there is none.
pub fn opt_cell(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |x| format!("{x:.digits$}"))
}

/// A recovery time in seconds, or `not recovered`.
pub fn recovery_cell(v: Option<f64>) -> String {
    v.map_or("not recovered".into(), |x| format!("{x:.2}"))
}

/// The mission rows as Markdown: a summary table, then one table of the
/// windows and one of the events.
pub fn format_markdown(rows: &[MissionRow]) -> String {
    let mut s = String::from(
        "| scenario | controller | status | RMSE (m) | 2nd half RMSE (m) | Σ\\|Δu\\| | energy (Wh) | final SoC | touchdown (m/s) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.4} | {} | {:.2} | {} | {} | {} |",
            r.scenario,
            r.controller,
            r.status,
            r.rmse_m,
            opt_cell(r.second_half_rmse_m, 4),
            r.effort_total,
            opt_cell(r.energy_wh, 2),
            r.final_soc.map_or("—".into(), |x| format!("{:.1} %", 100.0 * x)),
            opt_cell(r.touchdown_mps, 2),
        );
    }
    let windows = rows.iter().map(|r| r.window_rmse_m.len()).max().unwrap_or(0);
    if windows > 0 {
        let _ = write!(s, "\n| scenario | controller |");
        for k in 0..windows {
            let _ = write!(s, " {}–{} s |", k as f64 * WINDOW_S, (k as f64 + 1.0) * WINDOW_S);
        }
        let _ = write!(s, "\n|---|---|{}\n", "---|".repeat(windows));
        for r in rows {
            let _ = write!(s, "| {} | {} |", r.scenario, r.controller);
            for k in 0..windows {
                let _ = write!(s, " {} |", opt_cell(r.window_rmse_m.get(k).copied(), 4));
            }
            s.push('\n');
        }
    }
    if rows.iter().any(|r| !r.events.is_empty()) {
        s.push_str(&format!(
            "\n| scenario | controller | event | at (s) | RMSE next {AFTER_EVENT_S} s (m) | recovery to ±{} cm (s) |\n|---|---|---|---|---|---|\n",
            RECOVERY_BAND_M * 100.0
        ));
        for r in rows {
            for e in &r.events {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.1} | {} | {} |",
                    r.scenario,
                    r.controller,
                    e.label,
                    e.time_s,
                    opt_cell(e.rmse_after_m, 4),
                    recovery_cell(e.recovery_s)
                );
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::Reference;
    use crate::flight::Sample;

    fn flight(errors: &[(f64, f64)]) -> Flight {
        Flight {
            samples: errors.iter().map(|&(t, e)| Sample { t, h_ref: e, ..Default::default() }).collect(),
            crashed: false,
            diverged: None,
            crash_cause: None,
            failure: None,
            battery: false,
            touchdowns: vec![(3.0, 0.4), (9.0, 0.7)],
            pack_empty_at: None,
        }
    }

    #[test]
    fn the_settled_step_floor_is_the_closed_form_and_below_the_fastest_flyable_step() {
        // One 1 m step up at 10 s, one down at 20 s, a_up 8, a_down 9.81, 10 kHz.
        let steps = Reference::Steps(vec![(0.0, 0.0), (10.0, 1.0), (20.0, 0.0)]).segments(30.0);
        let dt = 1e-4;
        let f = flight(&(0..300_000).map(|k| (k as f64 * dt, 0.0)).collect::<Vec<_>>());
        let (up, down) = (8.0, 9.81);
        // ∫ (D − a τ²/2)² dτ over [0, t1], t1 = sqrt(2D/a), is (8/15) D² t1.
        let t1 = |a: f64| (2.0_f64 / a).sqrt();
        let closed = ((8.0 / 15.0) * (t1(up) + t1(down)) / 30.0).sqrt();
        let floor = settled_step_floor(&steps, &f, 0.0, up, down).unwrap();
        assert!((floor / closed - 1.0).abs() < 1e-3, "{floor} against {closed}");
        // From 15 s only the descent counts.
        let late = settled_step_floor(&steps, &f, 15.0, up, down).unwrap();
        assert!((late / ((8.0 / 15.0) * t1(down) / 15.0).sqrt() - 1.0).abs() < 1e-3);
        // The time-optimal (bang-bang) flight of a double integrator with
        // those limits: full acceleration to half the step, full braking.
        let mut h = 0.0_f64;
        let mut v = 0.0_f64;
        let mut fastest = Vec::new();
        for k in 0..300_000 {
            let t = k as f64 * dt;
            let r = if (10.0..20.0).contains(&t) { 1.0 } else { 0.0 };
            fastest.push((t, r - h));
            let (d, a_go, a_brake) = if r > h { (r - h, up, down) } else { (h - r, down, up) };
            // Brake once the stopping distance reaches the distance left.
            let sign = (r - h).signum();
            let acc = if d < 1e-9 && v.abs() < 1e-6 {
                -v / dt
            } else if v * sign > 0.0 && v * v / (2.0 * a_brake) >= d {
                -sign * a_brake
            } else {
                sign * a_go
            };
            v += acc * dt;
            h += v * dt;
        }
        let fastest_rmse = rmse(fastest.iter().map(|p| p.1)).unwrap();
        assert!(floor < fastest_rmse, "{floor} against {fastest_rmse}");
        assert!(floor > 0.8 * fastest_rmse, "the floor is {floor}, the fastest flight {fastest_rmse}");
        // A plant that cannot climb never closes a step up.
        let stuck =
            settled_step_floor(&Reference::Steps(vec![(0.0, 0.5)]).segments(30.0), &f, 0.0, -1.0, down).unwrap();
        assert!((stuck - 0.5).abs() < 1e-12);
    }

    #[test]
    fn windows_after_an_event_stop_at_the_next_event_or_cut_and_take_whole_windows_only() {
        // |e| = 0.1 before 20 s, 0.02 after; 100 Hz for 100 s.
        let pts: Vec<(f64, f64)> = (0..10_000).map(|k| (k as f64 * 0.01, if k < 2000 { 0.1 } else { 0.02 })).collect();
        let f = flight(&pts);
        // Listed out of order on purpose: the later event bounds the earlier one's windows.
        let ev = [Event { time_s: 45.0, label: "b".into() }, Event { time_s: 10.0, label: "a".into() }];
        let r = mission_row("m", "c", &f, &ev, 100.0);
        let a = &r.events[1];
        assert_eq!(a.label, "a");
        // [10, 20), [20, 30), [30, 40); [40, 50) would cross the event at 45.
        assert_eq!(a.window_rmse_m.len(), 3);
        assert!((a.window_rmse_m[0] - 0.1).abs() < 1e-9 && (a.window_rmse_m[2] - 0.02).abs() < 1e-9);
        // From 45 to the end: five whole windows (the sixth would pass 100 s).
        assert_eq!(r.events[0].window_rmse_m.len(), 5);
        // A cut at 75 s stops them after three; the band decides the recovery.
        let cuts = [75.0];
        let tight = AfterEvent { recovery_band_m: 0.01, cuts: &cuts };
        let r = mission_row_with("m", "c", &f, &ev, 100.0, tight);
        assert_eq!(r.events[0].window_rmse_m.len(), 3);
        assert_eq!(r.events[1].recovery_s, None, "0.02 m is outside ±1 cm");
        assert_eq!(r.events[1].recovery_band_m, 0.01);
        let loose = mission_row("m", "c", &f, &ev, 100.0);
        assert!((loose.events[1].recovery_s.unwrap() - 10.0).abs() < 1e-9, "inside ±5 cm from 20 s");
    }

    #[test]
    fn shaft_energy_integrates_the_power() {
        // 100 W for 36 s is 1 Wh.
        let samples = (0..=3600).map(|k| Sample { t: k as f64 * 0.01, power: 100.0, ..Default::default() }).collect();
        let f = Flight { samples, ..flight(&[]) };
        assert!((mission_row("m", "c", &f, &[], 36.0).shaft_energy_wh - 1.0).abs() < 1e-9);
    }

    #[test]
    fn recovery_is_the_start_of_the_first_stay_inside_the_band() {
        // 0.1 m off until 2.5 s, a blip back in at 1.0 s, then inside from 2.5 s.
        let pts: Vec<(f64, f64)> = (0..600)
            .map(|k| {
                let t = k as f64 * 0.01;
                (t, if t < 2.5 && !(1.0..1.2).contains(&t) { 0.1 } else { 0.01 })
            })
            .collect();
        let f = flight(&pts);
        let ev = [Event { time_s: 0.5, label: "payload".into() }];
        let r = mission_row("m", "c", &f, &ev, 6.0);
        assert!((r.events[0].recovery_s.unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(r.touchdown_mps, Some(0.7));
        assert_eq!(r.window_rmse_m.len(), 1);
        let never = mission_row("m", "c", &flight(&[(0.0, 1.0), (5.0, 1.0)]), &ev, 6.0);
        assert_eq!(never.events[0].recovery_s, None);
    }
}
