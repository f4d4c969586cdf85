//! What the PX4 and ArduPilot paths estimate from a measurement: the climb
//! rate (measured, or the filtered difference of the altitude when the
//! sample has none), the vertical acceleration (the climb rate's filtered
//! derivative; the aircraft use their IMU) and the reference's acceleration
//! (the change of its rate between samples).

use crate::{lowpass_alpha, Measurement};

/// The running estimates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Vertical {
    prev_h: Option<f64>,
    vel_est: f64,
    prev_vel: Option<f64>,
    acc_est: f64,
    prev_ref_dot: Option<f64>,
}

/// One sample's estimates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sample {
    /// Climb rate, m/s.
    pub vel: f64,
    /// Vertical acceleration, m/s².
    pub acc: f64,
    /// Whether `acc` is a derivative yet (false at the first sample).
    pub has_acc: bool,
    /// The reference's acceleration, m/s².
    pub ref_acc: f64,
}

impl Vertical {
    /// Update with measurement `m` and reference rate `ref_dot` (finite)
    /// after `dt` (`ok_dt`: finite and positive), with the filters' cut-offs.
    pub(crate) fn update(
        &mut self,
        m: &Measurement,
        ref_dot: f64,
        dt: f64,
        ok_dt: bool,
        vel_cutoff_hz: f64,
        acc_cutoff_hz: f64,
    ) -> Sample {
        let vel = if m.h_dot.is_finite() {
            m.h_dot
        } else {
            let raw = match self.prev_h {
                Some(prev) if ok_dt => (m.h - prev) / dt,
                _ => 0.0,
            };
            self.vel_est += (raw - self.vel_est) * lowpass_alpha(vel_cutoff_hz, dt);
            self.vel_est
        };
        self.prev_h = Some(m.h);
        if let (Some(prev), true) = (self.prev_vel, ok_dt) {
            self.acc_est += ((vel - prev) / dt - self.acc_est) * lowpass_alpha(acc_cutoff_hz, dt);
        }
        let has_acc = self.prev_vel.is_some();
        self.prev_vel = Some(vel);
        let ref_acc = match (self.prev_ref_dot, ok_dt) {
            (Some(prev), true) => (ref_dot - prev) / dt,
            _ => 0.0,
        };
        self.prev_ref_dot = Some(ref_dot);
        Sample { vel, acc: self.acc_est, has_acc, ref_acc }
    }
}
