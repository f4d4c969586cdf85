//! ArduCopter's altitude controller as shipped, written from ArduPilot's
//! `libraries/AC_AttitudeControl/AC_PosControl.cpp` (`update_z_controller`),
//! `libraries/AC_AttitudeControl/AC_PosControl.h` (the `POSCONTROL_*`
//! defaults), `libraries/AC_WPNav/AC_WPNav.cpp` (the auto-mode limits) and
//! `libraries/AP_Motors/AP_MotorsMulticopter.cpp` (`update_throttle_hover`):
//!
//! - position P (`PSC_POSZ_P`) through the square-root controller, limited
//!   by the vertical acceleration `WPNAV_ACCEL_Z`, plus the trajectory's
//!   climb rate, within `WPNAV_SPEED_UP` / `WPNAV_SPEED_DN`;
//! - velocity P (`PSC_VELZ_P`) to an acceleration target, plus the
//!   trajectory's acceleration;
//! - acceleration PID (`PSC_ACCZ_P/I/D`, `PSC_ACCZ_IMAX`, the error filtered
//!   at `PSC_ACCZ_FLTE`) on the measured vertical acceleration, to throttle
//!   around the hover throttle `MOT_THST_HOVER`; while the motors are at a
//!   limit the integrator only moves towards zero (`AC_PID::update_i`), and
//!   its limit is raised to the hover throttle when that is larger;
//! - hover-throttle learning (`MOT_HOVER_LEARN`): while the climb rate is
//!   below 0.6 m/s and no climb is asked, the hover throttle follows the
//!   throttle with a 10 s time constant, within [0.125, 0.6875].
//!
//! What differs from the aircraft: the vertical acceleration is the
//! measurement's `acc_z` when it has one (the aircraft's IMU), else the
//! derivative of the measured climb rate through a first-order filter; the
//! trajectory's acceleration is the change of
//! the reference rate between samples. `MOT_THST_EXPO` linearisation lives
//! in the plant's mixer (the `realistic` preset inverts it with the default
//! 0.65); battery-voltage compensation (`MOT_BAT_VOLT_MAX/MIN`) is not
//! modelled, since the controllers do not see the pack voltage.

use crate::estimate::Vertical;
use crate::guard::SampleGuard;
use crate::{lowpass_alpha, Controller, Measurement, Telemetry};

/// Parameters, with ArduCopter's defaults and parameter names (SI units:
/// the `cm` of ArduPilot's gains cancel except where noted).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ArduPilotParams {
    /// `PSC_POSZ_P`: position P gain, 1/s.
    pub pos_z_p: f64,
    /// `PSC_VELZ_P`: velocity P gain, 1/s.
    pub vel_z_p: f64,
    /// `PSC_ACCZ_P`: acceleration P gain, throttle per 1000 cm/s² (0.5: 0.05 per m/s²).
    pub acc_z_p: f64,
    /// `PSC_ACCZ_I`: acceleration I gain, throttle per 1000 cm/s² per s.
    pub acc_z_i: f64,
    /// `PSC_ACCZ_D`: acceleration D gain.
    pub acc_z_d: f64,
    /// `PSC_ACCZ_IMAX`: integrator limit, throttle × 1000.
    pub acc_z_imax: f64,
    /// `PSC_ACCZ_FLTE`: acceleration-error filter, Hz.
    pub acc_z_flte_hz: f64,
    /// `WPNAV_SPEED_UP`: climb-rate limit, m/s.
    pub speed_up: f64,
    /// `WPNAV_SPEED_DN`: descent-rate limit, m/s.
    pub speed_down: f64,
    /// `WPNAV_ACCEL_Z`: vertical acceleration limit of the position loop, m/s².
    pub accel_z: f64,
    /// `MOT_HOVER_LEARN`: learn the hover throttle in flight.
    pub hover_learn: bool,
    /// `GRAVITY_MSS`, m/s².
    pub g: f64,
    /// Velocity estimate filter when there is no climb-rate sample, Hz (ours).
    pub vel_cutoff_hz: f64,
    /// Filter on the climb rate's derivative used as the measured vertical
    /// acceleration, Hz (ours).
    pub acc_cutoff_hz: f64,
    /// `MOT_BAT_VOLT_MAX`: pack voltage of full lift, V (0, ArduPilot's
    /// default: no voltage compensation).
    #[cfg_attr(feature = "serde", serde(default))]
    pub bat_volt_max: f64,
    /// `MOT_BAT_VOLT_MIN`: lowest pack voltage compensated for, V (raised to
    /// 0.6 `MOT_BAT_VOLT_MAX` if below).
    #[cfg_attr(feature = "serde", serde(default))]
    pub bat_volt_min: f64,
    /// `MOT_THST_EXPO`: the thrust curve's expo, which shapes the lift lost
    /// with the voltage.
    #[cfg_attr(feature = "serde", serde(default = "thst_expo"))]
    pub thst_expo: f64,
}

