//! A parallel PID on the altitude error, with the hover feed-forward,
//! derivative on measurement through a first-order filter, integrator
//! anti-windup (conditional integration) and output clamping; as a
//! tracking PID (`feed_forward`), its derivative acts on the error rate
//! `ḣ_d − ḣ` with the reference's own rate, and the reference's
//! acceleration is fed forward through the trim, `u_ff ḧ_d / g`.

use crate::guard::SampleGuard;
use crate::{lowpass_alpha, Controller, Measurement, Telemetry};
use alloc::string::String;
use genefis::Real;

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
    /// model-free flights (told a wrong hover collective), 0.25 m steps up
    /// and down, a load flight and 1 m steps on the realistic plant, with at
    /// most 5 % overshoot (the same search, grid and criterion as the
    /// G-controller's defaults); rerun with `hexafly tune pid-tuned`. The
    /// model-free flights are what give it its integral action.
    pub const TUNED: PidGains = PidGains {
        kp: 3.689199616652866,
        ki: 0.55337994249793,
        kd: 1.0151867672148855,
        d_cutoff_hz: 5.0,
        i_limit: 0.2,
        feed_forward: true,
    };
}

/// The PID controller, in `f64` (the default) or `f32` arithmetic
/// ([`Pid::with_precision`]; for a single-precision FPU).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pid<F = f64> {
    name: String,
    /// Gains.
    pub gains: PidGains,
    u_ff: f64,
    integ: F,
    d_filt: F,
    prev_h: Option<F>,
    prev_ref_dot: Option<F>,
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
        Self::with_precision(name, gains, u_ff)
    }
}

impl<F: Real> Pid<F> {
    /// [`Pid::new`] in the float type `F` (`Pid::<f32>::with_precision`).
    pub fn with_precision(name: &str, gains: PidGains, u_ff: f64) -> Result<Self, crate::ControlError> {
        gains.check()?;
        crate::check_feed_forward(u_ff)?;
        Ok(Self {
            name: String::from(name),
            gains,
            u_ff,
            integ: F::ZERO,
            d_filt: F::ZERO,
            prev_h: None,
            prev_ref_dot: None,
            guard: SampleGuard::new(u_ff),
        })
    }
}

impl<F: Real> Controller for Pid<F> {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self) {
        self.integ = F::ZERO;
        self.d_filt = F::ZERO;
        self.prev_h = None;
        self.prev_ref_dot = None;
        self.guard.reset(self.u_ff);
    }

    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
        if let Some(t) = self.guard.intercept(m.h, self.u_ff) {
            return t;
        }
        // In f64 every conversion below is the identity: the same numbers
        // as before the type was generic.
        let c = F::from_f64;
        let (one, zero) = (F::ONE, F::ZERO);
        let g = self.gains;
        let (kp, ki, kd, i_limit, u_ff) = (c(g.kp), c(g.ki), c(g.kd), c(g.i_limit), c(self.u_ff));
        let (h, dt) = (c(m.h), c(dt));
        let h_ref = if h_ref.is_finite() { c(h_ref) } else { h };
        let e = h_ref - h;
        let rate = if m.h_dot.is_finite() {
            c(m.h_dot)
        } else {
            match self.prev_h {
                Some(p) if dt > zero => (h - p) / dt,
                _ => zero,
            }
        };
        self.prev_h = Some(h);
        self.d_filt += (rate - self.d_filt) * lowpass_alpha(g.d_cutoff_hz, dt);
        // The tracking form: the reference's rate in the derivative, its
        // acceleration (the change of that rate over the sample) through the trim.
        let (ref_dot, acc_ff) = if g.feed_forward {
            let r = if h_ref_dot.is_finite() { c(h_ref_dot) } else { zero };
            let a = match self.prev_ref_dot {
                Some(p) if dt > zero => (r - p) / dt,
                _ => zero,
            };
            self.prev_ref_dot = Some(r);
            (r, u_ff * a / c(GRAVITY))
        } else {
            (zero, zero)
        };
        let unsat = u_ff + acc_ff + kp * e + self.integ + kd * (ref_dot - self.d_filt);
        // Conditional integration: do not integrate further into saturation.
        let pushing_up = e > zero && unsat >= one;
        let pushing_down = e < zero && unsat <= zero;
        if !(pushing_up || pushing_down) && dt.is_finite() {
            self.integ = (self.integ + ki * e * dt).clamp(-i_limit, i_limit);
        }
        let fb = acc_ff + kp * e + self.integ + kd * (ref_dot - self.d_filt);
        let raw = u_ff + fb;
        // NaN (which no clamp may turn into a number) falls back to the trim.
        #[allow(clippy::eq_op)]
        let u = if raw == raw { raw.clamp(zero, one).to_f64() } else { self.u_ff };
        self.guard.commanded(u);
        Telemetry {
            u,
            e: e.to_f64(),
            e_dot: (ref_dot - self.d_filt).to_f64(),
            u_ff: self.u_ff,
            u_feedback: fb.to_f64(),
            ..Default::default()
        }
    }
}
