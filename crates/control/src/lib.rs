//! # hexafly-control
//!
//! Altitude controllers behind one small [`Controller`] trait: the
//! G-controller of the paper ([`GController`]: sliding surface with
//! self-organising α, robust term, and a GENEFIS rule base learning by the
//! sliding-mode law), a parallel [`Pid`] (the `pid-paper` and `pid-tuned`
//! baselines) and PX4's altitude cascade ([`Px4Altitude`]). The repository's
//! `docs/controller.md` describes them, with what is the paper's and what
//! is ours.
//!
//! `no_std` + `alloc`: the G-controller's rule base is sized at
//! construction; a step allocates nothing. Controllers know no plant: a
//! measurement and a reference come in, a collective `u ∈ [0, 1]` and a
//! telemetry record go out. A NaN or missing measurement is held for a few
//! samples, then the controller fails safe (a gentle descent command).

//!
//! Step the G-controller in a loop of your own (see also
//! `examples/own_loop.rs`):
//!
//! ```
//! use hexafly_control::{Controller, GController, GControllerParams, Measurement};
//!
//! let mut c = GController::<f64>::new(GControllerParams::default(), 0.478).unwrap();
//! let (mut h, mut v) = (0.0f64, 0.0f64);
//! for _ in 0..500 {
//!     // A point mass of 3 kg with 61.5 N at full collective.
//!     let tel = c.step(1.0, 0.0, &Measurement::new(h, v), 0.01);
//!     v += (tel.u * 61.5 / 3.0 - 9.81) * 0.01;
//!     h += v * 0.01;
//! }
//! assert!((h - 1.0).abs() < 0.05, "h = {h}");
//! ```

#![no_std]
#![warn(missing_docs)]

extern crate alloc;

mod ardupilot;
mod error;
mod estimate;
mod gcontroller;
mod guard;
mod navigation;
mod pid;
mod px4;

pub use ardupilot::{ArduPilotAltitude, ArduPilotParams};
pub use error::ControlError;
pub use hexafly_param::ParamError;

pub use gcontroller::{GController, GControllerParams, Premise, NO_RULES_ALPHA_MAX, NO_RULES_I_LIMIT};
pub use guard::SampleGuard;
pub use navigation::{InertialNav, INAV_TC_Z, MAX_TIME_CONSTANT};
pub use pid::{Pid, PidGains};
pub use px4::{BatteryScale, HoverThrustEstimator, Px4Altitude, Px4Params};

/// One sensor sample. A NaN field means the sample is missing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Altitude h, m (up positive).
    pub h: f64,
    /// Vertical speed ḣ, m/s (NaN when the sensor gives none).
    pub h_dot: f64,
    /// Pack voltage, V (NaN without a pack sensor). Only the autopilots'
    /// battery compensation reads it.
    pub voltage: f64,
    /// Vertical acceleration, m/s² (up positive, gravity removed: what an
    /// autopilot's navigation makes of its accelerometer), NaN without
    /// one. The autopilots' acceleration loops and hover-thrust
    /// estimators read it when it is there; [`InertialNav`] fuses it.
    pub acc_z: f64,
}

impl Measurement {
    /// Altitude and climb rate, no pack voltage, no accelerometer.
    pub const fn new(h: f64, h_dot: f64) -> Self {
        Self { h, h_dot, voltage: f64::NAN, acc_z: f64::NAN }
    }
}

/// What a controller reports about one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Telemetry {
    /// Collective commanded.
    pub u: f64,
    /// Tracking error e = h_d − h used, m.
    pub e: f64,
    /// Error rate used, m/s.
    pub e_dot: f64,
    /// Sliding variable σ (G-controller) or 0.
    pub sigma: f64,
    /// The feed-forward part of `u` (the hover collective the controller
    /// was given).
    pub u_ff: f64,
    /// The rule base's signed contribution to `u` (G-controller; `−u_G`,
    /// its global trim included) or 0.
    pub u_fuzzy: f64,
    /// The conventional feedback part of `u` (u_ARC, or the PID's or the
    /// cascade's feedback).
    pub u_feedback: f64,
    /// The robust term (G-controller) or 0. Before clipping,
    /// `u = u_ff + u_feedback + u_robust + u_fuzzy`.
    pub u_robust: f64,
    /// Rules in the rule base (G-controller) or 0.
    pub rules: usize,
    /// Self-organising sliding parameters α1..α3 (G-controller) or 0.
    pub alpha: [f64; 3],
    /// Whether the sample was missing and the last command held.
    pub held: bool,
    /// Whether the controller is in its fail-safe descent.
    pub failsafe: bool,
}

/// An altitude controller: one step per control sample.
pub trait Controller {
    /// The name used in tables and files (`g-controller`, `pid-paper`, ...).
    fn name(&self) -> &str;
    /// Back to the state at construction (empty rule base for the G-controller).
    fn reset(&mut self);
    /// One step: reference `h_ref` (m), its rate `h_ref_dot` (m/s),
    /// measurement `m`, sample time `dt` (s). Returns the collective.
    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry;
}

/// `lo ≤ v ≤ hi` (or `lo < v` when `lo_open`), else the parameter error
/// naming `name` and the range.
pub(crate) fn in_range(name: &'static str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), ControlError> {
    let kind = if lo_open { hexafly_param::Interval::OpenBelow } else { hexafly_param::Interval::Closed };
    Ok(hexafly_param::in_range(name, v, lo, hi, kind)?)
}

/// A hover feed-forward must be a collective in [0, 1].
pub(crate) fn check_feed_forward(u_ff: f64) -> Result<(), ControlError> {
    in_range("u_ff", u_ff, 0.0, 1.0, false)
}

/// First-order low-pass coefficient for cut-off `hz` at sample time `dt`,
/// in the controller's float type.
#[inline]
pub(crate) fn lowpass_alpha<F: genefis::Real>(hz: f64, dt: F) -> F {
    if hz <= 0.0 {
        return F::ONE;
    }
    let rc = F::from_f64(1.0 / (2.0 * core::f64::consts::PI * hz));
    dt / (rc + dt)
}

/// A controller that outputs a fixed collective (open-loop identification).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantCollective {
    /// The collective.
    pub u: f64,
}

impl Controller for ConstantCollective {
    fn name(&self) -> &str {
        "constant"
    }
    fn reset(&mut self) {}
    fn step(&mut self, h_ref: f64, _: f64, m: &Measurement, _: f64) -> Telemetry {
        Telemetry { u: self.u.clamp(0.0, 1.0), e: h_ref - m.h, ..Default::default() }
    }
}
