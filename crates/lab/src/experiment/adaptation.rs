//! The learning benchmark (`hexafly reproduce`, `table.json`'s
//! `adaptation`): long flights with events where a controller has to learn
//! (a missing trim, a payload picked up and dropped, a plant heavier than
//! it was told, rotors degrading, noisy sensors, and the missions on the
//! realistic plant), flown by the G-controller, its rule-base-off and
//! one-rule variants and the baselines, each with its one default
//! parameter set. Metrics are the missions' (`docs/metrics.md`).

use super::scenario::Scenario;
use crate::common::{controller, ControllerKind, LabError, Reference};
use crate::flight::{fly, mission_row_with, settled_step_floor, AfterEvent, Event, Flight, MissionRow};
use crate::output::{Adaptation, AdaptationFlight, AdaptationSummary, Versus, RISE_TOLERANCE_M};
use hexafly_control::{Controller, GController, GControllerParams};
use rayon::prelude::*;
use std::path::Path;

/// The flights, embedded from `scenarios/` (name, text).
pub const FLIGHTS: [(&str, &str); 9] = [
    ("long-trim-absent", include_str!("../../../../scenarios/long-trim-absent.toml")),
    ("long-payload", include_str!("../../../../scenarios/long-payload.toml")),
    ("long-mismatch", include_str!("../../../../scenarios/long-mismatch.toml")),
    ("long-rotor", include_str!("../../../../scenarios/long-rotor.toml")),
    ("long-noise", include_str!("../../../../scenarios/long-noise.toml")),
    ("mission-full", include_str!("../../../../scenarios/mission-full.toml")),
    ("mission-hover-steps", include_str!("../../../../scenarios/mission-hover-steps.toml")),
    ("mission-rotor-fault", include_str!("../../../../scenarios/mission-rotor-fault.toml")),
    ("mission-noisy-sensors", include_str!("../../../../scenarios/mission-noisy-sensors.toml")),
];

/// The recovery band of the adaptation flights, m: tighter than the
/// missions' 5 cm, which most controllers never leave after a payload.
pub const RECOVERY_BAND_M: f64 = 0.01;

/// The times where reference `r` jumps within `duration` (steps and square
/// waves): the windows after an event stop there, since a window holding
/// a step's transient measures the step, not the recovery.
pub fn jumps(r: &Reference, duration: f64) -> Vec<f64> {
    match r {
        Reference::Steps(s) => s.iter().map(|p| p.0).filter(|&t| t > 0.0 && t < duration).collect(),
        Reference::Square { freq, .. } if *freq > 0.0 => {
            let half = 0.5 / freq;
            (1..).map(|k| k as f64 * half).take_while(|&t| t < duration).take(100_000).collect()
        }
        _ => Vec::new(),
    }
}

/// The rule-base-off variant of the ablation.
pub const RULE_BASE_OFF: &str = "rule-base-off";
/// The one-rule variant (R_max = 1).
pub const ONE_RULE: &str = "one-rule";

/// The controllers, in table order: the G-controller, its two variants,
/// and the baselines that fly with a feed-forward and feedback, each
/// autopilot with its shipped defaults and with the gains of the shared
/// search (the `constant` collective and the paper-matched PID are left out).
pub const CONTROLLERS: [&str; 8] =
    ["g-controller", RULE_BASE_OFF, ONE_RULE, "pid-tuned", "px4", PX4_CONFIGURED, "ardupilot", ARDUPILOT_CONFIGURED];

/// The baselines of [`CONTROLLERS`]: all but the G-controller and its two
/// variants.
fn baselines() -> &'static [&'static str] {
    &CONTROLLERS[3..]
}

/// PX4 set up as a careful user does: the gains `hexafly tune px4` finds,
/// and the battery thrust scale on for the realistic plant's 6S pack
/// (`MC_BAT_SCALE_EN` = 1, `BAT1_N_CELLS` = 6).
pub const PX4_CONFIGURED: &str = "px4-configured";
/// ArduPilot set up as a careful user does: the gains `hexafly tune
/// ardupilot` finds, and voltage compensation for the 6S pack
/// (`MOT_BAT_VOLT_MAX` = 4.2 V × 6, `MOT_BAT_VOLT_MIN` = 3.3 V × 6, as
/// Mission Planner's initial-parameter setup writes them).
pub const ARDUPILOT_CONFIGURED: &str = "ardupilot-configured";

/// Cells of the realistic preset's pack, as the configured autopilots are told.
const PACK_CELLS: u32 = 6;

