//! Scenario files, disturbances, faults, sensors and campaigns.

use hexafly_control::Telemetry;
use hexafly_lab::campaign::{self, Campaign, Options};
use hexafly_lab::common::{FlightStatus, LabError};
use hexafly_lab::experiment::scenario::Scenario;
use hexafly_lab::flight::{fly, Observer, Sample};
use hexafly_sim::Vehicle;
use std::path::{Path, PathBuf};

fn scenario(text: &str) -> Result<Scenario, LabError> {
    Scenario::parse_str(text, Path::new("inline.toml"))
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

#[test]
fn every_shipped_scenario_file_loads() {
    let mut n = 0;
    for entry in std::fs::read_dir(repo("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            // A campaign file says so in its name; every other file is a scenario.
            if path.file_stem().is_some_and(|s| s.to_string_lossy().starts_with("campaign")) {
                Campaign::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            } else {
                Scenario::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
            n += 1;
        }
    }
    assert!(n >= 15, "{n} scenario files");
}

/// A short mission on the realistic plant: off the gear to 2 m, a 1 kg
/// payload at 8 s, dropped at 14 s, down onto the gear by 20 s.
const SHORT_MISSION: &str = r#"
duration = 24.0
controllers = ["g-controller", "pid-tuned", "constant"]
[rates]
start_altitude = 0.0
[plant]
preset = "realistic"
[reference]
kind = "mission"
[[reference.segment]]
until = 1.0
level = 0.0
[[reference.segment]]
until = 5.0
level = 2.0
[[reference.segment]]
until = 16.0
level = 2.0
[[reference.segment]]
until = 21.0
level = 0.0
[[payload]]
time = 8.0
mass = 1.0
[[payload]]
time = 14.0
mass = 0.0
"#;

#[test]
fn a_short_mission_takes_off_carries_and_lands() {
    let scn = scenario(SHORT_MISSION).unwrap();
    assert!(scn.is_mission());
    let events = scn.events();
    assert_eq!(events.iter().map(|e| e.label.as_str()).collect::<Vec<_>>(), ["payload 1 kg", "payload dropped"]);
    for (row, f) in hexafly_lab::experiment::scenario::fly_scenario(&scn).unwrap() {
        let m = hexafly_lab::flight::mission_row("short", &row.controller, &f, &events, 24.0);
        assert!(f.battery && f.samples[0].on_ground, "starts on the gear");
        let last = f.samples.last().unwrap();
        assert!(last.soc < 1.0 && last.energy_wh > 0.0);
        if row.controller == "constant" {
            // Told the nominal hover collective of an uncalibrated thrust curve, it never leaves the ground.
            assert!(m.status.starts_with("on the ground at"), "{}", m.status);
            continue;
        }
        assert_eq!(m.status, "ok", "{}", row.controller);
        assert!(last.h.abs() < 0.02, "{} ends at the resting height: {}", row.controller, last.h);
        let td = m.touchdown_mps.unwrap();
        assert!(td > 0.0 && td < 1.0, "{}: touchdown {td} m/s", row.controller);
        assert!(m.events.iter().all(|e| e.recovery_s.is_some()), "{}: {:?}", row.controller, m.events);
        // Energy drawn: a hover of 3-4 kg for 20 s is 1.5-3 Wh.
        assert!((1.0..4.0).contains(&m.energy_wh.unwrap()), "{}: {:?} Wh", row.controller, m.energy_wh);
    }
}

#[test]
fn a_flight_config_out_of_range_is_an_error_not_a_hang() {
    use hexafly_lab::common::Reference;
    use hexafly_lab::flight::{FlightConfig, Nominal};
    let mut c = hexafly_control::ConstantCollective { u: 0.5 };
    let r = Reference::Constant { level: 0.0 };
    for cfg in [
        FlightConfig { control_dt: 0.0, ..Default::default() },
        FlightConfig { plant_dt: f64::NAN, ..Default::default() },
        FlightConfig { control_dt: 1e-4, plant_dt: 1e-3, ..Default::default() },
        FlightConfig { duration: 1e300, ..Default::default() },
        FlightConfig { start_altitude: -1.0, ..Default::default() },
    ] {
        let e = fly(&Default::default(), &cfg, &r, &mut c, &mut Nominal, &mut []).unwrap_err();
        assert!(matches!(e, hexafly_sim::SimError::BadInput(_)), "{cfg:?}: {e}");
    }
}

#[test]
fn bad_mission_files_name_the_key() {
    let e = scenario("[rates]\nstart_altitude = 0.0\n[reference]\nkind = \"constant\"\nlevel = 1.0\n").unwrap_err();
    assert!(
        e.to_string().contains("rates.start_altitude (0 needs plant.ground.contact) should be in (0, 10000]"),
        "{e}"
    );
    let e = scenario("[reference]\nkind = \"mission\"\n[[reference.segment]]\nuntil = 5.0\nlevel = 1.0\n[[reference.segment]]\nuntil = 4.0\nlevel = 1.0\n").unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: reference.segment[1].until should be in (5, 1000000], but is 4");
    let e = scenario("[reference]\nkind = \"constant\"\nlevel = 1.0\n[[payload]]\ntime = 5.0\nmass = 1.0\n[[payload]]\ntime = 2.0\nmass = 0.0\n").unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: payload[1].time should be in [5, 20], but is 2");
    let e = scenario(
        "[reference]\nkind = \"constant\"\nlevel = 1.0\n[plant]\npreset = \"realistic\"\n[plant.motor]\nkv = -3.0\n",
    )
    .unwrap_err();
    assert!(e.to_string().contains("plant.motor.kv should be in [1, 100000], but is -3"), "{e}");
    let e = scenario("[reference]\nkind = \"constant\"\nlevel = 1.0\n[plant]\npreset = \"lifelike\"\n").unwrap_err();
    assert!(e.to_string().contains("unknown variant `lifelike`"), "{e}");
    let e = scenario("[rates]\nstart_altitude = 0.1\n[reference]\nkind = \"constant\"\nlevel = 1.0\n[plant]\npreset = \"realistic\"\n").unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: rates.start_altitude should be 0 (resting on the landing gear) or at least plant.ground.gear_height = 0.2 m (the feet clear of the ground), but is 0.1");
    // A vehicle that cannot hover is a named refusal, on either preset.
    for plant in ["mass = 8.0", "preset = \"realistic\"\n[plant.motor]\nkv = 50.0", "gravity = 30.0"] {
        let e = scenario(&format!("[reference]\nkind = \"constant\"\nlevel = 1.0\n[plant]\n{plant}\n")).unwrap_err();
        assert!(e.to_string().contains("the designed vehicle cannot hover"), "{plant}: {e}");
    }
    let e = scenario("[reference]\nkind = \"constant\"\nlevel = 1.0\n[plant]\nmass = 8.0\n").unwrap_err();
    assert_eq!(
        e.to_string(),
        "inline.toml: plant: the designed vehicle cannot hover: its weight m g = 78.48 N needs a hover collective of 1.275, but its rotors give at most 6 T_max = 61.55 N at collective 1; lighten it (plant.mass) or give it stronger rotors"
    );
}

/// Issue 25's sweep: a degenerate plant (a vanishing arm or rotor, no drag
/// torque for yaw) is a named refusal, not a mixer panic; the shortest
/// flight is the one the message states; both ways of naming controllers
/// at once get a message that says so.
#[test]
fn degenerate_plants_and_mixed_controller_forms_are_named_refusals() {
    let flight = "[reference]\nkind = \"constant\"\nlevel = 1.0\n";
    for (plant, expect) in [
        ("arm = 1e-300", "plant.arm should be in [0.01, 10], but is 1e-300"),
        ("arm = 0.005", "plant.arm should be in [0.01, 10], but is 0.005"),
        ("radius = 1e-300", "plant.radius should be in [0.01, 5], but is 1e-300"),
        (
            "cd0 = 0.0\nk_ind = 0.0",
            "plant.cd0 should be in (0, inf) when k_ind = 0 (without a drag torque the mixer cannot command yaw), but is 0",
        ),
    ] {
        let e = scenario(&format!("{flight}[plant]\n{plant}\n")).unwrap_err();
        assert!(e.to_string().contains(expect), "{plant}: {e}");
    }
    // Either drag alone gives the mixer its yaw: both are accepted.
    for plant in ["cd0 = 0.0", "k_ind = 0.0"] {
        scenario(&format!("duration = 0.5\n{flight}[plant]\n{plant}\n")).unwrap();
    }
    for d in ["0.015", "0.0199"] {
        let e = scenario(&format!("duration = {d}\n{flight}")).unwrap_err();
        assert!(e.to_string().contains("at least two control periods (2 / rates.control_hz = 0.02 s)"), "{d}: {e}");
    }
    scenario(&format!("duration = 0.02\n{flight}")).unwrap();
    let e = scenario(&format!("controllers = [\"px4\"]\n{flight}[controllers.px4]\nz_p = 1.0\n")).unwrap_err();
    assert!(e.to_string().contains("line 5: the controllers are given twice"), "{e}");
}

#[test]
fn bad_scenarios_name_the_key_and_the_range() {
    let e = scenario("[reference]\nkind = \"constant\"\nlevel = 1.0\n[wind]\nturbulance = \"light\"\n").unwrap_err();
    assert!(e.to_string().contains("unknown field `turbulance`"), "{e}");
    let e = scenario("[reference]\nkind = \"constant\"\nlevel = \"high\"\n").unwrap_err();
    assert!(e.to_string().contains("invalid type"), "{e}");
    let e = scenario("duration = -1.0\n[reference]\nkind = \"constant\"\nlevel = 1.0\n").unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: duration should be in (0, 3600], but is -1");
    let e =
        scenario("[reference]\nkind = \"constant\"\nlevel = 1.0\n[[fault]]\ntime = 1.0\nrotor = 7\nefficiency = 0.0\n")
            .unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: fault[0].rotor should be in [0, 5], but is 7");
    let e = scenario("[reference]\nkind = \"constant\"\nlevel = 1.0\n[plant]\nmass = 0.0\n").unwrap_err();
    assert!(e.to_string().contains("plant.mass should be in [0.001, 10000], but is 0"), "{e}");
    let e = scenario("[reference]\nkind = \"csv\"\nfile = \"no-such.csv\"\n").unwrap_err();
    assert!(e.to_string().contains("no-such.csv: cannot read"), "{e}");
    let e = scenario("[reference]\nkind = \"wobble\"\n").unwrap_err();
    assert!(e.to_string().contains("unknown variant `wobble`"), "{e}");
    let e = scenario("controllers = [\"lqr\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n").unwrap_err();
    assert!(e.to_string().contains("controllers[0] should be one of g-controller, pid-paper"), "{e}");
}

#[test]
fn single_rotor_loss_in_hover_is_survivable() {
    // Hover at the start altitude; rotor 0 lost at 2 s; the allocator
    // redistributes its thrust over the other five.
    let text = "duration = 12.0\ncontrollers = [\"g-controller\", \"pid-tuned\", \"px4\"]\n[reference]\nkind = \"constant\"\nlevel = 0.0\n[[fault]]\ntime = 2.0\nrotor = 0\nefficiency = 0.0\n";
    let scn = scenario(text).unwrap();
    for (row, f) in hexafly_lab::experiment::scenario::fly_scenario(&scn).unwrap() {
        assert_eq!(row.status, FlightStatus::Ok, "{}", row.controller);
        let loss = f.samples.iter().filter(|s| s.t >= 2.0).map(|s| -s.h).fold(0.0, f64::max);
        println!("{}: altitude loss after losing rotor 0: {loss:.3} m", row.controller);
        assert!(loss < 0.5, "{}: lost {loss} m", row.controller);
        let last = f.samples.last().unwrap();
        assert!(last.h.abs() < 0.1, "{}: back at the set point ({})", row.controller, last.h);
    }
}

struct NoNan;
impl Observer for NoNan {
    fn observe(&mut self, s: &Sample, t: &Telemetry, v: &Vehicle) {
        assert!(t.u.is_finite() && s.u.is_finite(), "collective at {}", s.t);
        assert!(v.commanded_thrusts().iter().all(|x| x.is_finite()), "rotor commands at {}", s.t);
    }
}

#[test]
fn a_nan_sensor_sample_never_reaches_a_rotor_command() {
    let text = "[reference]\nkind = \"sine\"\namplitude = 1.0\nfreq = 0.1\n[sensors.altitude]\ndropout = 0.3\nnoise = 0.02\n[sensors.climb_rate]\ndropout = 0.5\n";
    let scn = scenario(text).unwrap();
    let u_ff = scn.feed_forward();
    for &(name, _) in &scn.controllers {
        let mut c = hexafly_lab::common::controller(name, u_ff).unwrap();
        let mut env = scn.environment();
        let f = fly(&scn.flown, &scn.config, &scn.reference, c.as_mut(), &mut env, &mut [&mut NoNan]).unwrap();
        assert!(f.samples.iter().any(|s| s.h_meas.is_nan()), "dropouts happened");
        assert!(!f.crashed, "{name} survives 30 % dropouts");
    }
}

#[test]
fn campaign_results_do_not_depend_on_jobs_and_shards_merge_exactly() {
    let c = Campaign::load(&repo("scenarios/campaign.toml")).unwrap();
    let opts = |jobs, shard| Options { runs: Some(12), seed: Some(7), jobs: Some(jobs), shard, progress: false };
    let one = c.fly(&opts(1, None)).unwrap();
    let two = c.fly(&opts(2, None)).unwrap();
    assert_eq!(one, two);
    let dir = std::env::temp_dir().join(format!("hexafly-campaign-{}", std::process::id()));
    let (d1, d2) = (dir.join("j1"), dir.join("j2"));
    let whole = c.identity(&opts(1, None));
    campaign::write(&d1, &one, &whole).unwrap();
    campaign::write(&d2, &two, &whole).unwrap();
    assert_eq!(std::fs::read(d1.join("summary.json")).unwrap(), std::fs::read(d2.join("summary.json")).unwrap());
    let s0 = c.fly(&opts(2, Some((0, 2)))).unwrap();
    let s1 = c.fly(&opts(1, Some((1, 2)))).unwrap();
    campaign::write(&dir.join("s0"), &s0, &c.identity(&opts(2, Some((0, 2))))).unwrap();
    campaign::write(&dir.join("s1"), &s1, &c.identity(&opts(1, Some((1, 2))))).unwrap();
    let (merged, id) = campaign::merge(&[dir.join("s1"), dir.join("s0")]).unwrap();
    assert_eq!(merged, one);
    assert_eq!(id, whole, "the merged identity is the unsharded one");
    // Refusals: a shard twice, a missing shard, a shard of another seed.
    let e = campaign::merge(&[dir.join("s0"), dir.join("s0")]).unwrap_err().to_string();
    assert!(e.contains("are both shard 0 of 2"), "{e}");
    let e = campaign::merge(&[dir.join("s1")]).unwrap_err().to_string();
    assert!(e.contains("missing shard 0 of 2"), "{e}");
    let other = Options { seed: Some(8), ..opts(1, Some((0, 2))) };
    campaign::write(&dir.join("x0"), &s0, &c.identity(&other)).unwrap();
    let e = campaign::merge(&[dir.join("x0"), dir.join("s1")]).unwrap_err().to_string();
    assert!(e.contains("is from another campaign") && e.contains("seed 8"), "{e}");
    std::fs::remove_file(dir.join("x0").join("runs.csv")).unwrap();
    let e = campaign::merge(&[dir.join("x0"), dir.join("s1")]).unwrap_err().to_string();
    assert!(e.contains("incomplete shard folder: no runs.csv"), "{e}");
    campaign::write(&dir.join("m"), &merged, &id).unwrap();
    for f in ["summary.json", "runs.csv", "shard.json"] {
        assert_eq!(std::fs::read(dir.join("m").join(f)).unwrap(), std::fs::read(d1.join(f)).unwrap(), "{f}");
    }
}

#[test]
fn payload_step_is_trimmed_by_the_sliding_masses() {
    let text = "duration = 15.0\ncontrollers = [\"px4\"]\n[reference]\nkind = \"constant\"\nlevel = 0.0\n[payload]\ntime = 2.0\nmass = 1.5\noffset = [0.03, 0.0, 0.0]\n";
    let scn = scenario(text).unwrap();
    let (row, f) = hexafly_lab::experiment::scenario::fly_scenario(&scn).unwrap().remove(0);
    assert_eq!(row.status, FlightStatus::Ok);
    assert!(f.samples.last().unwrap().h.abs() < 0.05, "px4's integrator takes up the new weight");
}

/// Time is exact at any dividing pair of rates: a free fall from 10 m
/// (collective 0) reaches the ground at the same time at 1000/100 Hz and
/// at 900/300 Hz (within one control period), no sooner than a vacuum
/// free fall (√(2h/g) = 1.43 s). A pair that does not divide is refused.
#[test]
fn free_fall_time_does_not_depend_on_the_rates() {
    let fall = |plant: f64, control: f64| {
        let scn = scenario(&format!(
            "duration = 5.0\ncontrollers = [\"constant\"]\n[constant]\nu = 0.0\n[rates]\nplant_hz = {plant}\ncontrol_hz = {control}\n[reference]\nkind = \"constant\"\nlevel = 0.0\n"
        ))
        .unwrap();
        let (_, f) = hexafly_lab::experiment::scenario::fly_scenario(&scn).unwrap().remove(0);
        assert!(f.crashed);
        f.samples.len() as f64 / control
    };
    let (a, b) = (fall(1000.0, 100.0), fall(900.0, 300.0));
    assert!((a - b).abs() <= 0.011, "ground at {a} s and {b} s");
    assert!(a >= (2.0 * 10.0 / 9.81f64).sqrt() && a < 2.5, "{a}");
    let e = scenario("[rates]\nplant_hz = 1000.0\ncontrol_hz = 300.0\n[reference]\nkind = \"constant\"\nlevel = 0.0\n")
        .unwrap_err();
    assert!(e.to_string().contains("rates.control_hz should divide rates.plant_hz"), "{e}");
}

#[test]
fn bad_accelerometer_and_estimator_tables_name_the_key() {
    let base = "[reference]\nkind = \"constant\"\nlevel = 1.0\n";
    // At least ten control periods (the discrete filter diverges below two).
    let e = scenario(&format!("{base}[sensors.estimator]\ntime_constant = 0.05\n")).unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: sensors.estimator.time_constant should be in [0.1, 30], but is 0.05");
    let e =
        scenario(&format!("[rates]\ncontrol_hz = 50.0\n{base}[sensors.estimator]\ntime_constant = 0.1\n")).unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: sensors.estimator.time_constant should be in [0.2, 30], but is 0.1");
    let e = scenario(&format!("{base}[sensors.estimator]\ntime_constant = 31.0\n")).unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: sensors.estimator.time_constant should be in [0.1, 30], but is 31");
    let e = scenario(&format!("{base}[sensors.estimator]\ntau = 5.0\n")).unwrap_err();
    assert!(e.to_string().contains("unknown field `tau`"), "{e}");
    let e = scenario(&format!("{base}[sensors.accelerometer]\nnoise = -0.1\n")).unwrap_err();
    assert_eq!(e.to_string(), "inline.toml: sensors.accelerometer.noise should be in [0, 10], but is -0.1");
    // Without its table there is no accelerometer; with it, there is one.
    let s = scenario(base).unwrap();
    assert!(!s.sensors.accelerometer.enabled && s.sensors.estimator.is_none());
    let s = scenario(&format!("{base}[sensors.accelerometer]\nnoise = 0.1\n[sensors.estimator]\n")).unwrap();
    assert!(s.sensors.accelerometer.enabled && s.is_random());
    assert_eq!(s.sensors.estimator.map(|e| e.time_constant), Some(hexafly_control::INAV_TC_Z));
}

/// Σ|Δu| over a flight and the RMSE of the true error from `t0` s on.
fn effort_and_rmse(f: &hexafly_lab::flight::Flight, t0: f64) -> (f64, f64) {
    let effort = f.samples.windows(2).map(|w| (w[1].u - w[0].u).abs()).sum();
    let late: Vec<f64> = f.samples.iter().filter(|s| s.t >= t0).map(|s| (s.h_ref - s.h).powi(2)).collect();
    (effort, (late.iter().sum::<f64>() / late.len() as f64).sqrt())
}

#[test]
fn the_navigation_filter_stops_a_noisy_altitude_from_banging_the_collective() {
    // 1 m steps with 2 cm altitude noise and no climb-rate sensor: every
    // controller differentiates the noise; with an accelerometer fused by
    // the complementary filter the collective is calm and, once the filter
    // has learnt the accelerometer's bias (a triple pole at 1/τ = 0.2/s:
    // about 40 s), the tracking better.
    let noisy = "duration = 70.0\ncontrollers = [\"g-controller\", \"pid-tuned\", \"px4\", \"ardupilot\"]\n\
        [reference]\nkind = \"steps\"\nsteps = [[0, 0], [10, 1], [25, 0], [40, -1], [55, 0]]\n\
        [sensors]\nseed = 4\n[sensors.altitude]\nnoise = 0.02\n[sensors.climb_rate]\nenabled = false\n";
    let fused = format!("{noisy}[sensors.accelerometer]\nnoise = 0.1\nbias = 0.05\n[sensors.estimator]\n");
    let (a, b) = (scenario(noisy).unwrap(), scenario(&fused).unwrap());
    for &(name, _) in &a.controllers {
        let fly_in = |s: &Scenario| {
            let mut c = hexafly_lab::common::controller(name, s.feed_forward()).unwrap();
            let f = fly(&s.flown, &s.config, &s.reference, c.as_mut(), &mut s.environment(), &mut []).unwrap();
            assert!(f.failure.is_none() && !f.crashed, "{name}");
            effort_and_rmse(&f, 40.0)
        };
        let ((e0, r0), (e1, r1)) = (fly_in(&a), fly_in(&b));
        assert!(e1 < 0.1 * e0, "{name}: effort {e1} with the filter, {e0} without");
        assert!(r1 < r0, "{name}: RMSE {r1} with the filter, {r0} without");
    }
}
