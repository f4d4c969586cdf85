//! The realistic preset's models against their closed forms
//! (`docs/plant.md`, "Battery", "Motor and ESC", "Thrust curve",
//! "Ground effect", "Ground contact").

use hexafly_sim::{
    Actuation, BatteryParams, GroundParams, Hexacopter, Inputs, PlantModel, PlantParams, Preset, StepStatus, Vehicle,
    VehicleParams,
};
use nalgebra::Vector3;
use proptest::prelude::*;

fn realistic() -> PlantParams {
    PlantParams { preset: Preset::Realistic, ..Default::default() }
}

/// Only the motors, on a fixed supply, nothing else.
fn motor_only() -> PlantParams {
    PlantParams { actuation: Some(Actuation::Motor), ..Default::default() }
}

fn throttle(d: f64) -> Inputs {
    Inputs { omega_cmd: [0.0; 6], throttle: [d; 6], slide_cmd: [0.0; 2], wind: Vector3::zeros() }
}

/// A hover held by a PI loop on the collective; returns the vehicle after
/// `seconds` and the collective averaged over the last second.
fn hover(params: PlantParams, seconds: f64, dt: f64) -> (Vehicle, f64) {
    let mut v = Vehicle::new(VehicleParams { plant: params, ..Default::default() }, 10.0).unwrap();
    let u0 = v.nominal_hover_collective();
    let (mut integ, mut sum, mut n) = (0.0, 0.0, 0);
    let steps = (seconds / dt).round() as usize;
    for k in 0..steps {
        let s = v.plant().state();
        let e = 10.0 - s.altitude();
        integ += e * dt;
        let u = u0 + 0.3 * e - 0.3 * s.climb_rate() + 0.5 * integ;
        assert_eq!(v.step(u, Vector3::zeros(), dt).unwrap(), StepStatus::Flying, "t = {}", k as f64 * dt);
        if (steps - k) as f64 * dt <= 1.0 {
            sum += v.last_collective();
            n += 1;
        }
    }
    (v, sum / n as f64)
}

#[test]
fn pack_voltage_at_full_nominal_and_empty() {
    let p = BatteryParams::default();
    let b = p.check().unwrap();
    assert_eq!(b.ocv(0.0), 6.0 * 4.2);
    let nominal_c = p.dod_nom * p.capacity_ah * 3600.0;
    assert!((b.ocv(nominal_c) - 6.0 * p.v_nom).abs() < 1e-9);
    // The knee: the last 5 % of the charge costs more voltage than the 40 % before it.
    let q = p.capacity_ah * 3600.0;
    assert!(b.ocv(0.95 * q) - b.ocv(0.999 * q) > b.ocv(0.55 * q) - b.ocv(0.95 * q));
    assert!(b.ocv(0.999 * q) / 6.0 < 3.3, "an empty cell is below 3.3 V");
    // Empty at the 3.0 V cut-off, which the knee reaches after 95 % of the charge.
    assert!(b.empty(0.999 * q) && !b.empty(0.95 * q));
    let first_empty = (950..=999).map(|k| k as f64 / 1000.0 * q).find(|&c| b.empty(c)).unwrap();
    assert!((b.ocv(first_empty) / 6.0 - hexafly_sim::CUTOFF_CELL_V).abs() < 0.1);
    assert_eq!(b.soc(0.25 * q), 0.75);
}

proptest! {
    #[test]
    fn ocv_falls_as_the_pack_drains(a in 0.0f64..0.999, b in 0.0f64..0.999) {
        let bat = BatteryParams::default().check().unwrap();
        let q = 5.0 * 3600.0;
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        prop_assume!(hi - lo > 1e-6);
        prop_assert!(bat.ocv(lo * q) > bat.ocv(hi * q));
    }
}