/// Build controller `name` told hover collective `u_ff`.
fn build(name: &str, u_ff: f64) -> Result<Box<dyn Controller + Send>, LabError> {
    let bad = |e: hexafly_control::ControlError| LabError::Invalid(format!("{name}: {e}"));
    let g = |p: GControllerParams| -> Result<Box<dyn Controller + Send>, LabError> {
        Ok(Box::new(GController::<f64>::new(p, u_ff).map_err(bad)?))
    };
    match name {
        RULE_BASE_OFF => g(GControllerParams::rule_base_off()),
        ONE_RULE => {
            let mut p = GControllerParams::default();
            p.rules.r_max = 1;
            g(p)
        }
        PX4_CONFIGURED => {
            let p = hexafly_control::Px4Params {
                bat_scale_en: true,
                bat_n_cells: PACK_CELLS,
                ..hexafly_control::Px4Params::searched()
            };
            Ok(Box::new(hexafly_control::Px4Altitude::new(p, u_ff).map_err(bad)?))
        }
        ARDUPILOT_CONFIGURED => {
            let cells = PACK_CELLS as f64;
            let p = hexafly_control::ArduPilotParams {
                bat_volt_max: 4.2 * cells,
                bat_volt_min: 3.3 * cells,
                ..hexafly_control::ArduPilotParams::searched()
            };
            Ok(Box::new(hexafly_control::ArduPilotAltitude::new(p, u_ff).map_err(bad)?))
        }
        _ => {
            let kind: ControllerKind = name.parse().map_err(|e| LabError::Invalid(format!("{name}: {e}")))?;
            controller(kind, u_ff)
        }
    }
}

/// The scenarios of [`FLIGHTS`], checked.
pub fn scenarios() -> Result<Vec<Scenario>, LabError> {
    FLIGHTS
        .iter()
        .map(|(name, text)| Scenario::parse_str(text, &Path::new("scenarios").join(format!("{name}.toml"))))
        .collect()
}

/// The events a flight is measured after: the scenario's own, or its start
/// when it has none (the trim, mismatch or noise is there from t = 0).
pub fn events(scn: &Scenario) -> Vec<Event> {
    let ev = scn.events();
    if ev.is_empty() {
        vec![Event { time_s: 0.0, label: "start".into() }]
    } else {
        ev
    }
}

/// The benchmark's metrics of flight `f` of `controller` on `scn`: windows
/// after each of its [`events`] cut at the reference's [`jumps`], recovery
/// to ±[`RECOVERY_BAND_M`].
pub fn measure(scn: &Scenario, controller: &str, f: &Flight) -> MissionRow {
    let cuts = jumps(&scn.reference, scn.config.duration);
    let after = AfterEvent { recovery_band_m: RECOVERY_BAND_M, cuts: &cuts };
    mission_row_with(&scn.name, controller, f, &events(scn), scn.config.duration, after)
}

/// The settled-step floor of `scn`'s second half ([`settled_step_floor`]),
/// over the sample times of `f`, for a step reference on no wind: the flown
/// plant's [climb bound](hexafly_sim::PlantModel::max_climb_acceleration)
/// at the lowest level the reference asks for, and gravity down. `None`
/// for any other flight.
pub fn floor(scn: &Scenario, f: &Flight) -> Option<f64> {
    let Reference::Steps(_) = &scn.reference else { return None };
    let calm = scn.turbulence == hexafly_sim::Turbulence::None && scn.wind_mean == [0.0; 3] && scn.gusts.is_empty();
    if !calm {
        return None;
    }
    let model = scn.flown.plant.clone().check().ok()?;
    let steps = scn.reference.segments(scn.config.duration);
    let lowest = steps.iter().map(|g| g.target).fold(0.0, f64::min);
    let a_up = model.max_climb_acceleration(model.params().mass, scn.config.start_altitude + lowest);
    settled_step_floor(&steps, f, scn.config.duration / 2.0, a_up, model.params().gravity)
}

