//! Every controller flies every reference; the G-controller's invariants
//! hold at every step; a flight is bit-identical when run twice.

use hexafly_control::{Controller, GController, GControllerParams, Measurement, Telemetry};
use hexafly_lab::common::{ControllerKind, Reference, PAPER_REFERENCES as REFERENCES};
use hexafly_lab::experiment::reproduce::fly_cell;
use hexafly_lab::flight::{fly, FlightConfig, Nominal};
use hexafly_lab::output::{score, Table};

const CONTROLLERS: [ControllerKind; 4] = ControllerKind::PAPER_TABLE;
use hexafly_sim::{Vehicle, VehicleParams};

#[test]
fn every_controller_flies_every_reference() {
    for r in REFERENCES {
        for c in CONTROLLERS {
            let (row, f) = fly_cell(r, c).unwrap();
            assert_eq!(row.status, hexafly_lab::common::FlightStatus::Ok, "{r}/{c} crashed");
            assert_eq!(f.samples.len(), 2000);
            // The slow pid-paper lags the 2 m sine by up to ~2.6 m; the
            // others stay within a metre.
            let bound = if c == ControllerKind::PidPaper { 3.0 } else { 1.05 };
            assert!(row.max_abs_error_m < bound, "{r}/{c}: worst |e| = {}", row.max_abs_error_m);
            assert!(row.rmse_m.is_finite() && row.energy_j > 0.0);
        }
    }
}

/// Delegates to the G-controller and checks its invariants after every step.
struct Checked {
    inner: GController,
    r_max: usize,
    peak: usize,
    first_rules: Option<usize>,
}

impl Controller for Checked {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn reset(&mut self) {
        self.inner.reset()
    }
    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
        if self.first_rules.is_none() {
            self.first_rules = Some(self.inner.rule_base().len());
        }
        let t = self.inner.step(h_ref, h_ref_dot, m, dt);
        let rb = self.inner.rule_base();
        assert!(rb.len() <= self.r_max);
        self.peak = self.peak.max(rb.len());
        assert!(self.inner.invariants_hold(), "G symmetric, ω finite");
        let s = rb.learner();
        let n = s.dim();
        let g = nalgebra::DMatrix::from_fn(n, n, |i, j| s.g(i, j));
        assert!(g.cholesky().is_some(), "G positive definite");
        assert!(t.u.is_finite() && (0.0..=1.0).contains(&t.u));
        t
    }
}

#[test]
fn g_controller_rule_base_starts_empty_grows_and_stays_bounded() {
    let vp = VehicleParams::default();
    let u_ff = Vehicle::new(vp.clone(), 10.0).unwrap().nominal_hover_collective();
    let mut grew_somewhere = false;
    for r in REFERENCES {
        let inner = GController::<f64>::new(GControllerParams::default(), u_ff).unwrap();
        assert_eq!(inner.rule_base().len(), 0, "empty at t = 0");
        let r_max = GControllerParams::default().rules.r_max;
        let mut c = Checked { inner, r_max, peak: 0, first_rules: None };
        let f =
            fly(&vp, &FlightConfig::default(), &Reference::paper(r).unwrap(), &mut c, &mut Nominal, &mut []).unwrap();
        assert!(!f.crashed);
        assert_eq!(c.first_rules, Some(0));
        assert!(c.peak >= 1 && c.peak <= r_max, "{r}: peak {}", c.peak);
        grew_somewhere |= c.peak > 1;
    }
    assert!(grew_somewhere, "the rule base adds rules beyond the first on some reference");
}

#[test]
fn a_flight_is_bit_identical_when_run_twice() {
    for c in CONTROLLERS {
        let (_, a) = fly_cell("step", c).unwrap();
        let (_, b) = fly_cell("step", c).unwrap();
        assert_eq!(a.samples.len(), b.samples.len());
        for (x, y) in a.samples.iter().zip(&b.samples) {
            assert_eq!(x.h.to_bits(), y.h.to_bits(), "{c} at t = {}", x.t);
            assert_eq!(x.u.to_bits(), y.u.to_bits());
        }
    }
}