#[test]
fn terminal_voltage_sags_by_the_pack_resistance_under_a_current_step() {
    let model = realistic().check().unwrap();
    let r_pack = model.battery.unwrap().r_pack;
    let mut p = Hexacopter::new(model, 10.0);
    p.step(&throttle(0.5), 1e-3).unwrap();
    p.step(&throttle(0.5), 1e-3).unwrap();
    let before = p.electrical();
    p.step(&throttle(0.8), 1e-3).unwrap();
    let after = p.electrical();
    let di = after.current - before.current;
    assert!(di > 20.0, "a throttle step draws current: {di} A");
    let dv = after.voltage - before.voltage;
    // The open-circuit voltage moves by less than 1e-4 V in a millisecond.
    assert!((dv + r_pack * di).abs() < 1e-4, "ΔV {dv} against −R ΔI {}", -r_pack * di);
}

#[test]
fn motor_reaches_the_steady_speed_of_the_motor_equation_and_slows_with_voltage() {
    // A heavy airframe resting on its gear: static rotors, no ground effect.
    let mut speeds = Vec::new();
    for volts in [25.2, 22.2] {
        let mut params = motor_only();
        params.mass = 100.0;
        params.ground.contact = Some(true);
        params.motor.supply_voltage = volts;
        let model: PlantModel = params.check().unwrap();
        let (m, k_q) = (model.motor.unwrap(), model.k_q);
        let mut p = Hexacopter::on_ground(model).unwrap();
        for _ in 0..3000 {
            p.step(&throttle(0.6), 1e-3).unwrap();
        }
        let w = p.state().omega[0];
        let expect = m.steady_speed(0.6, volts, k_q);
        assert!((w / expect - 1.0).abs() < 1e-6, "{volts} V: Ω {w} against {expect}");
        speeds.push(w);
    }
    // Nearly proportional to the voltage: the winding's drop R I, a larger
    // share of the voltage at the higher speed, makes it a little less.
    let ratio = speeds[1] / speeds[0];
    assert!(ratio > 22.2 / 25.2 && ratio < 1.01 * 22.2 / 25.2, "ratio {ratio}");
}

#[test]
fn true_static_curve_is_nearly_quadratic_and_the_default_is_ardupilots() {
    // PX4's calibration: fit x = (1 − f) d + f d² to the static thrust
    // over throttle. On this motor and rotor the fit is f ≈ 0.98
    // (`docs/plant.md`); the shipped nominal curve is ArduPilot's default
    // MOT_THST_EXPO of 0.65, so the mixer's model is wrong as an
    // uncalibrated vehicle's is.
    let model = realistic().check().unwrap();
    let (m, b) = (model.motor.unwrap(), model.battery.unwrap());
    let v = b.ocv(0.0);
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for i in 1..=20 {
        let d = i as f64 / 20.0;
        let w = m.steady_speed(d, v, model.k_q);
        let x = model.k_t * w * w / model.t_max;
        // x − d = f (d² − d)
        let basis = d * d - d;
        sxx += basis * basis;
        sxy += basis * (x - d);
    }
    let fit = sxy / sxx;
    assert!((fit - 0.98).abs() < 0.005, "fitted f = {fit}");
    assert_eq!(m.thrust_curve, 0.65);
}

#[test]
fn ground_effect_thrust_ratio_matches_the_image_formula() {
    let mut params = PlantParams::default();
    params.ground.effect = Some(true);
    let model = params.check().unwrap();
    let ge = model.ground_effect.unwrap();
    let r = model.params().radius;
    let hub_above_cg = -model.params().rotor_height;
    let thrust_at = |h: f64| {
        let mut p = Hexacopter::new(model.clone(), h);
        let w = p.trim_hover_omega();
        p.step(&Inputs { omega_cmd: [w; 6], throttle: [0.0; 6], slide_cmd: [0.0; 2], wind: Vector3::zeros() }, 1e-3)
            .unwrap();
        p.rotors()[0].thrust
    };
    let far = thrust_at(1000.0);
    let d = model.params().arm; // adjacent rotors of a hexagon are one arm apart
    for z_over_r in [0.75, 1.0, 1.5, 2.0, 3.0] {
        let z = z_over_r * r;
        // The hexagon: two neighbours at L, two at √3 L, one at 2 L.
        let term = |dd: f64| r * r * z / (2.0 * (dd * dd + 4.0 * z * z).powf(1.5));
        let formula =
            1.0 / (1.0 - (r / (4.0 * z)).powi(2) - 2.0 * term(d) - 2.0 * term(3f64.sqrt() * d) - term(2.0 * d));
        assert!((ge.ratio(0, z) / formula - 1.0).abs() < 1e-12);
        let got = thrust_at(z - hub_above_cg) / far;
        assert!((got / formula - 1.0).abs() < 1e-6, "z/R {z_over_r}: {got} against {formula}");
    }
    assert!(thrust_at(2.0 * r - hub_above_cg) / far > 1.05, "a rotor one diameter up gains over 5 %");
}

