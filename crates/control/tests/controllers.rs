//! Controller facts that need no plant.

use hexafly_control::{Controller, GController, GControllerParams, Measurement, Pid, PidGains, Px4Altitude, Px4Params};
use proptest::prelude::*;

fn all(u_ff: f64) -> Vec<Box<dyn Controller>> {
    vec![
        Box::new(GController::<f64>::new(GControllerParams::default(), u_ff).unwrap()),
        Box::new(Pid::new("pid-paper", PidGains::PAPER, u_ff).unwrap()),
        Box::new(Pid::new("pid-tuned", PidGains::TUNED, u_ff).unwrap()),
        Box::new(Px4Altitude::new(Px4Params::default(), u_ff).unwrap()),
    ]
}

#[test]
fn a_nan_sample_is_held_then_fails_safe_and_never_reaches_the_output() {
    for mut c in all(0.478) {
        let good = Measurement { h: 0.0, h_dot: 0.0 };
        let mut last = 0.0;
        for _ in 0..50 {
            last = c.step(1.0, 0.0, &good, 0.01).u;
        }
        let missing = Measurement { h: f64::NAN, h_dot: f64::NAN };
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
        let m = Measurement { h: 0.2, h_dot: 0.1 };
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
                let t = c.step(r, rd, &Measurement { h, h_dot: hd }, dt);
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