#[test]
fn g_controller_beats_pid_paper_in_all_twelve_cells() {
    // The paper's claim: lower RMSE, rise time and settling time on all
    // four references (a settling time beats one that does not exist).
    let mut rows = Vec::new();
    for r in REFERENCES {
        rows.push(fly_cell(r, ControllerKind::GController).unwrap().0);
        rows.push(fly_cell(r, ControllerKind::PidPaper).unwrap().0);
    }
    let table = Table::new(rows);
    let (won, cells, missed) = score(&table, "pid-paper");
    assert_eq!(cells, 12);
    assert_eq!(won, 12, "not better: {missed:?}");
}

#[test]
fn g_controller_in_f32_flies_like_f64() {
    let vp = VehicleParams::default();
    let u_ff = Vehicle::new(vp.clone(), 10.0).unwrap().nominal_hover_collective();
    for r in REFERENCES {
        let reference = Reference::paper(r).unwrap();
        let mut c64 = GController::<f64>::new(GControllerParams::default(), u_ff).unwrap();
        let mut c32 = GController::<f32>::new(GControllerParams::default(), u_ff).unwrap();
        let f64_ = fly(&vp, &FlightConfig::default(), &reference, &mut c64, &mut Nominal, &mut []).unwrap();
        let f32_ = fly(&vp, &FlightConfig::default(), &reference, &mut c32, &mut Nominal, &mut []).unwrap();
        let rmse = |f: &hexafly_lab::flight::Flight| {
            (f.samples.iter().map(|s| (s.h_ref - s.h).powi(2)).sum::<f64>() / f.samples.len() as f64).sqrt()
        };
        let worst_gap = f64_.samples.iter().zip(&f32_.samples).map(|(a, b)| (a.h - b.h).abs()).fold(0.0, f64::max);
        println!("{r}: RMSE f64 {:.4}, f32 {:.4}, largest altitude gap {worst_gap:.4} m", rmse(&f64_), rmse(&f32_));
        assert!(!f32_.crashed);
        assert!((rmse(&f32_) - rmse(&f64_)).abs() < 0.01, "{r}");
        assert!(worst_gap < 0.05, "{r}: f32 and f64 flights differ by {worst_gap} m");
    }
}

/// Generalisation (issue 11): steps from 0.25 m to 3 m up and down, a
/// sequence of steps and a chirp, none of them in the search. Each flight:
/// no crash, overshoot ≤ 20 % on every step, no sustained oscillation (the
/// last 3 s of every step segment inside a 5 % band), the rule base
/// bounded by R_max.
#[test]
fn g_controller_generalises_to_references_it_was_not_tuned_on() {
    let vp = VehicleParams::default();
    let u_ff = Vehicle::new(vp.clone(), 10.0).unwrap().nominal_hover_collective();
    let r_max = GControllerParams::default().rules.r_max;
    let mut cases: Vec<(String, Reference, f64)> = Vec::new();
    for a in [0.25, 0.5, 1.5, 3.0] {
        for sign in [1.0, -1.0] {
            cases.push((format!("step {}", sign * a), Reference::Steps(vec![(0.0, sign * a)]), 12.0));
        }
    }
    cases.push(("sequence".into(), Reference::Steps(vec![(0.0, 0.5), (7.0, 1.5), (14.0, -1.0)]), 21.0));
    cases.push(("chirp".into(), Reference::Chirp { amplitude: 1.0, f0: 0.05, f1: 0.4, duration: 30.0 }, 30.0));
    for (name, r, duration) in cases {
        let cfg = FlightConfig { duration, ..FlightConfig::default() };
        let mut c = GController::<f64>::new(GControllerParams::default(), u_ff).unwrap();
        let f = fly(&vp, &cfg, &r, &mut c, &mut Nominal, &mut []).unwrap();
        assert!(!f.crashed && f.diverged.is_none(), "{name}: crashed");
        assert!(f.samples.iter().all(|s| s.rules <= r_max), "{name}: R > R_max");
        let row = hexafly_lab::flight::row(&name, "g-controller", &r, &f, &cfg);
        if let Reference::Steps(_) = r {
            for seg in &row.segments {
                assert!(seg.overshoot_pct <= 20.0, "{name}: overshoot {} %", seg.overshoot_pct);
            }
            for s in r.segments(duration) {
                let band = 0.05 * (s.target - s.from).abs();
                let tail: Vec<f64> = f
                    .samples
                    .iter()
                    .filter(|x| x.t >= s.end - 3.0 && x.t < s.end)
                    .map(|x| (x.h - s.target).abs())
                    .collect();
                let worst = tail.iter().fold(0.0f64, |m, &x| m.max(x));
                assert!(worst <= band, "{name}: |e| = {worst} m in the last 3 s of a segment (band {band} m)");
            }
        } else {
            assert!(row.rmse_m < 0.1, "{name}: RMSE {}", row.rmse_m);
        }
    }
}