fn gear_only() -> PlantParams {
    PlantParams { ground: GroundParams { contact: Some(true), ..Default::default() }, ..Default::default() }
}

#[test]
fn a_vehicle_resting_on_its_gear_stays_put() {
    for params in [gear_only(), realistic()] {
        let mut v = Vehicle::new(VehicleParams { plant: params, ..Default::default() }, 0.0).unwrap();
        let p0 = v.plant().state().pos;
        for _ in 0..10_000 {
            assert_eq!(v.step(0.0, Vector3::zeros(), 1e-3).unwrap(), StepStatus::Flying);
        }
        let s = v.plant().state();
        // Regularised friction creeps at v_ε F_t / (μ F_n): micrometres here.
        assert!((s.pos - p0).norm() < 1e-4, "moved {}", (s.pos - p0).norm());
        assert!(v.plant().in_contact());
        assert!(v.plant().touchdowns().is_empty());
    }
}

#[test]
fn a_drop_from_half_a_metre_settles_on_the_gear() {
    let model = gear_only().check().unwrap();
    let gear = model.contact.unwrap();
    let k = gear.stiffness;
    let mut p = Hexacopter::new(model, gear.feet[0].z + 0.5);
    for i in 0..6 {
        p.set_fault(i, hexafly_sim::RotorFault { efficiency: 0.0, stuck: None }).unwrap();
    }
    let idle = Inputs { omega_cmd: [0.0; 6], throttle: [0.0; 6], slide_cmd: [0.0; 2], wind: Vector3::zeros() };
    let mut deepest: f64 = 0.0;
    for _ in 0..5000 {
        assert_eq!(p.step(&idle, 1e-3).unwrap(), StepStatus::Flying);
        deepest = deepest.max(p.state().pos.z + gear.feet[0].z);
    }
    let td = p.touchdowns()[0].1;
    // Free fall against the body's drag: v = v_t sqrt(1 − exp(−2 g h / v_t²)).
    let v_t = (3.0 * 9.81 / 0.05f64).sqrt();
    let free_fall = v_t * (1.0 - (-2.0 * 9.81 * 0.5 / (v_t * v_t)).exp()).sqrt();
    // The speed is taken at the start of the step in which the gear touches: up to g dt early.
    assert!((td - free_fall).abs() < 9.81e-3, "touchdown {td} m/s against {free_fall}");
    // The gear gives at most what its spring needs to stop the fall
    // (½ 4k δ² = m g (0.5 + δ)), and settles at the static sag m g / 4k.
    let weight = 3.0 * 9.81;
    let bound = (weight + (weight * weight + 8.0 * k * weight * 0.5).sqrt()) / (4.0 * k);
    assert!(deepest < bound, "deepest {deepest} m, energy bound {bound} m");
    let sag = p.state().pos.z + gear.feet[0].z;
    assert!((sag / (weight / (4.0 * k)) - 1.0).abs() < 0.01, "sag {sag}");
    assert!(p.state().climb_rate().abs() < 1e-4);
}

#[test]
fn a_fast_touchdown_is_a_crash_with_its_cause() {
    let model = gear_only().check().unwrap();
    let h = model.contact.unwrap().feet[0].z + 2.0;
    let mut p = Hexacopter::new(model, h);
    let idle = Inputs { omega_cmd: [0.0; 6], throttle: [0.0; 6], slide_cmd: [0.0; 2], wind: Vector3::zeros() };
    let mut status = StepStatus::Flying;
    for _ in 0..2000 {
        status = p.step(&idle, 1e-3).unwrap();
        if status == StepStatus::Crashed {
            break;
        }
    }
    assert_eq!(status, StepStatus::Crashed);
    assert_eq!(p.crash_cause(), Some("touched down faster than ground.crash_speed"));
}

