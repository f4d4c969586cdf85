//! Controller facts that need no plant.

use hexafly_control::{
    ArduPilotAltitude, ArduPilotParams, Controller, GController, GControllerParams, Measurement, Pid, PidGains,
    Px4Altitude, Px4Params,
};
use proptest::prelude::*;

fn all(u_ff: f64) -> Vec<Box<dyn Controller>> {
    vec![
        Box::new(GController::<f64>::new(GControllerParams::default(), u_ff).unwrap()),
        Box::new(Pid::new("pid-paper", PidGains::PAPER, u_ff).unwrap()),
        Box::new(Pid::new("pid-tuned", PidGains::TUNED, u_ff).unwrap()),
        Box::new(Px4Altitude::new(Px4Params::default(), u_ff).unwrap()),
        Box::new(hexafly_control::ArduPilotAltitude::new(hexafly_control::ArduPilotParams::default(), u_ff).unwrap()),
    ]
}

#[test]
fn a_nan_sample_is_held_then_fails_safe_and_never_reaches_the_output() {
    for mut c in all(0.478) {
        let good = Measurement::new(0.0, 0.0);
        let mut last = 0.0;
        for _ in 0..50 {
            last = c.step(1.0, 0.0, &good, 0.01).u;
        }
        let missing = Measurement::new(f64::NAN, f64::NAN);
        for k in 0..30 {
            let t = c.step(1.0, 0.0, &missing, 0.01);
            assert!(t.u.is_finite(), "{}", c.name());
            if k < 10 {
                assert!(t.held && t.u == last, "{}: held", c.name());
            } else {
                assert!(t.failsafe && (t.u - 0.9 * 0.478).abs() < 1e-12, "{}: fail-safe", c.name());
            }
        }
        let back = c.step(1.0, 0.0, &good, 0.01);
        assert!(!back.held && !back.failsafe && back.u.is_finite(), "{}: recovers", c.name());
    }
}