/// The command's parts add up: `u = clip(u_ff + u_arc + u_robust + u_fuzzy)`,
/// and on the payload flight the rule base, not the sliding term, ends up
/// holding the extra collective (issue 11).
#[test]
fn the_rule_base_holds_the_payload_trim_and_the_split_adds_up() {
    let curves = hexafly_lab::experiment::ablation::learning().unwrap();
    let g = curves.iter().find(|c| c.flight == "payload-40s" && c.controller == "g-controller").unwrap();
    assert!(g.fuzzy_holds > 0.1, "rule base holds {}", g.fuzzy_holds);
    assert!(g.feedback_holds.abs() < 0.1 * g.fuzzy_holds, "feedback holds {}", g.feedback_holds);
    let (_, f) = hexafly_lab::experiment::reproduce::fly_cell("sine", ControllerKind::GController).unwrap();
    for s in &f.samples {
        let sum = (s.u_ff + s.u_arc + s.u_robust + s.u_fuzzy).clamp(0.0, 1.0);
        assert!((sum - s.u).abs() < 1e-12, "t = {}: parts {sum}, u {}", s.t, s.u);
    }
    let share = hexafly_lab::flight::fuzzy_share(&f).unwrap();
    assert!(share >= 0.6, "rule-base share on the sine {share}");
}

/// The ablation's trim oracle bounds what learning the trim can give: it
/// equals the rule-base-off controller it wraps where the feed-forward is
/// right, it helps on the step flights where it is wrong (on the
/// model-free sine the too-high 0.6 happens to help the climb from rest),
/// and the G-controller's gain over the uncapped rule-base-off variant
/// stays within ±5 % (on these 20 s flights the first step responses
/// dominate: docs/results.md, "Ablation"). The oracle bounds what a
/// learned trim gives the rule-base-off controller, not the G-controller,
/// whose searched feedback gains differ and whose rules also learn the
/// moving references' feed-forward.
#[test]
fn the_trim_oracle_bounds_the_rule_base_gain() {
    let a = hexafly_lab::experiment::ablation::run().unwrap();
    let rmse = |v: &str, f: &str| a.rows.iter().find(|r| r.variant == v && r.flight == f).unwrap().rmse_m;
    for f in ["model-free-steps", "model-free-payload", "payload"] {
        assert!(rmse("oracle-trim", f) < rmse("rule-base-off", f), "{f}: the oracle helps");
    }
    for f in ["constant", "step", "sine", "triangle"] {
        // The nominal references: the oracle is told what everyone is told.
        assert_eq!(rmse("oracle-trim", f), rmse("rule-base-off", f), "{f}");
    }
    assert!(a.oracle_trim_gain > 0.0 && a.oracle_trim_gain < 0.15, "oracle gain {}", a.oracle_trim_gain);
    assert!(a.gain_over_rule_base_off.abs() < 0.05, "gain {}", a.gain_over_rule_base_off);
    // Issue 11's share, its sums taken over those flights together.
    assert!(a.pooled_share >= 0.6, "pooled rule-base share {}", a.pooled_share);
}

