//! Missing-sample handling shared by every controller: hold the last
//! command for `hold_samples`, then fail safe.

/// Tracks missing (non-finite) measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SampleGuard {
    /// Samples to hold the last command before failing safe (default 10).
    pub hold_samples: u32,
    /// Fail-safe collective as a fraction of the hover feed-forward
    /// (default 0.9: a gentle descent).
    pub failsafe_fraction: f64,
    missing: u32,
    last_u: f64,
}

/// What to do with this sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// The sample is good: run the control law.
    Fly,
    /// Missing: output this (held) command.
    Hold(f64),
    /// Missing for too long: output this fail-safe command.
    FailSafe(f64),
}

impl SampleGuard {
    /// A guard with the defaults; `u0` is the command held if the very first
    /// sample is missing.
    pub fn new(u0: f64) -> Self {
        Self { hold_samples: 10, failsafe_fraction: 0.9, missing: 0, last_u: u0 }
    }

    /// Judge the altitude sample `h`; `u_ff` is the hover feed-forward.
    pub fn check(&mut self, h: f64, u_ff: f64) -> Verdict {
        if h.is_finite() {
            self.missing = 0;
            return Verdict::Fly;
        }
        self.missing = self.missing.saturating_add(1);
        if self.missing <= self.hold_samples {
            Verdict::Hold(self.last_u)
        } else {
            Verdict::FailSafe((u_ff * self.failsafe_fraction).clamp(0.0, 1.0))
        }
    }

    /// The telemetry to return instead of running the control law when the
    /// altitude sample `h` is missing (held or fail-safe command), or `None`
    /// when the sample is good.
    pub fn intercept(&mut self, h: f64, u_ff: f64) -> Option<crate::Telemetry> {
        match self.check(h, u_ff) {
            Verdict::Fly => None,
            Verdict::Hold(u) => Some(crate::Telemetry { u, held: true, ..Default::default() }),
            Verdict::FailSafe(u) => Some(crate::Telemetry { u, failsafe: true, ..Default::default() }),
        }
    }

    /// Record the command that went out.
    pub fn commanded(&mut self, u: f64) {
        if u.is_finite() {
            self.last_u = u;
        }
    }

    /// Forget the history.
    pub fn reset(&mut self, u0: f64) {
        self.missing = 0;
        self.last_u = u0;
    }
}