#[test]
fn reset_restores_the_initial_behaviour() {
    for mut c in all(0.478) {
        let m = Measurement::new(0.2, 0.1);
        let first: Vec<f64> = (0..100).map(|_| c.step(1.0, 0.0, &m, 0.01).u).collect();
        c.reset();
        let again: Vec<f64> = (0..100).map(|_| c.step(1.0, 0.0, &m, 0.01).u).collect();
        assert_eq!(first, again, "{}", c.name());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn no_nan_out_of_any_controller_for_finite_inputs(
        seq in proptest::collection::vec((-1e6..1e6f64, -1e6..1e6f64, -1e3..1e3f64, -1e3..1e3f64, 1e-4..0.1f64), 1..300),
        u_ff in 0.0..1.0f64,
    ) {
        for mut c in all(u_ff) {
            for &(r, h, hd, rd, dt) in &seq {
                let t = c.step(r, rd, &Measurement::new(h, hd), dt);
                prop_assert!(t.u.is_finite() && (0.0..=1.0).contains(&t.u), "{} gave {}", c.name(), t.u);
                prop_assert!(t.rules <= 16);
            }
        }
    }
}

/// Every constructor validates: out-of-range gains or feed-forward are a
/// `ControlError` naming the parameter and its range, never a controller.
#[test]
fn constructors_refuse_out_of_range_parameters() {
    use hexafly_control::ControlError;
    let bad_gain = PidGains { kp: -1.0, ..PidGains::TUNED };
    let e = Pid::new("pid", bad_gain, 0.5).unwrap_err();
    assert!(matches!(&e, ControlError::Param(p) if p.name == "kp"), "{e}");
    assert_eq!(e.to_string(), "kp should be in [0, 1000], but is -1");
    assert!(Pid::new("pid", PidGains::TUNED, 1.5).unwrap_err().to_string().starts_with("u_ff should be in [0, 1]"));
    let slow = Px4Params { vel_max_up: 0.0, ..Px4Params::default() };
    assert!(matches!(Px4Altitude::new(slow, 0.5), Err(ControlError::Param(p)) if p.name == "vel_max_up"));
    assert!(Px4Altitude::new(Px4Params::default(), f64::NAN).is_err());
    let mut g = GControllerParams::default();
    g.smc.g0 = 0.0;
    assert!(matches!(GController::<f64>::new(g, 0.5), Err(ControlError::Param(p)) if p.name == "smc.g0"));
    let mut r = GControllerParams::default();
    r.rules.r_max = 0;
    assert!(matches!(GController::<f64>::new(r, 0.5), Err(ControlError::RuleBase(_))));
    assert!(Pid::new("pid", PidGains::TUNED, 0.5).is_ok() && Px4Altitude::new(Px4Params::default(), 0.0).is_ok());
}

/// PX4's hover-thrust estimator, fed the accelerations a vehicle with hover
/// collective 0.55 gives (a = g T / 0.55 − g), moves from the 0.45 it was
/// told to 0.55, becomes valid only after its 2 s hysteresis, and stays in
/// `MPC_THR_HOVER ± HTE_THR_RANGE`.
#[test]
fn the_hover_thrust_estimator_finds_the_true_hover_collective() {
    use hexafly_control::HoverThrustEstimator;
    let p = Px4Params::default();
    let mut hte = HoverThrustEstimator::new(0.45, &p);
    let (dt, truth) = (0.01, 0.55);
    let mut valid_at = None;
    for k in 0..3000 {
        let t = k as f64 * dt;
        let thrust = truth + 0.05 * (2.0 * std::f64::consts::PI * 0.5 * t).sin();
        hte.predict(dt);
        hte.fuse(p.g * thrust / truth - p.g, thrust, 0.0, p.hte_vz_thr);
        if hte.valid() && valid_at.is_none() {
            valid_at = Some(t);
        }
    }
    assert!((hte.hover_thrust() - truth).abs() < 2e-3, "estimate {}", hte.hover_thrust());
    let at = valid_at.expect("valid at some point");
    assert!(at >= 2.0, "valid after {at} s, before the 2 s hysteresis");
    // A vehicle that needs more than told + range: the estimate stops at the range.
    let mut far = HoverThrustEstimator::new(0.3, &p);
    for _ in 0..3000 {
        far.predict(dt);
        far.fuse(p.g * 0.8 / 0.8 - p.g, 0.8, 0.0, p.hte_vz_thr);
    }
    assert!((far.hover_thrust() - 0.5).abs() < 1e-12, "held to 0.3 + 0.2, is {}", far.hover_thrust());
}

/// On a point mass whose hover collective is 0.478, the PX4 path told 0.35
/// swaps in its estimate (valid within 10 s, within 0.01 of the truth) and
/// holds the altitude without the integrator carrying the trim.
#[test]
fn px4_learns_the_hover_collective_it_was_told_wrong() {
    let p = Px4Params::default();
    let mut c = Px4Altitude::new(p, 0.35).unwrap();
    let (dt, truth) = (0.01, 0.478);
    let (mut h, mut v) = (0.0, 0.0);
    let mut valid_at = None;
    for k in 0..3000 {
        let tel = c.step(1.0, 0.0, &Measurement::new(h, v), dt);
        // 10 plant sub-steps per control period.
        for _ in 0..10 {
            let a = p.g * (tel.u / truth - 1.0);
            v += a * dt / 10.0;
            h += v * dt / 10.0;
        }
        if c.estimator().valid() && valid_at.is_none() {
            valid_at = Some(k as f64 * dt);
        }
    }
    let at = valid_at.expect("the estimate becomes valid");
    assert!(at < 10.0, "valid after {at} s");
    assert!((c.hover_thrust() - truth).abs() < 0.01, "hover in use {}", c.hover_thrust());
    assert!((h - 1.0).abs() < 1e-3, "holds 1 m: {h}");
}

/// The hover-thrust estimator fuses the measured acceleration when the
/// sample has one (`a_z = g T / T_h − g`): an accelerometer that reads
/// 1 m/s² high makes it settle at `T_h g / (g + 1)`, where the
/// differentiated climb rate gives the truth.
#[test]
fn px4_reads_the_accelerometer_when_there_is_one() {
    let p = Px4Params::default();
    let (dt, truth) = (0.01, 0.478);
    let hover_with = |bias: Option<f64>| {
        let mut c = Px4Altitude::new(p, 0.35).unwrap();
        let (mut h, mut v, mut a) = (0.0, 0.0, 0.0);
        for _ in 0..6000 {
            let m = Measurement { acc_z: bias.map_or(f64::NAN, |b| a + b), ..Measurement::new(h, v) };
            let tel = c.step(1.0, 0.0, &m, dt);
            a = p.g * (tel.u / truth - 1.0);
            for _ in 0..10 {
                v += a * dt / 10.0;
                h += v * dt / 10.0;
            }
        }
        (c.hover_thrust(), h)
    };
    let (none, exact, high) = (hover_with(None), hover_with(Some(0.0)), hover_with(Some(1.0)));
    assert!((none.0 - truth).abs() < 0.01 && (exact.0 - truth).abs() < 0.01, "{none:?} {exact:?}");
    let expected = truth * p.g / (p.g + 1.0);
    assert!((high.0 - expected).abs() < 0.01, "hover {} with a biased accelerometer, expected {expected}", high.0);
    assert!((high.1 - 1.0).abs() < 1e-2, "the integrator still holds 1 m: {}", high.1);
}

/// On a point mass whose hover collective is 0.478, the ArduCopter
/// controller told 0.35 climbs to its target, holds it, and learns its
/// hover throttle (10 s time constant) to within 0.01 in a minute.
#[test]
fn ardupilot_learns_its_hover_throttle() {
    use hexafly_control::{ArduPilotAltitude, ArduPilotParams};
    let mut c = ArduPilotAltitude::new(ArduPilotParams::default(), 0.35).unwrap();
    let (dt, truth, g) = (0.01, 0.478, 9.80665);
    let (mut h, mut v) = (0.0, 0.0);
    for _ in 0..6000 {
        let tel = c.step(1.0, 0.0, &Measurement::new(h, v), dt);
        for _ in 0..10 {
            v += g * (tel.u / truth - 1.0) * dt / 10.0;
            h += v * dt / 10.0;
        }
    }
    assert!((c.hover_throttle() - truth).abs() < 0.01, "hover {}", c.hover_throttle());
    assert!((h - 1.0).abs() < 1e-3, "holds 1 m: {h}");
    let too_fast = ArduPilotParams { accel_z: 0.0, ..ArduPilotParams::default() };
    assert!(ArduPilotAltitude::new(too_fast, 0.5).is_err());
}

/// PX4's battery scale (`Battery::computeScale`): 1 at a full pack, the
/// full cell voltage over the load-corrected cell voltage as the pack sags
/// (4.05 / 3.6 at an empty cell and no throttle), never above 1.3, and
/// nothing when `MC_BAT_SCALE_EN` is off or no voltage is known.
#[test]
fn px4_battery_scale_follows_the_cell_voltage() {
    use hexafly_control::BatteryScale;
    let on = Px4Params { bat_scale_en: true, bat_n_cells: 6, ..Px4Params::default() };
    let settle = |v: f64, thr: f64, p: &Px4Params| {
        let mut b = BatteryScale::default();
        let mut s = 0.0;
        for _ in 0..3000 {
            s = b.update(p, v, thr, 0.01);
        }
        s
    };
    assert_eq!(settle(6.0 * 4.2, 0.5, &on), 1.0);
    assert!((settle(6.0 * 3.6, 0.0, &on) - 4.05 / 3.6).abs() < 1e-9);
    // Half the range with a 0.5 throttle: the cell reads 0.15 V low under
    // load, the estimate adds it back, so the scale is 4.05 over 3.825.
    let cell = 3.825 - 0.15;
    let expect = 4.05 / 3.825;
    assert!((settle(6.0 * cell, 0.5, &on) - expect).abs() < 1e-6, "{}", settle(6.0 * cell, 0.5, &on));
    assert_eq!(settle(6.0 * 2.5, 0.0, &on), 4.05 / 3.6, "below empty the state of charge is 0");
    assert_eq!(settle(6.0 * 3.0, 0.0, &Px4Params::default()), 1.0, "MC_BAT_SCALE_EN off");
    assert_eq!(settle(f64::NAN, 0.0, &on), 1.0, "no voltage");
    let steep = Px4Params { bat_v_empty: 2.0, bat_v_charged: 4.5, ..on };
    assert_eq!(settle(6.0 * 2.0, 0.0, &steep), 1.3, "at most 30 %");
}

/// ArduPilot's voltage compensation: the throttle over
/// `lift_max = f (1 − expo) + expo f²`, `f = V / MOT_BAT_VOLT_MAX`, so at
/// 80 % of the full voltage the same demand asks 1/0.696 more; nothing
/// when `MOT_BAT_VOLT_MAX` is 0 (ArduPilot's default).
#[test]
fn ardupilot_voltage_compensation_divides_by_the_lift_left() {
    let base = ArduPilotParams { hover_learn: false, ..ArduPilotParams::default() };
    let comp = ArduPilotParams { bat_volt_max: 25.2, bat_volt_min: 19.8, ..base };
    let run = |p: ArduPilotParams, v: f64| {
        let mut c = ArduPilotAltitude::new(p, 0.5).unwrap();
        let mut u = 0.0;
        for _ in 0..2000 {
            u = c.step(0.0, 0.0, &Measurement { voltage: v, ..Measurement::new(0.0, 0.0) }, 0.01).u;
        }
        u
    };
    let plain = run(base, 0.8 * 25.2);
    let f: f64 = 0.8;
    let lift = f * (1.0 - 0.65) + 0.65 * f * f;
    assert!((run(comp, 0.8 * 25.2) - plain / lift).abs() < 1e-9);
    assert!((run(comp, 25.2) - plain).abs() < 1e-12, "a full pack gives full lift");
    assert_eq!(run(base, 0.5 * 25.2), plain, "MOT_BAT_VOLT_MAX = 0: off");
    // Below MOT_BAT_VOLT_MIN the voltage is held there.
    let fmin: f64 = 19.8 / 25.2;
    assert!((run(comp, 10.0) - plain / (fmin * 0.35 + 0.65 * fmin * fmin)).abs() < 1e-9);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The navigation filter at a time constant of at least ten sample
    /// periods: finite samples (some missing) give finite estimates once an
    /// altitude was seen, and a constant altitude with no acceleration is
    /// held exactly.
    #[test]
    fn inertial_nav_stays_finite_and_holds_a_constant_altitude(
        tau in 1.0..30.0f64,
        seq in proptest::collection::vec((-1e4..1e4f64, -50.0..50.0f64, 0.0..1.0f64, 1e-4..0.1f64), 1..300),
        level in -1e3..1e3f64,
    ) {
        let mut f = hexafly_control::InertialNav::<f64>::new(tau).unwrap();
        let mut seen = false;
        for &(h, acc, drop, dt) in &seq {
            let h = if drop < 0.2 { f64::NAN } else { h };
            seen |= h.is_finite();
            let (he, ve) = f.update(h, acc, f64::NAN, dt);
            prop_assert_eq!(he.is_finite() && ve.is_finite(), seen, "{} {}", he, ve);
        }
        let mut g = hexafly_control::InertialNav::<f64>::new(tau).unwrap();
        for _ in 0..seq.len() {
            let (he, ve) = g.update(level, 0.0, f64::NAN, 0.01);
            prop_assert!((he - level).abs() <= 1e-12 * level.abs().max(1.0) && ve.abs() < 1e-12, "{} {}", he, ve);
        }
    }
}