/// The one flight loop, as a reinforcement-learning task sees it: the
/// documented reward, truncation at the horizon, the crash penalty, nothing
/// moving after the end, and a reset that replays the same flight.
#[test]
fn the_stepper_scores_truncates_terminates_and_resets() {
    use hexafly_lab::experiment::scenario::Scenario;
    use hexafly_lab::flight::{Outcome, Stepper, TrackingReward};
    let vp = VehicleParams::default();
    let cfg = FlightConfig { duration: 2.0, ..FlightConfig::default() };
    let level = Reference::Constant { level: 0.0 };
    let mut st = Stepper::new(&vp, &cfg, level.clone(), Nominal, TrackingReward::default()).unwrap();
    let hover = st.last_command();
    assert_eq!(st.horizon(), 200);
    let mut steps = 0;
    loop {
        let s = st.step(hover).unwrap();
        steps += 1;
        let x = st.sense();
        // −(e² + 0.1 Δu²) with Δu = 0: the error after the period, squared.
        assert_eq!(s.reward, -((x.h_ref - x.h).powi(2)));
        if s.truncated {
            assert_eq!(s.outcome, Outcome::Flying);
            break;
        }
    }
    assert_eq!(steps, 200);
    assert!(st.done());
    assert_eq!(st.step(0.9).unwrap().reward, 0.0, "nothing moves after the end");

    // A motor cut falls to the ground: one terminating period with the penalty.
    let mut st = Stepper::new(&vp, &FlightConfig::default(), level, Nominal, TrackingReward::default()).unwrap();
    let last = loop {
        let s = st.step(0.0).unwrap();
        if s.terminated() || s.truncated {
            break s;
        }
    };
    assert_eq!(last.outcome, Outcome::Crashed);
    assert_eq!(last.reward, -100.0);
    let after = st.step(0.5).unwrap();
    assert!(after.terminated() && !after.truncated && after.reward == 0.0);

    // Reset with a fresh environment replays the noisy flight bit for bit.
    let scn = Scenario::parse_str(
        "duration = 3.0\n[reference]\nkind = \"sine\"\namplitude = 1.0\nfreq = 0.3\n[wind]\nturbulence = \"moderate\"\n[sensors.altitude]\nnoise = 0.05\n",
        std::path::Path::new("inline.toml"),
    )
    .unwrap();
    let mut st = Stepper::new(&scn.flown, &scn.config, scn.reference.clone(), scn.environment(), ()).unwrap();
    let run = |st: &mut Stepper<_, ()>| {
        let mut trace = Vec::new();
        while !st.done() {
            let x = st.sense();
            trace.push((x.h.to_bits(), x.measurement.h.to_bits()));
            st.step(0.5 + 0.2 * (x.h_ref - x.measurement.h)).unwrap();
        }
        trace
    };
    let first = run(&mut st);
    st.reset(scn.environment());
    assert_eq!(run(&mut st), first);
}

/// On the landing gear, altitudes start at 0 (the reference point's resting
/// height), in the flight loop and so in the Gymnasium task.
#[test]
fn a_flight_from_the_gear_starts_at_zero() {
    use hexafly_lab::flight::Stepper;
    let mut vp = VehicleParams::default();
    vp.plant.ground.contact = Some(true);
    let cfg = FlightConfig { start_altitude: 0.0, ..FlightConfig::default() };
    let mut st = Stepper::new(&vp, &cfg, Reference::Constant { level: 1.0 }, Nominal, ()).unwrap();
    let x = st.sense();
    assert_eq!(x.h, 0.0);
    assert!(st.vehicle().plant().in_contact());
}

#[test]
fn a_leading_hold_at_the_start_level_is_not_the_step_the_row_measures() {
    // Hold 0 m for 1 s, then a 1 m step: the row's rise and settling are
    // the step's, not the hold's (which has nothing to rise to).
    let config = FlightConfig { duration: 8.0, ..FlightConfig::default() };
    let held = Reference::Steps(vec![(0.0, 0.0), (1.0, 1.0)]);
    let plain = Reference::Steps(vec![(0.0, 1.0)]);
    let u_ff = hexafly_lab::flight::nominal_hover().unwrap();
    let row_of = |r: &Reference| {
        let mut c = hexafly_lab::common::controller(ControllerKind::PidTuned, u_ff).unwrap();
        let f = fly(&VehicleParams::default(), &config, r, c.as_mut(), &mut Nominal, &mut []).unwrap();
        hexafly_lab::flight::row("r", "pid-tuned", r, &f, &config)
    };
    let (a, b) = (row_of(&held), row_of(&plain));
    let rise = a.rise_time_s.expect("the step after the hold rises");
    assert!((rise - b.rise_time_s.unwrap()).abs() < 0.05, "{rise} vs {:?}", b.rise_time_s);
    assert!(a.settling_time_s.unwrap() > 0.1, "{:?}", a.settling_time_s);
    assert_eq!(a.segments.len(), 2, "the hold is still its own segment in the list");
}