#[test]
fn pack_energy_equals_shaft_power_plus_losses() {
    let model = realistic().check().unwrap();
    let (m, b) = (model.motor.unwrap(), model.battery.unwrap());
    let mut p = Hexacopter::new(model, 50.0);
    let dt = 1e-3;
    let (mut shaft, mut copper, mut friction, mut pack_loss) = (0.0, 0.0, 0.0, 0.0);
    let ke = |p: &Hexacopter| p.state().omega.iter().map(|w| 0.5 * m.inertia * w * w).sum::<f64>();
    let ke0 = ke(&p);
    let mut chemical = 0.0;
    for k in 0..4000 {
        // A throttle that moves, so that the rotors' kinetic energy changes too.
        let d = 0.68 + 0.05 * (k as f64 * dt * 3.0).sin();
        let s0 = *p.state();
        assert_eq!(p.step(&throttle(d), dt).unwrap(), StepStatus::Flying);
        // The powers at the start of the step (where the plant records them).
        let e = p.electrical();
        let powers = |s: &hexafly_sim::State, v: f64, i_b: f64, rotors: &[hexafly_sim::RotorSolution; 6]| {
            let mut out = [0.0; 4];
            for (w, rotor) in s.omega.iter().zip(rotors) {
                let i = m.current(d, v, *w);
                out[0] += rotor.power;
                out[1] += m.resistance * i * i;
                out[2] += m.k_e * m.no_load_current * (w / 10.0).tanh() * w;
            }
            out[3] = b.r_pack * i_b * i_b;
            out
        };
        let w = powers(&s0, e.voltage, e.current, p.rotors());
        shaft += w[0] * dt;
        copper += w[1] * dt;
        friction += w[2] * dt;
        pack_loss += w[3] * dt;
        chemical += b.ocv(s0.charge) * e.current * dt;
    }
    let rotor_ke = ke(&p) - ke0;
    let terminal = p.state().energy;
    let out = shaft + copper + friction + rotor_ke;
    assert!((terminal / out - 1.0).abs() < 2e-3, "terminal {terminal} J against {out} J");
    assert!((chemical / (terminal + pack_loss) - 1.0).abs() < 2e-3, "chemical {chemical} J");
}

#[test]
fn hover_endurance_is_the_pack_energy_over_hover_power() {
    // A hover from a full pack until it is 90 % drawn, at a 5 ms step.
    let mut params = realistic();
    params.ground.contact = Some(false);
    params.ground.effect = Some(false);
    let dt = 5e-3;
    let bat = params.battery.check().unwrap();
    let mut v = Vehicle::new(VehicleParams { plant: params, ..Default::default() }, 10.0).unwrap();
    let u0 = v.nominal_hover_collective();
    let (mut integ, mut t, mut first_power) = (0.0, 0.0, None);
    let q_stop = 0.9 * bat.capacity_c;
    while v.plant().state().charge < q_stop {
        let s = *v.plant().state();
        let e = 10.0 - s.altitude();
        integ += e * dt;
        let u = u0 + 0.3 * e - 0.3 * s.climb_rate() + 0.1 * integ;
        v.step(u, Vector3::zeros(), dt).unwrap();
        t += dt;
        if t > 5.0 && first_power.is_none() {
            let el = v.plant().electrical();
            first_power = Some(el.voltage * el.current);
        }
        assert!(t < 3600.0);
    }
    // Estimate: the energy in the first 90 % of the pack over the hover's
    // electrical power at the start.
    let n = 1000;
    let energy: f64 = (0..n).map(|k| bat.ocv((k as f64 + 0.5) / n as f64 * q_stop) * q_stop / n as f64).sum();
    let estimate = energy / first_power.unwrap();
    assert!((t / estimate - 1.0).abs() < 0.10, "hovered {t} s, estimate {estimate} s");
}

