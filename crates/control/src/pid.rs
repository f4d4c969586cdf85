//! A parallel PID on the altitude error, with the hover feed-forward,
//! derivative on measurement through a first-order filter, integrator
//! anti-windup (conditional integration) and output clamping; as a
//! tracking PID (`feed_forward`), its derivative acts on the error rate
//! `ḣ_d − ḣ` with the reference's own rate, and the reference's
//! acceleration is fed forward through the trim, `u_ff ḧ_d / g`.

use crate::guard::SampleGuard;
use crate::{lowpass_alpha, Controller, Measurement, Telemetry};
use alloc::string::String;

/// Standard gravity, m/s², for the acceleration feed-forward `u_ff ḧ_d / g`.
const GRAVITY: f64 = 9.80665;

/// PID gains in collective units: `u = u_ff + Kp e + Ki ∫e − Kd ḣ_f`, or
/// with `feed_forward`, `u = u_ff (1 + ḧ_d/g) + Kp e + Ki ∫e + Kd (ḣ_d − ḣ_f)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PidGains {
    /// Proportional gain, 1/m.
    pub kp: f64,
    /// Integral gain, 1/(m·s).
    pub ki: f64,
    /// Derivative gain, s/m.
    pub kd: f64,
    /// Derivative filter cut-off, Hz.
    pub d_cutoff_hz: f64,
    /// Integrator limit on `Ki ∫e`, collective units.
    pub i_limit: f64,
    /// Track the reference's rate in the derivative term and feed its
    /// acceleration forward (a tracking PID); off, the paper's PID form.
    pub feed_forward: bool,
}

impl PidGains {
    /// Refuse gains outside their ranges: Kp, Ki, Kd in [0, 1000], the
    /// filter cut-off in (0, 1000] Hz, the integrator limit in [0, 1].
    pub fn check(&self) -> Result<(), crate::ControlError> {
        use crate::in_range;
        in_range("kp", self.kp, 0.0, 1e3, false)?;
        in_range("ki", self.ki, 0.0, 1e3, false)?;
        in_range("kd", self.kd, 0.0, 1e3, false)?;
        in_range("d_cutoff_hz", self.d_cutoff_hz, 0.0, 1e3, true)?;
        in_range("i_limit", self.i_limit, 0.0, 1.0, false)
    }

    /// `pid-paper`: calibrated so the constant-reference response is close
    /// to the paper's PID (rise ≈ 3.2 s, settling ≈ 7.5 s); rerun with
    /// `hexafly tune pid-paper`.
    pub const PAPER: PidGains = PidGains {
        kp: 0.024542796368296038,
        ki: 0.0,
        kd: 0.030030998322881274,
        d_cutoff_hz: 5.0,
        i_limit: 0.2,
        feed_forward: false,
    };
    /// `pid-tuned`: minimum ITAE on the constant and step references, two
    /// model-free flights (told a wrong hover collective) and 0.25 m steps
    /// up and down, with at most 5 % overshoot (the same search, grid and criterion as the
    /// G-controller's defaults); rerun with `hexafly tune pid-tuned`. The
    /// model-free flights are what give it its integral action.
    pub const TUNED: PidGains = PidGains {
        kp: 4.451828822063033,
        ki: 0.667774323309455,
        kd: 1.0151867672148855,
        d_cutoff_hz: 5.0,
        i_limit: 0.2,
        feed_forward: true,
    };
}

/// The PID controller.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pid {
    name: String,
    /// Gains.
    pub gains: PidGains,
    u_ff: f64,
    integ: f64,
    d_filt: f64,
    prev_h: Option<f64>,
    prev_ref_dot: Option<f64>,
    guard: SampleGuard,
}

impl Pid {
    /// Refuse a decoded PID (a snapshot) this library could not have
    /// written: gains out of range, a feed-forward outside [0, 1], a
    /// non-finite state.
    pub fn check_restored(&self) -> Result<(), crate::ControlError> {
        self.gains.check()?;
        crate::check_feed_forward(self.u_ff)?;
        let finite = self.integ.is_finite()
            && self.d_filt.is_finite()
            && self.prev_h.is_none_or(f64::is_finite)
            && self.prev_ref_dot.is_none_or(f64::is_finite);
        if !finite {
            return Err(crate::ControlError::Param(crate::ParamError::new("state", "finite values", "NaN or inf")));
        }
        Ok(())
    }

    /// A PID named `name` with gains and hover feed-forward `u_ff` in
    /// [0, 1]; the gains are checked ([`PidGains::check`]).
    pub fn new(name: &str, gains: PidGains, u_ff: f64) -> Result<Self, crate::ControlError> {
        gains.check()?;
        crate::check_feed_forward(u_ff)?;
        Ok(Self {
            name: String::from(name),
            gains,
            u_ff,
            integ: 0.0,
            d_filt: 0.0,
            prev_h: None,
            prev_ref_dot: None,
            guard: SampleGuard::new(u_ff),
        })
    }
}

impl Controller for Pid {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.integ = 0.0;
        self.d_filt = 0.0;
        self.prev_h = None;
        self.prev_ref_dot = None;
        self.guard.reset(self.u_ff);
    }

    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
        if let Some(t) = self.guard.intercept(m.h, self.u_ff) {
            return t;
        }
        let g = self.gains;
        let h_ref = if h_ref.is_finite() { h_ref } else { m.h };
        let e = h_ref - m.h;
        let rate = if m.h_dot.is_finite() {
            m.h_dot
        } else {
            match self.prev_h {
                Some(p) if dt > 0.0 => (m.h - p) / dt,
                _ => 0.0,
            }
        };
        self.prev_h = Some(m.h);
        self.d_filt += (rate - self.d_filt) * lowpass_alpha(g.d_cutoff_hz, dt);
        // The tracking form: the reference's rate in the derivative, its
        // acceleration (the change of that rate over the sample) through the trim.
        let (ref_dot, acc_ff) = if g.feed_forward {
            let r = if h_ref_dot.is_finite() { h_ref_dot } else { 0.0 };
            let a = match self.prev_ref_dot {
                Some(p) if dt > 0.0 => (r - p) / dt,
                _ => 0.0,
            };
            self.prev_ref_dot = Some(r);
            (r, self.u_ff * a / GRAVITY)
        } else {
            (0.0, 0.0)
        };
        let unsat = self.u_ff + acc_ff + g.kp * e + self.integ + g.kd * (ref_dot - self.d_filt);
        // Conditional integration: do not integrate further into saturation.
        let pushing_up = e > 0.0 && unsat >= 1.0;
        let pushing_down = e < 0.0 && unsat <= 0.0;
        if !(pushing_up || pushing_down) && dt.is_finite() {
            self.integ = (self.integ + g.ki * e * dt).clamp(-g.i_limit, g.i_limit);
        }
        let fb = acc_ff + g.kp * e + self.integ + g.kd * (ref_dot - self.d_filt);
        let u = (self.u_ff + fb).clamp(0.0, 1.0);
        let u = if u.is_finite() { u } else { self.u_ff };
        self.guard.commanded(u);
        Telemetry { u, e, e_dot: ref_dot - self.d_filt, u_ff: self.u_ff, u_feedback: fb, ..Default::default() }
    }
}