/// Fly every controller on every flight (in parallel; the result does not
/// depend on the thread count) and summarise.
pub fn run() -> Result<Adaptation, LabError> {
    let scns = scenarios()?;
    let jobs: Vec<(usize, usize)> = (0..scns.len()).flat_map(|f| (0..CONTROLLERS.len()).map(move |c| (f, c))).collect();
    // Each flight's floor comes with its first controller's flight (its
    // sample times; a flight cut short has none there to bound).
    let flown: Result<Vec<(MissionRow, Option<f64>)>, LabError> = jobs
        .par_iter()
        .map(|&(fi, ci)| {
            let scn = &scns[fi];
            let name = CONTROLLERS[ci];
            let mut c = build(name, scn.feed_forward())?;
            let f = fly(&scn.flown, &scn.config, &scn.reference, c.as_mut(), &mut scn.environment(), &mut [])
                .map_err(|e| LabError::Invalid(format!("{}: {name}: the flight failed: {e}", scn.name)))?;
            let floor = if ci == 0 && !f.crashed { floor(scn, &f) } else { None };
            Ok((measure(scn, name, &f), floor))
        })
        .collect();
    let flown = flown?;
    let floors: Vec<Option<f64>> = flown.chunks(CONTROLLERS.len()).map(|c| c[0].1).collect();
    let rows: Vec<MissionRow> = flown.into_iter().map(|(r, _)| r).collect();
    let flights = scns
        .iter()
        .zip(floors)
        .map(|(s, floor)| AdaptationFlight {
            name: s.name.clone(),
            file: format!("scenarios/{}.toml", s.name),
            realistic: s.flown.plant.battery_on(),
            duration_s: s.config.duration,
            settled_step_floor_m: floor,
        })
        .collect::<Vec<_>>();
    let summary = summarise(&scns, &flights, &rows);
    Ok(Adaptation { flights, controllers: CONTROLLERS.iter().map(|s| s.to_string()).collect(), rows, summary })
}