fn thst_expo() -> f64 {
    0.65
}

/// `AP_MOTORS_BATT_VOLT_FILT_HZ`: the voltage filter of the lift estimate, Hz.
const BATT_VOLT_FILT_HZ: f64 = 0.5;

impl Default for ArduPilotParams {
    fn default() -> Self {
        Self {
            pos_z_p: 1.0,
            vel_z_p: 5.0,
            acc_z_p: 0.5,
            acc_z_i: 1.0,
            acc_z_d: 0.0,
            acc_z_imax: 800.0,
            acc_z_flte_hz: 20.0,
            speed_up: 2.5,
            speed_down: 1.5,
            accel_z: 1.0,
            hover_learn: true,
            g: 9.80665,
            vel_cutoff_hz: 10.0,
            acc_cutoff_hz: 10.0,
            bat_volt_max: 0.0,
            bat_volt_min: 0.0,
            thst_expo: thst_expo(),
        }
    }
}

impl ArduPilotParams {
    /// ArduCopter's defaults with `PSC_POSZ_P`, `PSC_VELZ_P` and
    /// `PSC_ACCZ_I` from `hexafly tune ardupilot`: the minimum-ITAE search of
    /// `pid-tuned` and the G-controller, on the same flights and grid,
    /// within ArduPilot's ranges.
    pub fn searched() -> Self {
        Self { pos_z_p: 2.6593779167661173, vel_z_p: 7.59816941004555, acc_z_i: 3.0, ..Self::default() }
    }

    /// Refuse parameters outside their ranges (ArduPilot's own where it has them).
    pub fn check(&self) -> Result<(), crate::ControlError> {
        use crate::in_range;
        in_range("pos_z_p", self.pos_z_p, 0.0, 3.0, true)?;
        in_range("vel_z_p", self.vel_z_p, 0.0, 8.0, true)?;
        in_range("acc_z_p", self.acc_z_p, 0.0, 1.5, true)?;
        in_range("acc_z_i", self.acc_z_i, 0.0, 3.0, false)?;
        in_range("acc_z_d", self.acc_z_d, 0.0, 0.4, false)?;
        in_range("acc_z_imax", self.acc_z_imax, 0.0, 1000.0, false)?;
        in_range("acc_z_flte_hz", self.acc_z_flte_hz, 0.0, 100.0, true)?;
        in_range("speed_up", self.speed_up, 0.0, 10.0, true)?;
        in_range("speed_down", self.speed_down, 0.0, 5.0, true)?;
        in_range("accel_z", self.accel_z, 0.0, 5.0, true)?;
        in_range("g", self.g, 0.0, 100.0, true)?;
        in_range("bat_volt_max", self.bat_volt_max, 0.0, 100.0, false)?;
        in_range("bat_volt_min", self.bat_volt_min, 0.0, 100.0, false)?;
        in_range("thst_expo", self.thst_expo, -1.0, 1.0, false)?;
        in_range("vel_cutoff_hz", self.vel_cutoff_hz, 0.0, 1e3, true)?;
        in_range("acc_cutoff_hz", self.acc_cutoff_hz, 0.0, 1e3, true)
    }
}

/// `AP_MOTORS_THST_HOVER_TC`: time constant of the hover-throttle learning, s.
const HOVER_TC: f64 = 10.0;
/// `AP_MOTORS_THST_HOVER_MIN` / `_MAX`: the learned hover throttle's range.
const HOVER_MIN: f64 = 0.125;
/// See [`HOVER_MIN`].
const HOVER_MAX: f64 = 0.6875;
/// ArduCopter learns only below this climb rate, m/s (60 cm/s).
const LEARN_MAX_CLIMB: f64 = 0.6;

/// ArduPilot's square-root controller: P near the target, a constant
/// deceleration `accel` further away, and never faster than reaching the
/// target in one sample.
fn sqrt_controller(error: f64, p: f64, accel: f64, dt: f64) -> f64 {
    let linear = accel / (p * p);
    let out = if error.abs() > linear {
        error.signum() * libm::sqrt(2.0 * accel * (error.abs() - linear / 2.0))
    } else {
        p * error
    };
    if dt > 0.0 {
        out.clamp(-error.abs() / dt, error.abs() / dt)
    } else {
        out
    }
}

/// The ArduCopter altitude controller.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ArduPilotAltitude {
    /// Parameters.
    pub params: ArduPilotParams,
    u_ff: f64,
    hover: f64,
    integ: f64,
    err_f: Option<f64>,
    est: Vertical,
    limited: (bool, bool),
    /// The filtered `V / MOT_BAT_VOLT_MAX` of the lift estimate.
    volt_filt: Option<f64>,
    guard: SampleGuard,
}

