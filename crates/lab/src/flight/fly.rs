//! A recorded flight: a controller in the [`Stepper`] loop (one executor,
//! argmin-style), every control sample kept, observers called at each.

use super::stepper::{Environment, FlightConfig, Outcome, Stepper};
use crate::common::{FlightStatus, LabError, Reference};
use hexafly_control::{Controller, Telemetry};
use hexafly_sim::{SimError, Vehicle, VehicleParams};
use std::time::Instant;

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
    /// Why the controller's side ended the flight (a hardware-in-the-loop
    /// link that stopped answering), if it did.
    pub failure: Option<String>,
}

impl Flight {
    /// How the flight ended.
    pub fn status(&self) -> FlightStatus {
        if self.failure.is_some() {
            FlightStatus::Failed
        } else if self.diverged.is_some() {
            FlightStatus::Diverged
        } else if self.crashed {
            FlightStatus::Crashed
        } else {
            FlightStatus::Ok
        }
    }
}

/// Fly `controller` on `reference`, recording every control sample.
/// Altitudes are relative to the start (see [`Stepper::new`]).
pub fn fly(
    vehicle_params: &VehicleParams,
    config: &FlightConfig,
    reference: &Reference,
    controller: &mut dyn Controller,
    env: &mut dyn Environment,
    observers: &mut [&mut dyn Observer],
) -> Result<Flight, SimError> {
    fly_until(vehicle_params, config, reference, controller, env, observers, &mut || None)
}

/// [`fly`], asking `failed` after every controller step whether the
/// controller's side has failed; a cause ends the flight there, as
/// [`FlightStatus::Failed`], with the samples up to it.
pub fn fly_until(
    vehicle_params: &VehicleParams,
    config: &FlightConfig,
    reference: &Reference,
    controller: &mut dyn Controller,
    env: &mut dyn Environment,
    observers: &mut [&mut dyn Observer],
    failed: &mut dyn FnMut() -> Option<String>,
) -> Result<Flight, SimError> {
    let mut st = Stepper::new(vehicle_params, config, reference.clone(), env, ())?;
    let battery = st.vehicle().plant().model().battery.is_some();
    let mut samples = Vec::with_capacity(st.horizon() + 1);
    let mut pack_empty_at = None;
    let (mut crashed, mut diverged, mut failure) = (false, None, None);
    while !st.done() {
        let x = st.sense();
        let start = Instant::now();
        let tel = controller.step(x.h_ref, x.h_ref_rate, &x.measurement, config.control_dt);
        let step_ns = start.elapsed().as_nanos() as u64;
        failure = failed();
        if failure.is_some() {
            break;
        }
        let u = if tel.u.is_finite() { tel.u } else { st.last_command() };
        let vehicle = st.vehicle();
        let plant = vehicle.plant();
        let mut sample = Sample {
            t: x.t,
            h_ref: x.h_ref,
            h: x.h,
            h_dot: x.h_dot,
            h_meas: x.measurement.h,
            u,
            power: plant.shaft_power(),
            rules: tel.rules,
            sigma: tel.sigma,
            alpha: tel.alpha,
            u_ff: tel.u_ff,
            u_arc: tel.u_feedback,
            u_robust: tel.u_robust,
            u_fuzzy: tel.u_fuzzy,
            step_ns,
            on_ground: plant.in_contact(),
            ..Sample::default()
        };
        if battery {
            let el = plant.electrical();
            sample.voltage = el.voltage;
            sample.current = el.current;
            sample.soc = plant.soc().unwrap_or(0.0);
            sample.energy_wh = plant.state().energy / 3600.0;
            if pack_empty_at.is_none() && plant.pack_empty() {
                pack_empty_at = Some(x.t);
            }
        }
        for o in observers.iter_mut() {
            o.observe(&sample, &tel, vehicle);
        }
        samples.push(sample);
        match st.step(u)?.outcome {
            Outcome::Flying => {}
            Outcome::Crashed => {
                crashed = true;
                break;
            }
            Outcome::Diverged(why) => {
                (crashed, diverged) = (true, Some(why));
                break;
            }
        }
    }
    let plant = st.vehicle().plant();
    // A diverged or failed flight has no crash cause in the plant's words.
    let crash_cause = if diverged.is_none() && failure.is_none() { plant.crash_cause() } else { None };
    Ok(Flight {
        samples,
        crashed,
        diverged,
        crash_cause,
        battery,
        touchdowns: plant.touchdowns().to_vec(),
        pack_empty_at,
        failure,
    })
}

/// The exact hover feed-forward of the table's flights: the default
/// vehicle's hover collective at the default start altitude.
pub fn nominal_hover() -> Result<f64, LabError> {
    Vehicle::new(VehicleParams::default(), FlightConfig::default().start_altitude)
        .map(|v| v.nominal_hover_collective())
        .map_err(|e| LabError::Invalid(e.to_string()))
}
