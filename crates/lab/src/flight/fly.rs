//! The flight loop (one executor, argmin-style): the reference gives
//! `h_d(t)`, the sensor a measurement, the controller a collective (at its
//! own rate, zero-order hold), the vehicle (attitude loop, mixer, plant)
//! steps at the plant rate; observers record.

use crate::common::{FlightStatus, LabError, Reference};
use hexafly_control::{Controller, Measurement, Telemetry};
use hexafly_sim::{SimError, StepStatus, Vehicle, VehicleParams};
use nalgebra::Vector3;
use std::time::Instant;

/// Rates, duration and start of a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightConfig {
    /// Flight duration, s.
    pub duration: f64,
    /// Plant RK4 step, s (default 1 ms).
    pub plant_dt: f64,
    /// Controller sample time, s (default 10 ms).
    pub control_dt: f64,
    /// Start altitude above the ground, m (default 10).
    pub start_altitude: f64,
}

/// Most controller samples one flight may take (the scenario files cap
/// what they record far lower; this bounds what the API accepts).
pub const MAX_FLIGHT_SAMPLES: f64 = 1e9;

impl FlightConfig {
    /// Check the rates and the duration: every value finite and positive,
    /// a control period of at least one plant step, at most
    /// [`MAX_FLIGHT_SAMPLES`] control samples.
    pub fn check(&self) -> Result<(), SimError> {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !(ok(self.duration) && ok(self.plant_dt) && ok(self.control_dt)) {
            return Err(SimError::BadInput("flight duration, plant_dt and control_dt must be finite and > 0"));
        }
        if self.control_dt < self.plant_dt {
            return Err(SimError::BadInput("control_dt must be at least plant_dt"));
        }
        if self.duration / self.control_dt > MAX_FLIGHT_SAMPLES {
            return Err(SimError::BadInput("duration / control_dt must be at most 1e9 control samples"));
        }
        if !(self.start_altitude.is_finite() && self.start_altitude >= 0.0) {
            return Err(SimError::BadInput("start_altitude must be finite and ≥ 0"));
        }
        Ok(())
    }
}

impl Default for FlightConfig {
    fn default() -> Self {
        Self { duration: 20.0, plant_dt: 1e-3, control_dt: 1e-2, start_altitude: 10.0 }
    }
}

/// One controller sample as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Reference relative to the start, m.
    pub h_ref: f64,
    /// True altitude relative to the start, m.
    pub h: f64,
    /// True vertical speed, m/s.
    pub h_dot: f64,
    /// Measured altitude relative to the start (NaN when missing), m.
    pub h_meas: f64,
    /// Collective.
    pub u: f64,
    /// Shaft power of all rotors, W.
    pub power: f64,
    /// Rules in the rule base.
    pub rules: usize,
    /// Sliding variable σ.
    pub sigma: f64,
    /// α1..α3.
    pub alpha: [f64; 3],
    /// The command's feed-forward part.
    pub u_ff: f64,
    /// The conventional feedback part (u_ARC for the G-controller).
    pub u_arc: f64,
    /// The robust term.
    pub u_robust: f64,
    /// The rule base's signed part; before clipping
    /// `u = u_ff + u_arc + u_robust + u_fuzzy`.
    pub u_fuzzy: f64,
    /// Controller step compute time, ns.
    pub step_ns: u64,
    /// Pack terminal voltage, V (0 without a pack).
    pub voltage: f64,
    /// Pack current, A (0 without a pack).
    pub current: f64,
    /// Pack state of charge (0 without a pack).
    pub soc: f64,
    /// Energy drawn from the pack since the start, Wh (0 without a pack).
    pub energy_wh: f64,
    /// Whether the landing gear touches the ground.
    pub on_ground: bool,
}

/// Something the flight loop calls at every controller sample.
pub trait Observer {
    /// A new sample.
    fn observe(&mut self, s: &Sample, telemetry: &Telemetry, vehicle: &Vehicle);
}

/// What comes out of a flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// The samples.
    pub samples: Vec<Sample>,
    /// Whether the vehicle touched the ground (or the flight diverged).
    pub crashed: bool,
    /// Why the simulation stopped early with a non-finite state, if it did
    /// (the flight counts as failed; nothing non-finite is recorded).
    pub diverged: Option<String>,
    /// What ended a crashed flight, in the plant's words.
    pub crash_cause: Option<&'static str>,
    /// Whether the plant carries a pack (its samples hold voltage, current, charge).
    pub battery: bool,
    /// Every touchdown on the landing gear: (time, descent speed m/s).
    pub touchdowns: Vec<(f64, f64)>,
    /// When the pack became empty, s.
    pub pack_empty_at: Option<f64>,
}

impl Flight {
    /// How the flight ended.
    pub fn status(&self) -> FlightStatus {
        if self.diverged.is_some() {
            FlightStatus::Diverged
        } else if self.crashed {
            FlightStatus::Crashed
        } else {
            FlightStatus::Ok
        }
    }
}