#[test]
fn hover_collective_rises_as_the_pack_drains_by_the_model_amount() {
    let setup = |soc: f64| {
        let mut params = realistic();
        params.ground.effect = Some(false);
        params.battery.initial_soc = soc;
        params
    };
    // The steady hover: the rotor's torque at the trimmed speed sets the
    // motor current and voltage, the pack's sag the bus voltage
    // (V² − E V + 6 R_b V_m I = 0), their ratio the duty, the nominal
    // curve the collective.
    let prediction = |soc: f64, charge: f64| {
        let model = setup(soc).check().unwrap();
        let (m, b) = (model.motor.unwrap(), model.battery.unwrap());
        let omega = Hexacopter::new(model.clone(), 10.0).trim_hover_omega();
        let q = model.rotor.solve(omega, 0.0, 0.0, model.rotor.static_inflow()).torque;
        let i = q / m.k_e + m.no_load_current * (omega / 10.0).tanh();
        let v_m = m.k_e * omega + m.resistance * i;
        let e = b.ocv(charge);
        let v = 0.5 * (e + (e * e - 24.0 * b.r_pack * v_m * i).sqrt());
        let d = v_m / v;
        (1.0 - m.thrust_curve) * d + m.thrust_curve * d * d
    };
    let mut got = Vec::new();
    for soc in [1.0, 0.25] {
        let (v, u) = hover(setup(soc), 15.0, 1e-3);
        let predicted = prediction(soc, v.plant().state().charge);
        assert!((u / predicted - 1.0).abs() < 2e-3, "SoC {soc}: flown {u}, predicted {predicted}");
        println!("SoC {soc}: hover collective flown {u:.4}, predicted {predicted:.4}");
        got.push(u);
    }
    assert!(got[1] / got[0] > 1.05, "the collective rises by {} %", 100.0 * (got[1] / got[0] - 1.0));
    // The paper's plant needs the same collective at any time.
    let (_, paper) = hover(PlantParams::default(), 15.0, 1e-3);
    let u_h = PlantParams::default().check().unwrap().hover_collective(3.0);
    assert!((paper / u_h - 1.0).abs() < 1e-3, "{paper} against {u_h}");
}

/// `PlantModel::max_climb_acceleration` bounds every climb and is nearly
/// reached at full throttle; with the throttle cut the plant falls no
/// faster than gravity. Both plants, in ground effect and out of it.
#[test]
fn full_throttle_climbs_at_most_the_plants_bound_and_a_cut_falls_at_most_g() {
    for (params, altitude) in [(realistic(), 0.4), (realistic(), 3.0), (PlantParams::default(), 3.0)] {
        let model = params.check().unwrap();
        let bound = model.max_climb_acceleration(model.params().mass, altitude);
        let g = model.params().gravity;
        let motor = model.motor.is_some();
        let run = |full: bool| {
            let mut p = Hexacopter::new(model.clone(), altitude);
            let w = if full { model.params().omega_max } else { model.params().omega_min };
            let input = if motor {
                throttle(if full { 1.0 } else { 0.0 })
            } else {
                Inputs { omega_cmd: [w; 6], throttle: [0.0; 6], slide_cmd: [0.0; 2], wind: Vector3::zeros() }
            };
            let dt = 1e-3;
            let (mut lo, mut hi, mut v0) = (f64::INFINITY, f64::NEG_INFINITY, p.state().climb_rate());
            // 0.15 s: from 0.4 m a cut throttle reaches the gear at 0.21 s
            // (and bouncing up, drag adds to gravity).
            for _ in 0..150 {
                p.step(&input, dt).unwrap();
                let v = p.state().climb_rate();
                lo = lo.min((v - v0) / dt);
                hi = hi.max((v - v0) / dt);
                v0 = v;
            }
            (lo, hi)
        };
        let (_, climb) = run(true);
        assert!(climb <= bound, "altitude {altitude}: {climb} m/s² above the bound {bound}");
        // The bound leaves out what only lowers the thrust: the pack's sag
        // under the full-throttle current, the climb's inflow while the
        // motors spin up, and in ground effect the climb out of its
        // strongest part.
        if altitude >= 3.0 {
            assert!(climb >= 0.6 * bound, "altitude {altitude}: the bound {bound} is loose ({climb})");
        }
        let (fall, _) = run(false);
        assert!(fall >= -g, "altitude {altitude}: fell at {fall} m/s²");
    }
}