/// The consequents learn from the conventional term as applied, not from
/// the raw σ: on a 3 m step (out of every search) the raw σ, some 20 times
/// the saturation, winds the rule base up and the step overshoots more.
#[test]
fn learning_from_the_applied_conventional_term_keeps_a_large_step_from_winding_up() {
    let vp = VehicleParams::default();
    let u_ff = Vehicle::new(vp.clone(), 10.0).unwrap().nominal_hover_collective();
    let r = Reference::Steps(vec![(0.0, 3.0)]);
    let cfg = FlightConfig { duration: 12.0, ..FlightConfig::default() };
    let overshoot = |learn_saturated: bool| {
        let p = GControllerParams { learn_saturated, ..GControllerParams::default() };
        let mut c = GController::<f64>::new(p, u_ff).unwrap();
        let f = fly(&vp, &cfg, &r, &mut c, &mut Nominal, &mut []).unwrap();
        hexafly_lab::flight::row("step 3", "g", &r, &f, &cfg).segments[0].overshoot_pct
    };
    let (applied, raw) = (overshoot(true), overshoot(false));
    assert!(applied < 15.0, "applied: {applied} %");
    assert!(raw > applied + 5.0, "raw σ {raw} %, applied {applied} %");
}

/// The global trim: a trim is global, but each rule's constant term
/// learns only while its rule fires. With a 1 kg payload picked up and
/// dropped on a 0.5 m, 0.2 Hz sine (long-payload) and on the realistic
/// plant's full mission (payload, battery, ground), sixteen rules with the
/// trim hold the reference more closely over the second half than without
/// it, and after each payload event on the sine are back inside ±1 cm
/// sooner.
#[test]
fn a_global_trim_relearns_a_changed_trim_faster_than_the_rules_alone() {
    use hexafly_lab::experiment::{adaptation, scenario::Scenario};
    for file in ["long-payload", "mission-full"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{file}.toml"));
        let scn = Scenario::load(&path).unwrap();
        let metrics = |global_trim: bool| {
            let p = GControllerParams { global_trim, ..GControllerParams::default() };
            let mut c = GController::<f64>::new(p, scn.feed_forward()).unwrap();
            let f = fly(&scn.flown, &scn.config, &scn.reference, &mut c, &mut scn.environment(), &mut []).unwrap();
            assert!(!f.crashed, "{file}: crashed (trim {global_trim})");
            let row = adaptation::measure(&scn, "g", &f);
            let recoveries: Vec<f64> = row.events.iter().map(|e| e.recovery_s.unwrap_or(f64::INFINITY)).collect();
            (row.second_half_rmse_m.unwrap(), recoveries)
        };
        let ((with, rw), (without, ro)) = (metrics(true), metrics(false));
        // long-payload 1.4 mm against 2.8 mm as shipped; mission-full 1.1 mm against 1.8 mm.
        assert!(with < 0.75 * without, "{file}: second half {with} m with the trim, {without} m without");
        if file == "long-payload" {
            // 0.45 and 0.42 s against 0.90 and 2.26 s.
            for (a, b) in rw.iter().zip(&ro) {
                assert!(*a < 0.6 * b, "{file}: recovery {a} s with the trim, {b} s without");
            }
        }
    }
}

/// The adaptation benchmark's settled-step floor is a floor: no controller
/// flies a second half below it on the three step missions, and the
/// fastest comes within 1.5× of it (the bound is not vacuous).
#[test]
fn no_controller_flies_below_the_settled_step_floor() {
    use hexafly_lab::experiment::adaptation;
    let a = adaptation::run().unwrap();
    let mut bounded = 0;
    for f in &a.flights {
        let Some(floor) = f.settled_step_floor_m else { continue };
        bounded += 1;
        let halves: Vec<(String, f64)> = a
            .rows
            .iter()
            .filter(|r| r.scenario == f.name && r.status == "ok")
            .filter_map(|r| Some((r.controller.clone(), r.second_half_rmse_m?)))
            .collect();
        for (c, h) in &halves {
            assert!(*h >= floor, "{}: {c} flies {h} below the floor {floor}", f.name);
        }
        let best = halves.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert!(best <= 1.5 * floor, "{}: the floor {floor} is far below the best {best}", f.name);
    }
    assert_eq!(bounded, 3, "the three step missions, and no flight on a moving reference");
}
