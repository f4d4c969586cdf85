//! The numbers of `docs/plant.md`, "Numbers the tests check",
//! plus the invariants of the plant as property tests.

use hexafly_sim::quat::quat_from_euler;
use hexafly_sim::rigid_body::{derivatives, MassProps};
use hexafly_sim::rk4::rk4_step;
use hexafly_sim::{
    Hexacopter, Inputs, Mixer, PlantModel, PlantParams, RotorFault, State, StepStatus, Vehicle, VehicleParams,
};
use nalgebra::{Matrix3, Vector3, Vector4};
use proptest::prelude::*;

fn model() -> PlantModel {
    PlantParams::default().check().unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn hold(omega: f64) -> Inputs {
    Inputs { omega_cmd: [omega; 6], throttle: [0.0; 6], slide_cmd: [0.0; 2], wind: Vector3::zeros() }
}

#[test]
fn hover_operating_point_matches_plant_md() {
    let m = model();
    let plant = Hexacopter::new(m.clone(), 10.0);
    let omega = plant.trim_hover_omega();
    assert!(rel(omega, 587.8) < 1e-3, "Ω_h = {omega}");
    assert!(rel(omega * 60.0 / std::f64::consts::TAU, 5613.0) < 1e-3);
    let s = m.rotor.solve(omega, 0.0, 0.0, m.rotor.cold_start());
    assert!(rel(s.thrust, 4.905) < 1e-3, "T = {}", s.thrust);
    let v_mom = (s.thrust / (2.0 * 1.225 * m.rotor.area())).sqrt();
    assert!(rel(s.v_i, 6.286) < 1e-3, "v_i = {}", s.v_i);
    assert!(rel(s.v_i, v_mom) < 1e-9, "v_i equals sqrt(T/(2ρA))");
    assert!(rel(s.lambda_i, 0.0843) < 1.5e-3, "λ_h = {}", s.lambda_i);
    assert!(rel(s.torque, 0.0743) < 1e-3, "Q = {}", s.torque);
    assert!(rel(s.power, 43.7) < 1e-3, "P = {}", s.power);
    assert!(rel(m.hover_collective(3.0), 0.478) < 2e-3);
    assert!(rel(m.k_t, 1.4197e-5) < 1e-3);
    assert!(rel(m.k_q, 2.150e-7) < 1e-3);
}

#[test]
fn the_shaft_power_is_defined_before_the_first_step() {
    // Six rotors at the hover point of plant.md (43.7 W each), at t = 0,
    // and the same number the first step records at its start.
    let mut plant = Hexacopter::new(model(), 10.0);
    let p0 = plant.shaft_power();
    assert!(rel(p0, 6.0 * 43.7) < 1e-3, "P(0) = {p0}");
    let omega = plant.trim_hover_omega();
    plant.step(&hold(omega), 1e-3).unwrap();
    assert!(rel(plant.shaft_power(), p0) < 1e-9, "{} against {p0}", plant.shaft_power());
}

#[test]
fn holding_trim_speed_for_one_second_leaves_no_vertical_acceleration() {
    let mut plant = Hexacopter::new(model(), 10.0);
    let omega = plant.trim_hover_omega();
    for _ in 0..1000 {
        assert_eq!(plant.step(&hold(omega), 1e-3).unwrap(), StepStatus::Flying);
    }
    let d = plant.derivative(plant.state(), &hold(omega));
    assert!(d.vel.z.abs() < 1e-9, "ẇ = {}", d.vel.z);
    assert!((plant.state().altitude() - 10.0).abs() < 1e-9);
}

#[test]
fn climb_at_hover_speed_loses_thrust_as_momentum_theory_says() {
    let m = model();
    let omega = Hexacopter::new(m.clone(), 10.0).trim_hover_omega();
    let s = m.rotor.solve(omega, 3.0, 0.0, m.rotor.cold_start());
    assert!(rel(s.thrust, 4.121) < 1e-3, "T = {}", s.thrust);
    assert!(rel(s.v_i, 4.453) < 1e-3, "v_i = {}", s.v_i);
    let vc = 3.0;
    let mom = -vc / 2.0 + (vc * vc / 4.0 + s.thrust / (2.0 * 1.225 * m.rotor.area())).sqrt();
    assert!(rel(s.v_i, mom) < 1e-9);
}

#[test]
fn edgewise_flight_at_fixed_thrust_reduces_inflow() {
    let m = model();
    let target = 3.0 * 9.81 / 6.0;
    // Find the rotor speed that gives hover thrust at 10 m/s edgewise.
    let mut omega = 587.8;
    let mut li = m.rotor.cold_start();
    for _ in 0..50 {
        let s = m.rotor.solve(omega, 0.0, 10.0, li);
        li = s.lambda_i;
        omega *= (target / s.thrust).sqrt();
    }
    let s = m.rotor.solve(omega, 0.0, 10.0, li);
    assert!(rel(s.thrust, target) < 1e-9);
    assert!(rel(s.v_i, 3.705) < 1e-3, "v_i = {}", s.v_i);
}

#[test]
fn newton_inflow_iteration_counts() {
    let m = model();
    let omega = 587.8;
    let cold = m.rotor.cold_start();
    let mut cases = vec![(0.0, 0.0), (3.0, 0.0), (-1.5, 0.0)];
    for vt in [5.0, 7.5, 10.0, 12.5, 15.0] {
        cases.push((0.0, vt));
    }
    for (vn, vt) in cases {
        let s = m.rotor.solve(omega, vn, vt, cold);
        assert!(s.iterations <= 7, "V_n = {vn}, V_t = {vt}: {} iterations", s.iterations);
        let res = s.lambda_i
            - s.c_t / (2.0 * ((vt / (omega * 0.127)).powi(2) + (vn / (omega * 0.127) + s.lambda_i).powi(2)).sqrt());
        assert!(res.abs() < 1e-12, "residual {res}");
    }
    let warm = m.rotor.solve(omega, 0.0, 0.0, m.rotor.static_inflow());
    assert_eq!(warm.iterations, 1, "warm start at steady hover");
    // The stop at |Δλ_i| < 1e-7 relies on quadratic convergence: from the
    // warm-start errors an RK4 stage sees (up to 1e-4), the residual left
    // is still below 1e-12, within three steps.
    let (vn, vt) = (0.8, 2.0);
    let exact = m.rotor.solve(omega, vn, vt, cold).lambda_i;
    for off in [1e-4, 1e-5, -1e-5, 1e-6, -1e-7] {
        let s = m.rotor.solve(omega, vn, vt, exact + off);
        let tip = omega * 0.127;
        let res = s.lambda_i - s.c_t / (2.0 * ((vt / tip).powi(2) + (vn / tip + s.lambda_i).powi(2)).sqrt());
        assert!(res.abs() < 1e-12, "offset {off}: residual {res}");
        assert!(s.iterations <= 3, "offset {off}: {} iterations", s.iterations);
    }
}

#[test]
fn fixed_point_inflow_substitution_diverges_at_hover() {
    // λ ← C_T(λ)/(2λ) has slope −1 − σa/(8 λ_h) < −1 at the hover root:
    // the error grows and alternates sign. This is why Newton is used.
    let m = model();
    let lh = m.rotor.static_inflow();
    let slope = -1.0 - m.rotor.solidity() * 5.7 / (8.0 * lh);
    assert!(slope < -1.0);
    let mut l = lh * 1.001;
    let mut prev_err: f64 = l - lh;
    for _ in 0..8 {
        l = m.rotor.c_t(0.0, 0.0, l) / (2.0 * l);
        let err = l - lh;
        assert!(err.signum() != prev_err.signum(), "oscillates");
        assert!(err.abs() > prev_err.abs(), "grows");
        prev_err = err;
    }
}

#[test]
fn heave_damping_from_inflow() {
    let m = model();
    let omega = 587.8;
    let h = 1e-4;
    let tp = m.rotor.solve(omega, h, 0.0, m.rotor.cold_start()).thrust;
    let tm = m.rotor.solve(omega, -h, 0.0, m.rotor.cold_start()).thrust;
    let d = (tp - tm) / (2.0 * h);
    assert!((d + 0.235).abs() < 0.005, "dT/dV_c = {d}");
}

fn falling(drag_z: f64, altitude: f64) -> Hexacopter {
    let p = PlantParams { drag: [0.0, 0.0, drag_z], ..Default::default() };
    let mut plant = Hexacopter::new(p.check().unwrap(), altitude);
    for i in 0..6 {
        plant.set_fault(i, RotorFault { efficiency: 0.0, stuck: None }).unwrap();
    }
    plant
}

#[test]
fn free_fall_without_thrust_or_drag() {
    let mut plant = falling(0.0, 10.0);
    for _ in 0..1000 {
        plant.step(&hold(100.0), 1e-3).unwrap();
    }
    let s = plant.state();
    assert!((s.altitude() - (10.0 - 4.905)).abs() < 1e-9, "h = {}", s.altitude());
    assert!((s.climb_rate() + 9.81).abs() < 1e-9);
}

#[test]
fn free_fall_reaches_drag_terminal_speed() {
    let mut plant = falling(0.05, 2000.0);
    for _ in 0..30_000 {
        plant.step(&hold(100.0), 1e-3).unwrap();
    }
    let v = -plant.state().climb_rate();
    let vt = (3.0f64 * 9.81 / 0.05).sqrt();
    assert!(rel(vt, 24.3) < 2e-3);
    assert!(rel(v, vt) < 1e-3, "v = {v}, terminal {vt}");
}

#[test]
fn ground_contact_ends_the_flight_as_crashed() {
    let mut plant = falling(0.0, 1.0);
    let mut status = StepStatus::Flying;
    for _ in 0..2000 {
        status = plant.step(&hold(100.0), 1e-3).unwrap();
        if status == StepStatus::Crashed {
            break;
        }
    }
    assert_eq!(status, StepStatus::Crashed);
    assert!(plant.crashed());
    assert!(plant.time() < 0.5);
}

fn spin_state(w: Vector3<f64>) -> State {
    State {
        pos: Vector3::zeros(),
        vel: Vector3::zeros(),
        rates: w,
        quat: Vector4::new(1.0, 0.0, 0.0, 0.0),
        omega: [0.0; 6],
        slide: [0.0; 2],
        charge: 0.0,
        energy: 0.0,
    }
}

fn rigid(x: &State, mp: &MassProps, force: Vector3<f64>, moment: Vector3<f64>, g: f64) -> State {
    let c = hexafly_sim::quat::dcm_earth_to_body(&x.quat);
    let r = derivatives(&x.vel, &x.rates, &x.quat, &c, mp, &force, &moment, g);
    State {
        pos: r.pos,
        vel: r.vel,
        rates: r.rates,
        quat: r.quat,
        omega: [0.0; 6],
        slide: [0.0; 2],
        charge: 0.0,
        energy: 0.0,
    }
}

#[test]
fn torque_free_spin_conserves_energy_and_momentum() {
    let j = Matrix3::from_diagonal(&Vector3::new(0.04, 0.04, 0.06));
    let mp = MassProps::new(3.0, j);
    let mut x = spin_state(Vector3::new(1.0, 0.0, 2.0));
    let dt = 1e-3;
    let energy = |x: &State| 0.5 * x.rates.dot(&(j * x.rates));
    let hmag = |x: &State| (j * x.rates).norm();
    assert!((energy(&x) - 0.1400).abs() < 1e-12);
    assert!((hmag(&x) - 0.12649).abs() < 1e-5);
    let mut worst_norm: f64 = 0.0;
    for i in 0..10_000 {
        x = rk4_step(|_, s: &State| rigid(s, &mp, Vector3::zeros(), Vector3::zeros(), 0.0), i as f64 * dt, &x, dt);
        x.quat /= x.quat.norm();
        worst_norm = worst_norm.max((x.quat.norm() - 1.0).abs());
        let t = (i + 1) as f64 * dt;
        if (i + 1) % 1000 == 0 {
            assert!((x.rates.x - t.cos()).abs() < 1e-9, "p({t})");
            assert!((x.rates.y - t.sin()).abs() < 1e-9, "q({t})");
            assert!((x.rates.z - 2.0).abs() < 1e-12);
        }
    }
    assert!(worst_norm < 1e-12);
    assert!((energy(&x) - 0.14).abs() < 1e-10);
    assert!((hmag(&x) - 0.04f64.hypot(0.12)).abs() < 1e-10);
}

#[test]
fn rk4_converges_at_fourth_order_on_a_smooth_manoeuvre() {
    let j = Matrix3::from_diagonal(&Vector3::new(0.04, 0.04, 0.06));
    let mp = MassProps::new(3.0, j);
    let run = |dt: f64| {
        let mut x = spin_state(Vector3::new(0.3, -0.2, 0.5));
        let n = (2.0 / dt).round() as usize;
        for i in 0..n {
            let t0 = i as f64 * dt;
            x = rk4_step(
                |t, s: &State| {
                    let f = Vector3::new(2.0 * t.sin(), 1.0 * (2.0 * t).cos(), -29.43 - 3.0 * t.cos());
                    let m = Vector3::new(0.01 * t.sin(), 0.02 * t.cos(), -0.005);
                    rigid(s, &mp, f, m, 9.81)
                },
                t0,
                &x,
                dt,
            );
        }
        x
    };
    let reference = run(1.0 / 1280.0);
    let err = |dt: f64| {
        let x = run(dt);
        (x.pos - reference.pos).norm() + (x.quat - reference.quat).norm() + (x.rates - reference.rates).norm()
    };
    let (e1, e2) = (err(0.04), err(0.02));
    let ratio = e1 / e2;
    assert!((13.0..19.0).contains(&ratio), "error ratio {ratio} (e = {e1:e}, {e2:e})");
}

#[test]
fn pure_moment_wrench_leaves_vertical_acceleration_at_zero() {
    let m = model();
    let mixer = Mixer::new(&m);
    let plant = Hexacopter::new(m.clone(), 10.0);
    for w in
        [Vector4::new(29.43, 0.2, 0.0, 0.0), Vector4::new(29.43, 0.0, -0.2, 0.0), Vector4::new(29.43, 0.0, 0.0, 0.03)]
    {
        let f = mixer.mix(&w);
        let omega: [f64; 6] = core::array::from_fn(|i| mixer.omega_for_thrust(f[i]));
        let mut s = *plant.state();
        s.omega = omega;
        let d = plant.derivative(
            &s,
            &Inputs { omega_cmd: omega, throttle: [0.0; 6], slide_cmd: [0.0; 2], wind: Vector3::zeros() },
        );
        assert!(d.vel.z.abs() < 1e-9, "wrench {w:?}: ẇ = {}", d.vel.z);
        let rolled = d.rates.x.abs() > 1.0 || d.rates.y.abs() > 1.0 || d.rates.z.abs() > 0.1;
        assert!(rolled, "the moment acts: {:?}", d.rates);
    }
}

#[test]
fn non_finite_state_is_an_error_not_propagated() {
    let mut plant = Hexacopter::new(model(), 10.0);
    let mut s = *plant.state();
    s.vel.x = f64::NAN;
    plant.set_state(s);
    assert!(plant.step(&hold(587.8), 1e-3).is_err());
    let mut plant = Hexacopter::new(model(), 10.0);
    assert!(plant.step(&hold(f64::NAN), 1e-3).is_err());
    assert!(plant.step(&hold(587.8), f64::INFINITY).is_err());
    assert_eq!(plant.state().altitude(), 10.0, "nothing applied");
}

#[test]
fn vehicle_hovers_level_at_hover_collective() {
    let mut v = Vehicle::new(VehicleParams::default(), 10.0).unwrap();
    let u = v.nominal_hover_collective();
    for _ in 0..5000 {
        v.step(u, Vector3::zeros(), 1e-3).unwrap();
    }
    let s = v.plant().state();
    assert!((s.altitude() - 10.0).abs() < 1e-6, "h = {}", s.altitude());
    assert!(s.euler().norm() < 1e-9);
}

#[test]
fn attitude_loop_recovers_from_a_tilt() {
    let mut v = Vehicle::new(VehicleParams::default(), 50.0).unwrap();
    let mut s = *v.plant().state();
    s.quat = quat_from_euler(0.3, -0.2, 0.1);
    s.rates = Vector3::new(1.0, -1.0, 0.5);
    v.plant_mut().set_state(s);
    let u = v.nominal_hover_collective();
    for _ in 0..3000 {
        v.step(u, Vector3::zeros(), 1e-3).unwrap();
    }
    let e = v.plant().state().euler();
    // The rate PI's zero (K_i/K_p ≈ 0.67 rad/s) leaves a slow tail of
    // about 1.5 s after the integrator took up the transient.
    assert!(e.x.abs() < 2e-3 && e.y.abs() < 2e-3, "level again within 0.1°: {e:?}");
    assert!(e.z.abs() < 5e-3, "heading back to north: {}", e.z);
}

#[test]
fn sliding_masses_trim_a_cg_offset() {
    let mut v = Vehicle::new(VehicleParams::default(), 50.0).unwrap();
    v.plant_mut().set_payload(0.3, Vector3::new(0.04, -0.03, 0.0)).unwrap();
    let u = 3.3 * 9.81 / (6.0 * v.mixer().t_max);
    for _ in 0..8000 {
        v.step(u, Vector3::zeros(), 1e-3).unwrap();
    }
    let s = v.plant().state();
    assert!(s.euler().x.abs() < 1e-3 && s.euler().y.abs() < 1e-3, "level: {:?}", s.euler());
    // Payload moment 0.3·(0.04, −0.03) must be balanced by the masses:
    // x_s ≈ −0.3·0.04/0.25, y_s ≈ +0.3·0.03/0.25.
    assert!((s.slide[0] + 0.048).abs() < 2e-3, "x_s = {}", s.slide[0]);
    assert!((s.slide[1] - 0.036).abs() < 2e-3, "y_s = {}", s.slide[1]);
    let thrusts = v.commanded_thrusts();
    let spread = thrusts.iter().cloned().fold(f64::MIN, f64::max) - thrusts.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread < 0.02, "rotors no longer carry the trim: spread {spread} N");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The six-at-once solve the plant uses is the single-rotor solve, bit
    /// for bit (and iteration for iteration), on any mix of still, slow,
    /// climbing, descending and edgewise rotors and of good and bad guesses.
    #[test]
    fn batched_rotor_solves_equal_single_ones(
        omega in proptest::array::uniform6(prop_oneof![Just(0.0), 1e-9..1.0f64, 50.0..900.0f64]),
        v_n in proptest::array::uniform6(-8.0..8.0f64),
        v_t in proptest::array::uniform6(0.0..20.0f64),
        guess in proptest::array::uniform6(prop_oneof![Just(f64::NAN), -1.0..1.0f64, 0.0..0.2f64]),
    ) {
        let rotor = model().rotor;
        let all = rotor.solve_all(&omega, &v_n, &v_t, &guess);
        for i in 0..6 {
            let one = rotor.solve(omega[i], v_n[i], v_t[i], guess[i]);
            let (a, b) = (all[i], one);
            for (x, y) in [(a.thrust, b.thrust), (a.c_t, b.c_t), (a.lambda_i, b.lambda_i), (a.v_i, b.v_i),
                           (a.torque, b.torque), (a.power, b.power), (a.h_force, b.h_force)] {
                prop_assert!(x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()), "rotor {i}: {x} vs {y}");
            }
            prop_assert_eq!(a.iterations, b.iterations);
        }
    }

    #[test]
    fn quaternion_rate_preserves_the_norm(p in -6.0..6.0f64, q in -6.0..6.0f64, r in -6.0..6.0f64,
                                 phi in -1.0..1.0f64, th in -1.0..1.0f64,
                                 cmd in proptest::array::uniform6(100.0..850.0f64)) {
        // q̇ = ½ Ω(ω) q with Ω skew-symmetric, so q · q̇ = 0: the plant's
        // renormalisation after each step only removes RK4's truncation.
        // Integrated without it, the norm drifts by less than 1e-9 over
        // 200 steps at up to 6 rad/s (a wrong sign in Ω makes q · q̇ ≠ 0
        // and the norm drift first order).
        let plant = Hexacopter::new(model(), 100.0);
        let mut s = *plant.state();
        s.rates = Vector3::new(p, q, r);
        s.quat = quat_from_euler(phi, th, 0.3);
        let inp = Inputs { omega_cmd: cmd, throttle: [0.0; 6], slide_cmd: [0.05, -0.05], wind: Vector3::new(2.0, -1.0, 0.5) };
        let d = plant.derivative(&s, &inp);
        prop_assert!(s.quat.dot(&d.quat).abs() < 1e-12, "q · q̇ = {}", s.quat.dot(&d.quat));
        let mut x = s;
        for k in 0..200 {
            x = rk4_step(|_t, y: &State| plant.derivative(y, &inp), k as f64 * 1e-3, &x, 1e-3);
        }
        prop_assert!((x.quat.norm() - 1.0).abs() < 1e-9, "norm {}", x.quat.norm());
    }

    #[test]
    fn zero_wrench_hover_stays_put(alt in 5.0..500.0f64, psi in -3.0..3.0f64) {
        let mut plant = Hexacopter::new(model(), alt);
        let mut s = *plant.state();
        s.quat = quat_from_euler(0.0, 0.0, psi);
        plant.set_state(s);
        let omega = plant.trim_hover_omega();
        for _ in 0..500 {
            plant.step(&hold(omega), 1e-3).unwrap();
        }
        let s = plant.state();
        prop_assert!((s.altitude() - alt).abs() < 1e-9);
        prop_assert!(s.pos.xy().norm() < 1e-9);
        prop_assert!(s.rates.norm() < 1e-9);
    }

    #[test]
    fn mixer_never_leaves_rotor_limits(t in -10.0..80.0f64, l in -5.0..5.0f64, m in -5.0..5.0f64, n in -1.0..1.0f64) {
        let mixer = Mixer::new(&model());
        let f = mixer.mix(&Vector4::new(t, l, m, n));
        for x in f {
            prop_assert!(x >= mixer.t_min - 1e-12 && x <= mixer.t_max + 1e-12);
        }
    }
}