impl ArduPilotAltitude {
    /// The controller told hover throttle `u_ff` in [0, 1] (`MOT_THST_HOVER`,
    /// held to [0.125, 0.6875]); the parameters are checked.
    pub fn new(params: ArduPilotParams, u_ff: f64) -> Result<Self, crate::ControlError> {
        params.check()?;
        crate::check_feed_forward(u_ff)?;
        Ok(Self {
            params,
            u_ff,
            hover: u_ff.clamp(HOVER_MIN, HOVER_MAX),
            integ: 0.0,
            err_f: None,
            est: Vertical::default(),
            limited: (false, false),
            volt_filt: None,
            guard: SampleGuard::new(u_ff),
        })
    }

    /// The hover throttle in use (told, then learned).
    pub fn hover_throttle(&self) -> f64 {
        self.hover
    }

    /// `_lift_max` after a pack-voltage sample `v` (1 when compensation is
    /// off or no voltage is known): `f (1 − expo) + expo f²` for the
    /// filtered `f = V / MOT_BAT_VOLT_MAX`, `V` held to [min, max].
    fn lift_max(&mut self, v: f64, dt: f64) -> f64 {
        let p = &self.params;
        let (max, min) = (p.bat_volt_max, p.bat_volt_min.max(0.6 * p.bat_volt_max));
        if !(max > 0.0 && min < max && v.is_finite() && dt.is_finite() && dt > 0.0) {
            return self.volt_filt.map_or(1.0, |f| f * (1.0 - p.thst_expo) + p.thst_expo * f * f);
        }
        let x = v.clamp(min, max) / max;
        let f = match self.volt_filt {
            Some(f) => f + (x - f) * lowpass_alpha(BATT_VOLT_FILT_HZ, dt),
            None => x,
        };
        self.volt_filt = Some(f);
        let lift = f * (1.0 - p.thst_expo) + p.thst_expo * f * f;
        if lift > 0.0 {
            lift
        } else {
            1.0
        }
    }
}

impl Controller for ArduPilotAltitude {
    fn name(&self) -> &str {
        "ardupilot"
    }

    fn reset(&mut self) {
        let (params, u_ff) = (self.params, self.u_ff);
        if let Ok(fresh) = Self::new(params, u_ff) {
            *self = fresh;
        }
    }

    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
        if let Some(t) = self.guard.intercept(m.h, self.u_ff) {
            return t;
        }
        let p = self.params;
        let ok_dt = dt.is_finite() && dt > 0.0;
        let h_ref = if h_ref.is_finite() { h_ref } else { m.h };
        let vel_desired = if h_ref_dot.is_finite() { h_ref_dot } else { 0.0 };
        let x = self.est.update(m, vel_desired, dt, ok_dt, p.vel_cutoff_hz, p.acc_cutoff_hz);
        let (vel, accel_desired) = (x.vel, x.ref_acc);
        // Position → velocity (sqrt controller), → acceleration (P), → throttle (PID).
        let e = h_ref - m.h;
        let vel_target = (sqrt_controller(e, p.pos_z_p, p.accel_z, dt) + vel_desired).clamp(-p.speed_down, p.speed_up);
        let accel_target = p.vel_z_p * (vel_target - vel) + accel_desired;
        // ArduPilot's accel PID works in cm/s² and throttle × 1000.
        let err_cm = 100.0 * (accel_target - x.acc);
        let err = match self.err_f {
            Some(f) => f + (err_cm - f) * lowpass_alpha(p.acc_z_flte_hz, dt),
            None => err_cm,
        };
        self.err_f = Some(err);
        let imax = p.acc_z_imax.max(self.hover * 1000.0);
        // AC_PID: at a motor limit the integrator only moves towards zero.
        let limited = self.limited.0 || self.limited.1;
        let shrinks = (self.integ > 0.0 && err < 0.0) || (self.integ < 0.0 && err > 0.0);
        if ok_dt && (!limited || shrinks) {
            self.integ += p.acc_z_i * err * dt;
        }
        self.integ = self.integ.clamp(-imax, imax);
        let thr = (p.acc_z_p * err + self.integ) * 0.001 + self.hover;
        let u = thr.clamp(0.0, 1.0);
        let u = if u.is_finite() { u } else { self.u_ff };
        self.limited = (thr <= 0.0, thr >= 1.0);
        // Hover-throttle learning, when nothing asks for a climb.
        if p.hover_learn && ok_dt && vel.abs() < LEARN_MAX_CLIMB && vel_desired == 0.0 {
            self.hover = (self.hover + dt / (dt + HOVER_TC) * (u - self.hover)).clamp(HOVER_MIN, HOVER_MAX);
        }
        // Voltage compensation (update_lift_max_from_batt_voltage): the
        // throttle over the lift the sagging pack still gives; the hover
        // learning above works before it, as ArduPilot's does.
        let u = (u / self.lift_max(m.voltage, dt)).min(1.0);
        self.guard.commanded(u);
        Telemetry { u, e, e_dot: vel_desired - vel, u_ff: self.hover, u_feedback: u - self.hover, ..Default::default() }
    }
}
