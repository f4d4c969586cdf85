//! A parallel PID on the altitude error, with the hover feed-forward,
//! derivative on measurement through a first-order filter, integrator
//! anti-windup (conditional integration) and output clamping.

use crate::guard::SampleGuard;
use crate::{lowpass_alpha, Controller, Measurement, Telemetry};
use alloc::string::String;

/// PID gains in collective units: `u = u_ff + Kp e + Ki ∫e − Kd ḣ_f`.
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
    pub const PAPER: PidGains =
        PidGains { kp: 0.024542796368296038, ki: 0.0, kd: 0.030030998322881274, d_cutoff_hz: 5.0, i_limit: 0.2 };
    /// `pid-tuned`: minimum ITAE on the constant and step references and
    /// two model-free flights (told a wrong hover collective), with at most
    /// 5 % overshoot (the same search, grid and criterion as the
    /// G-controller's defaults); rerun with `hexafly tune pid-tuned`. The
    /// model-free flights are what give it its integral action.
    pub const TUNED: PidGains = PidGains {
        kp: 5.6874974166079255,
        ki: 1.2796869187367834,
        kd: 1.2422004259883017,
        d_cutoff_hz: 5.0,
        i_limit: 0.2,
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
    guard: SampleGuard,
}

impl Pid {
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
        self.guard.reset(self.u_ff);
    }

    fn step(&mut self, h_ref: f64, _h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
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
        let unsat = self.u_ff + g.kp * e + self.integ - g.kd * self.d_filt;
        // Conditional integration: do not integrate further into saturation.
        let pushing_up = e > 0.0 && unsat >= 1.0;
        let pushing_down = e < 0.0 && unsat <= 0.0;
        if !(pushing_up || pushing_down) && dt.is_finite() {
            self.integ = (self.integ + g.ki * e * dt).clamp(-g.i_limit, g.i_limit);
        }
        let fb = g.kp * e + self.integ - g.kd * self.d_filt;
        let u = (self.u_ff + fb).clamp(0.0, 1.0);
        let u = if u.is_finite() { u } else { self.u_ff };
        self.guard.commanded(u);
        Telemetry { u, e, e_dot: -self.d_filt, u_ff: self.u_ff, u_feedback: fb, ..Default::default() }
    }
}