/// Hooks that act on the vehicle and the measurement during a flight
/// (disturbances, faults, sensors). The nominal flight uses [`Nominal`].
pub trait Environment {
    /// Wind in earth axes at time `t` (m/s), and any change to the vehicle
    /// (faults, payload) due at `t`.
    fn before_step(&mut self, t: f64, vehicle: &mut Vehicle) -> Vector3<f64>;
    /// The measurement the controller sees of true altitude `h` and speed `h_dot`.
    fn measure(&mut self, t: f64, h: f64, h_dot: f64) -> Measurement;
}

/// No wind, ideal sensors.
#[derive(Debug, Clone, Copy, Default)]
pub struct Nominal;

impl Environment for Nominal {
    fn before_step(&mut self, _t: f64, _v: &mut Vehicle) -> Vector3<f64> {
        Vector3::zeros()
    }
    fn measure(&mut self, _t: f64, h: f64, h_dot: f64) -> Measurement {
        Measurement { h, h_dot }
    }
}

/// Fly `controller` on `reference`. Altitudes are relative to the start.
pub fn fly(
    vehicle_params: &VehicleParams,
    config: &FlightConfig,
    reference: &Reference,
    controller: &mut dyn Controller,
    env: &mut dyn Environment,
    observers: &mut [&mut dyn Observer],
) -> Result<Flight, SimError> {
    config.check()?;
    let mut vehicle = Vehicle::new(vehicle_params.clone(), config.start_altitude)
        .map_err(|_| SimError::BadInput("invalid vehicle parameters"))?;
    // Altitudes are relative to the start: the start altitude, or the
    // reference point's height when resting on the landing gear.
    let h0 = vehicle.plant().state().altitude();
    let battery = vehicle.plant().model().battery.is_some();
    let per = (config.control_dt / config.plant_dt).round().max(1.0) as usize;
    let n_ctrl = (config.duration / config.control_dt).round() as usize;
    let mut samples = Vec::with_capacity(n_ctrl + 1);
    let mut crashed = false;
    let mut u = vehicle.nominal_hover_collective();
    let mut pack_empty_at = None;
    for k in 0..n_ctrl {
        let t = k as f64 * config.control_dt;
        let s = *vehicle.plant().state();
        let (h, h_dot) = (s.altitude() - h0, s.climb_rate());
        let m = env.measure(t, h, h_dot);
        let (r, r_dot) = (reference.value(t), reference.rate(t));
        let start = Instant::now();
        let tel = controller.step(r, r_dot, &m, config.control_dt);
        let step_ns = start.elapsed().as_nanos() as u64;
        u = if tel.u.is_finite() { tel.u } else { u };
        let sample = Sample {
            t,
            h_ref: r,
            h,
            h_dot,
            h_meas: m.h,
            u,
            power: vehicle.plant().shaft_power(),
            rules: tel.rules,
            sigma: tel.sigma,
            alpha: tel.alpha,
            u_ff: tel.u_ff,
            u_arc: tel.u_feedback,
            u_robust: tel.u_robust,
            u_fuzzy: tel.u_fuzzy,
            step_ns,
            voltage: 0.0,
            current: 0.0,
            soc: 0.0,
            energy_wh: 0.0,
            on_ground: vehicle.plant().in_contact(),
        };
        let sample = if battery {
            let el = vehicle.plant().electrical();
            Sample {
                voltage: el.voltage,
                current: el.current,
                soc: vehicle.plant().soc().unwrap_or(0.0),
                energy_wh: s.energy / 3600.0,
                ..sample
            }
        } else {
            sample
        };
        if battery && pack_empty_at.is_none() && vehicle.plant().pack_empty() {
            pack_empty_at = Some(t);
        }
        for o in observers.iter_mut() {
            o.observe(&sample, &tel, &vehicle);
        }
        samples.push(sample);
        for j in 0..per {
            let tp = t + j as f64 * config.plant_dt;
            let wind = env.before_step(tp, &mut vehicle);
            match vehicle.step(u, wind, config.plant_dt) {
                Ok(StepStatus::Flying) => {}
                Ok(StepStatus::Crashed) => {
                    crashed = true;
                    break;
                }
                Err(e @ SimError::NonFinite { .. }) => {
                    return Ok(Flight {
                        samples,
                        crashed: true,
                        diverged: Some(e.to_string()),
                        crash_cause: None,
                        battery,
                        touchdowns: vehicle.plant().touchdowns().to_vec(),
                        pack_empty_at,
                    });
                }
                Err(e) => return Err(e),
            }
        }
        if crashed {
            break;
        }
    }
    Ok(Flight {
        samples,
        crashed,
        diverged: None,
        crash_cause: vehicle.plant().crash_cause(),
        battery,
        touchdowns: vehicle.plant().touchdowns().to_vec(),
        pack_empty_at,
    })
}

/// The exact hover feed-forward of the table's flights: the default
/// vehicle's hover collective at the default start altitude.
pub fn nominal_hover() -> Result<f64, LabError> {
    Vehicle::new(VehicleParams::default(), FlightConfig::default().start_altitude)
        .map(|v| v.nominal_hover_collective())
        .map_err(|e| LabError::Invalid(e.to_string()))
}
