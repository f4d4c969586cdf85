//! What the PX4 and ArduPilot paths estimate from a measurement: the climb
//! rate (measured, or the filtered difference of the altitude when the
//! sample has none), the vertical acceleration (the measured one when the
//! sample has it, as the aircraft take it from their IMU, else the climb
//! rate's filtered derivative) and the reference's acceleration (the change
//! of its rate between samples).

use crate::{lowpass_alpha, Measurement};
use genefis::Real;

/// `x` within `[lo, hi]` as `f64::clamp` has it (NaN stays NaN, which
/// [`Real::clamp`] would turn into `lo`), in any float type.
#[inline]
pub(crate) fn clamp<F: Real>(x: F, lo: F, hi: F) -> F {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// The running estimates, in `f64` or `f32`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Vertical<F = f64> {
    prev_h: Option<F>,
    vel_est: F,
    prev_vel: Option<F>,
    acc_est: F,
    prev_ref_dot: Option<F>,
}

impl<F: Real> Default for Vertical<F> {
    fn default() -> Self {
        Self { prev_h: None, vel_est: F::ZERO, prev_vel: None, acc_est: F::ZERO, prev_ref_dot: None }
    }
}

/// One sample's estimates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sample<F = f64> {
    /// Climb rate, m/s.
    pub vel: F,
    /// Vertical acceleration, m/s².
    pub acc: F,
    /// Whether `acc` is a derivative yet (false at the first sample).
    pub has_acc: bool,
    /// The reference's acceleration, m/s².
    pub ref_acc: F,
}

impl<F: Real> Vertical<F> {
    /// Update with measurement `m` and reference rate `ref_dot` (finite)
    /// after `dt` (`ok_dt`: finite and positive), with the filters' cut-offs.
    pub(crate) fn update(
        &mut self,
        m: &Measurement,
        ref_dot: F,
        dt: F,
        ok_dt: bool,
        vel_cutoff_hz: f64,
        acc_cutoff_hz: f64,
    ) -> Sample<F> {
        let h = F::from_f64(m.h);
        let vel = if m.h_dot.is_finite() {
            F::from_f64(m.h_dot)
        } else {
            let raw = match self.prev_h {
                Some(prev) if ok_dt => (h - prev) / dt,
                _ => F::ZERO,
            };
            self.vel_est += (raw - self.vel_est) * lowpass_alpha(vel_cutoff_hz, dt);
            self.vel_est
        };
        self.prev_h = Some(h);
        let measured_acc = m.acc_z.is_finite();
        if measured_acc {
            self.acc_est = F::from_f64(m.acc_z);
        } else if let (Some(prev), true) = (self.prev_vel, ok_dt) {
            self.acc_est += ((vel - prev) / dt - self.acc_est) * lowpass_alpha(acc_cutoff_hz, dt);
        }
        let has_acc = measured_acc || self.prev_vel.is_some();
        self.prev_vel = Some(vel);
        let ref_acc = match (self.prev_ref_dot, ok_dt) {
            (Some(prev), true) => (ref_dot - prev) / dt,
            _ => F::ZERO,
        };
        self.prev_ref_dot = Some(ref_dot);
        Sample { vel, acc: self.acc_est, has_acc, ref_acc }
    }
}