/// The summary of `rows` (every controller of [`CONTROLLERS`] on every one
/// of `scns`, whose floors `flights` holds).
pub fn summarise(scns: &[Scenario], flights: &[AdaptationFlight], rows: &[MissionRow]) -> AdaptationSummary {
    let g = CONTROLLERS[0];
    let find = |f: &str, c: &str| rows.iter().find(|r| r.scenario == f && r.controller == c);
    // A flight counts only if it is completed: not crashed, not on the
    // ground below the reference, not out of charge.
    let half = |f: &str, c: &str| find(f, c).filter(|r| r.status == "ok").and_then(|r| r.second_half_rmse_m);
    let ratio = |f: &str, other: &str| Some(half(f, g)? / half(f, other)?);
    let names: Vec<&str> = scns.iter().map(|s| s.name.as_str()).collect();
    let versus = CONTROLLERS[1..]
        .iter()
        .map(|&other| {
            let not_won: Vec<String> = names
                .iter()
                .filter(|f| match (half(f, g), half(f, other)) {
                    (Some(a), Some(b)) => a >= b,
                    (Some(_), None) => false,
                    _ => true,
                })
                .map(|f| f.to_string())
                .collect();
            Versus { other: other.to_string(), won: names.len() - not_won.len(), flights: names.len(), not_won }
        })
        .collect();
    let g_fails_where_others_fly = names
        .iter()
        .filter(|f| half(f, g).is_none() && CONTROLLERS[1..].iter().any(|c| half(f, c).is_some()))
        .map(|f| f.to_string())
        .collect();
    let (mut shortest, mut events, mut falling, mut windowed) = (0, 0, 0, 0);
    let mut shortest_baselines = 0;
    for f in &names {
        let Some(gr) = find(f, g) else { continue };
        for (k, e) in gr.events.iter().enumerate() {
            events += 1;
            let best = |among: &[&str]| {
                among.iter().filter_map(|c| find(f, c)?.events.get(k)?.recovery_s).fold(f64::INFINITY, f64::min)
            };
            if e.recovery_s.is_some_and(|t| t <= best(&CONTROLLERS[1..])) {
                shortest += 1;
            }
            if e.recovery_s.is_some_and(|t| t <= best(baselines())) {
                shortest_baselines += 1;
            }
            if e.window_rmse_m.len() >= 2 {
                windowed += 1;
                if e.window_rmse_m.windows(2).all(|w| w[1] <= w[0] + RISE_TOLERANCE_M) {
                    falling += 1;
                }
            }
        }
    }
    // Halving the rule-base-off variant's error needs a second half below
    // its half, which no controller flies where the floor is above it.
    let halving_unreachable = flights
        .iter()
        .filter(
            |f| matches!((f.settled_step_floor_m, half(&f.name, RULE_BASE_OFF)), (Some(fl), Some(r)) if fl > 0.5 * r),
        )
        .map(|f| f.name.clone())
        .collect();
    AdaptationSummary {
        halving_unreachable,
        g_over_rule_base_off: names.iter().map(|f| (f.to_string(), ratio(f, RULE_BASE_OFF))).collect(),
        g_over_one_rule: names.iter().map(|f| (f.to_string(), ratio(f, ONE_RULE))).collect(),
        versus,
        g_fails_where_others_fly,
        shortest_recovery: (shortest, events),
        shortest_recovery_baselines: (shortest_baselines, events),
        falling_after_events: (falling, windowed),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::EventMetrics;

    fn row(flight: &str, c: &str, status: &str, half: f64, events: &[(Option<f64>, &[f64])]) -> MissionRow {
        MissionRow {
            scenario: flight.into(),
            controller: c.into(),
            status: status.into(),
            rmse_m: half,
            second_half_rmse_m: Some(half),
            window_rmse_m: vec![],
            events: events
                .iter()
                .map(|(rec, w)| EventMetrics {
                    label: "e".into(),
                    time_s: 1.0,
                    rmse_after_m: None,
                    recovery_s: *rec,
                    recovery_band_m: RECOVERY_BAND_M,
                    window_rmse_m: w.to_vec(),
                })
                .collect(),
            effort_total: 0.0,
            shaft_energy_wh: 0.0,
            energy_wh: None,
            final_soc: None,
            touchdown_mps: None,
        }
    }

    #[test]
    fn the_summary_counts_wins_failures_recoveries_and_falling_windows() {
        let scns: Vec<Scenario> = scenarios().unwrap().into_iter().take(2).collect();
        let (a, b) = (scns[0].name.clone(), scns[1].name.clone());
        let mut rows = Vec::new();
        // Flight a: G 0.01 and the fastest recovery of the baselines (a tie
        // with px4), its one-rule variant faster still, its windows falling.
        // Flight b: G not completed, ardupilot completed.
        for (i, c) in CONTROLLERS.iter().enumerate() {
            let half = 0.02 + 0.001 * i as f64;
            let g = i == 0;
            let rec = match *c {
                _ if g => Some(1.0),
                "px4" => Some(1.0),
                ONE_RULE => Some(0.5),
                _ => Some(2.0),
            };
            let w: &[f64] = if g { &[0.05, 0.02, 0.0205] } else { &[0.05, 0.06] };
            rows.push(row(&a, c, "ok", if g { 0.01 } else { half }, &[(rec, w)]));
            let status = if g || *c != "ardupilot" { "pack empty at 3.0 s" } else { "ok" };
            rows.push(row(&b, c, status, half, &[(None, &[0.1])]));
        }
        // a's floor is above half of rule-base-off's 0.021; b has none.
        let flights: Vec<AdaptationFlight> = [(a.clone(), Some(0.0106)), (b.clone(), None)]
            .into_iter()
            .map(|(name, floor)| AdaptationFlight {
                name,
                file: String::new(),
                realistic: false,
                duration_s: 1.0,
                settled_step_floor_m: floor,
            })
            .collect();
        let s = summarise(&scns, &flights, &rows);
        assert_eq!(s.halving_unreachable, vec![a.clone()]);
        assert_eq!(s.g_over_rule_base_off[0], (a.clone(), Some(0.01 / 0.021)));
        assert_eq!(s.g_over_rule_base_off[1], (b.clone(), None));
        let ard = s.versus.iter().find(|v| v.other == "ardupilot").unwrap();
        assert_eq!((ard.won, ard.flights, ard.not_won.clone()), (1, 2, vec![b.clone()]));
        // Neither completes b: not a win for the G-controller either.
        let px4 = s.versus.iter().find(|v| v.other == "px4").unwrap();
        assert_eq!(px4.won, 1);
        assert_eq!(s.g_fails_where_others_fly, vec![b]);
        assert_eq!(s.shortest_recovery, (0, 2), "one-rule is faster on a; on b nobody recovers");
        assert_eq!(s.shortest_recovery_baselines, (1, 2), "the tie with px4 counts; a recovery never made does not");
        assert_eq!(s.falling_after_events, (1, 1), "0.0205 after 0.02 is within the 1 mm tolerance");
    }

    #[test]
    fn the_configured_autopilots_are_told_the_realistic_packs_cell_count() {
        assert_eq!(PACK_CELLS, hexafly_sim::PlantParams::default().battery.cells);
    }

    #[test]
    fn jumps_are_the_steps_and_square_edges_inside_the_flight() {
        assert_eq!(jumps(&Reference::Steps(vec![(0.0, 0.0), (30.0, 1.0), (200.0, 0.0)]), 120.0), vec![30.0]);
        assert_eq!(jumps(&Reference::Square { amplitude: 1.0, freq: 0.1 }, 16.0), vec![5.0, 10.0, 15.0]);
        assert!(jumps(&Reference::Sine { amplitude: 1.0, freq: 0.1 }, 100.0).is_empty());
    }

    #[test]
    fn every_flight_is_long_and_every_controller_builds() {
        for s in scenarios().unwrap() {
            assert!(s.config.duration >= 120.0, "{}: {} s", s.name, s.config.duration);
            assert!(!events(&s).is_empty());
        }
        for c in CONTROLLERS {
            build(c, 0.4).unwrap();
        }
    }
}
