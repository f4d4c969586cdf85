//! PX4's altitude cascade (multicopter position control, z axis): P on
//! position → vertical-speed setpoint (limited 3 m/s up, 1.5 m/s down) →
//! velocity PID in acceleration units → thrust with the hover-thrust
//! feed-forward, `u = u_h (1 + a/g)`, with integrator anti-windup.

use crate::guard::SampleGuard;
use crate::{lowpass_alpha, Controller, Measurement, Telemetry};

/// Parameters (PX4 defaults: MPC_Z_P, MPC_Z_VEL_P/I/D_ACC, MPC_Z_VEL_MAX_UP/DN).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Px4Params {
    /// Position P gain, 1/s.
    pub z_p: f64,
    /// Velocity P gain, (m/s²)/(m/s).
    pub vel_p: f64,
    /// Velocity I gain, (m/s²)/m.
    pub vel_i: f64,
    /// Velocity D gain, (m/s²)/(m/s²).
    pub vel_d: f64,
    /// Climb-rate limit, m/s.
    pub vel_max_up: f64,
    /// Descent-rate limit, m/s.
    pub vel_max_down: f64,
    /// Gravity, m/s².
    pub g: f64,
    /// Velocity estimate filter when no speed sensor, Hz.
    pub vel_cutoff_hz: f64,
}

impl Px4Params {
    /// Refuse parameters outside their ranges: the gains in [0, 1000], the
    /// rate limits and gravity in (0, 100], the filter cut-off in (0, 1000] Hz.
    pub fn check(&self) -> Result<(), crate::ControlError> {
        use crate::in_range;
        for (n, v) in [("z_p", self.z_p), ("vel_p", self.vel_p), ("vel_i", self.vel_i), ("vel_d", self.vel_d)] {
            in_range(n, v, 0.0, 1e3, false)?;
        }
        for (n, v) in [("vel_max_up", self.vel_max_up), ("vel_max_down", self.vel_max_down), ("g", self.g)] {
            in_range(n, v, 0.0, 100.0, true)?;
        }
        in_range("vel_cutoff_hz", self.vel_cutoff_hz, 0.0, 1e3, true)
    }
}

impl Default for Px4Params {
    fn default() -> Self {
        Self {
            z_p: 1.0,
            vel_p: 4.0,
            vel_i: 2.0,
            vel_d: 0.0,
            vel_max_up: 3.0,
            vel_max_down: 1.5,
            g: 9.81,
            vel_cutoff_hz: 10.0,
        }
    }
}

/// The PX4-style cascade.
#[derive(Debug, Clone, PartialEq)]
pub struct Px4Altitude {
    /// Parameters.
    pub params: Px4Params,
    u_ff: f64,
    integ: f64,
    prev_h: Option<f64>,
    vel_est: f64,
    prev_vel_err: Option<f64>,
    guard: SampleGuard,
}

impl Px4Altitude {
    /// A cascade with hover feed-forward `u_ff` in [0, 1]; the parameters
    /// are checked ([`Px4Params::check`]).
    pub fn new(params: Px4Params, u_ff: f64) -> Result<Self, crate::ControlError> {
        params.check()?;
        crate::check_feed_forward(u_ff)?;
        Ok(Self {
            params,
            u_ff,
            integ: 0.0,
            prev_h: None,
            vel_est: 0.0,
            prev_vel_err: None,
            guard: SampleGuard::new(u_ff),
        })
    }
}

impl Controller for Px4Altitude {
    fn name(&self) -> &str {
        "px4"
    }

    fn reset(&mut self) {
        self.integ = 0.0;
        self.prev_h = None;
        self.vel_est = 0.0;
        self.prev_vel_err = None;
        self.guard.reset(self.u_ff);
    }

    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
        if let Some(t) = self.guard.intercept(m.h, self.u_ff) {
            return t;
        }
        let p = self.params;
        let h_ref = if h_ref.is_finite() { h_ref } else { m.h };
        let ff = if h_ref_dot.is_finite() { h_ref_dot } else { 0.0 };
        let vel = if m.h_dot.is_finite() {
            m.h_dot
        } else {
            let raw = match self.prev_h {
                Some(prev) if dt > 0.0 => (m.h - prev) / dt,
                _ => 0.0,
            };
            self.vel_est += (raw - self.vel_est) * lowpass_alpha(p.vel_cutoff_hz, dt);
            self.vel_est
        };
        self.prev_h = Some(m.h);
        let e = h_ref - m.h;
        let vel_sp = (p.z_p * e + ff).clamp(-p.vel_max_down, p.vel_max_up);
        let ve = vel_sp - vel;
        let dve = match self.prev_vel_err {
            Some(prev) if dt > 0.0 => (ve - prev) / dt,
            _ => 0.0,
        };
        self.prev_vel_err = Some(ve);
        let acc_unsat = p.vel_p * ve + self.integ + p.vel_d * dve;
        let u_unsat = self.u_ff * (1.0 + acc_unsat / p.g);
        // Anti-windup: stop integrating when the thrust saturates in the
        // direction the error pushes.
        let sat_up = u_unsat >= 1.0 && ve > 0.0;
        let sat_down = u_unsat <= 0.0 && ve < 0.0;
        if !(sat_up || sat_down) && dt.is_finite() {
            self.integ = (self.integ + p.vel_i * ve * dt).clamp(-p.g, p.g);
        }
        let acc = p.vel_p * ve + self.integ + p.vel_d * dve;
        let u = (self.u_ff * (1.0 + acc / p.g)).clamp(0.0, 1.0);
        let u = if u.is_finite() { u } else { self.u_ff };
        self.guard.commanded(u);
        Telemetry { u, e, e_dot: ff - vel, u_ff: self.u_ff, u_feedback: self.u_ff * acc / p.g, ..Default::default() }
    }
}
