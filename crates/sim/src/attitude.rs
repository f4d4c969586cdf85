//! The inner attitude loop (PX4-like): angle P → rate PID, producing body
//! moments, so that altitude controllers see a level vehicle.

use crate::error::ParamError;
use crate::params::{check_range, non_negative, positive};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Gains of the attitude loop, per axis `[roll, pitch, yaw]`. Rate gains are
/// in angular-acceleration units (the moment is `J · α_cmd`), so they do not
/// depend on the airframe's inertia.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeParams {
    /// Angle P gains, 1/s (PX4 MC_ROLL_P, MC_PITCH_P, MC_YAW_P).
    pub angle_p: [f64; 3],
    /// Rate P gains, 1/s.
    pub rate_p: [f64; 3],
    /// Rate I gains, 1/s².
    pub rate_i: [f64; 3],
    /// Rate D gains (on measurement), dimensionless.
    pub rate_d: [f64; 3],
    /// Rate integrator limit, rad/s² of angular acceleration.
    pub rate_i_limit: [f64; 3],
    /// Rate setpoint limit, rad/s.
    pub rate_limit: [f64; 3],
    /// Cut-off of the first-order filter on the rate derivative, Hz.
    pub d_cutoff_hz: f64,
}

impl Default for AttitudeParams {
    fn default() -> Self {
        Self {
            angle_p: [6.5, 6.5, 2.8],
            rate_p: [15.0, 15.0, 8.0],
            rate_i: [10.0, 10.0, 4.0],
            rate_d: [0.05, 0.05, 0.0],
            rate_i_limit: [30.0, 30.0, 10.0],
            rate_limit: [3.8, 3.8, 3.5],
            d_cutoff_hz: 30.0,
        }
    }
}

impl AttitudeParams {
    /// Validate every gain (finite and ≥ 0; limits > 0).
    pub fn check(&self) -> Result<(), ParamError> {
        const AX: [&str; 3] = ["[0]", "[1]", "[2]"];
        for (j, ax) in AX.iter().enumerate() {
            non_negative(&format!("angle_p{ax}"), self.angle_p[j])?;
            non_negative(&format!("rate_p{ax}"), self.rate_p[j])?;
            non_negative(&format!("rate_i{ax}"), self.rate_i[j])?;
            non_negative(&format!("rate_d{ax}"), self.rate_d[j])?;
            positive(&format!("rate_i_limit{ax}"), self.rate_i_limit[j])?;
            positive(&format!("rate_limit{ax}"), self.rate_limit[j])?;
        }
        check_range("d_cutoff_hz", self.d_cutoff_hz, 0.0, 1e4, true, false)
    }
}

/// The attitude controller's state.
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeController {
    params: AttitudeParams,
    integ: Vector3<f64>,
    prev_rates: Option<Vector3<f64>>,
    d_filt: Vector3<f64>,
}

/// What the attitude loop asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentDemand {
    /// Total moment `[L, M, N]`, N·m.
    pub total: Vector3<f64>,
    /// The slow (integrator, trim) part of it, N·m.
    pub slow: Vector3<f64>,
}

fn wrap_pi(a: f64) -> f64 {
    let t = core::f64::consts::TAU;
    let r = (a + core::f64::consts::PI).rem_euclid(t);
    r - core::f64::consts::PI
}

impl AttitudeController {
    /// A controller with validated gains.
    pub fn new(params: AttitudeParams) -> Result<Self, ParamError> {
        params.check()?;
        Ok(Self { params, integ: Vector3::zeros(), prev_rates: None, d_filt: Vector3::zeros() })
    }

    /// Clear the integrator and filters.
    pub fn reset(&mut self) {
        self.integ = Vector3::zeros();
        self.prev_rates = None;
        self.d_filt = Vector3::zeros();
    }

    /// One update: attitude `euler` and body `rates` measured, setpoint
    /// `euler_sp`; returns the moment demand for inertia `inertia`.
    pub fn update(
        &mut self,
        euler: &Vector3<f64>,
        rates: &Vector3<f64>,
        euler_sp: &Vector3<f64>,
        inertia: &Matrix3<f64>,
        dt: f64,
    ) -> MomentDemand {
        let p = &self.params;
        let mut acc = Vector3::zeros();
        let mut slow = Vector3::zeros();
        let d_raw = match self.prev_rates {
            Some(prev) => (rates - prev) / dt,
            None => Vector3::zeros(),
        };
        self.prev_rates = Some(*rates);
        let a = {
            let rc = 1.0 / (core::f64::consts::TAU * p.d_cutoff_hz);
            dt / (rc + dt)
        };
        self.d_filt += (d_raw - self.d_filt) * a;
        for j in 0..3 {
            let err = if j == 2 { wrap_pi(euler_sp[j] - euler[j]) } else { euler_sp[j] - euler[j] };
            let rate_sp = (p.angle_p[j] * err).clamp(-p.rate_limit[j], p.rate_limit[j]);
            let e = rate_sp - rates[j];
            self.integ[j] = (self.integ[j] + p.rate_i[j] * e * dt).clamp(-p.rate_i_limit[j], p.rate_i_limit[j]);
            acc[j] = p.rate_p[j] * e + self.integ[j] - p.rate_d[j] * self.d_filt[j];
            slow[j] = self.integ[j];
        }
        MomentDemand { total: inertia * acc, slow: inertia * slow }
    }
}
