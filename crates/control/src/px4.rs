//! PX4's altitude path as shipped (multicopter position control, z axis,
//! and its hover-thrust estimator), written from PX4-Autopilot's
//! `src/modules/mc_pos_control/PositionControl/PositionControl.cpp` and
//! `src/modules/mc_hover_thrust_estimator/zero_order_hover_thrust_ekf.cpp`:
//!
//! - P on position → vertical-speed setpoint, plus the trajectory's speed,
//!   limited to `MPC_Z_VEL_MAX_UP` / `MPC_Z_VEL_MAX_DN`;
//! - velocity PID in acceleration units (`MPC_Z_VEL_P/I/D_ACC`, the
//!   integral limited to ±g, frozen while the thrust saturates in the
//!   error's direction), plus the trajectory's acceleration;
//! - thrust `T = T_h (1 + a/g)` within `[MPC_THR_MIN, MPC_THR_MAX]`, where
//!   `T_h` is `MPC_THR_HOVER` (the hover collective the controller is told,
//!   held to [0.1, 0.9]) until the hover-thrust estimator is valid, then its
//!   estimate, swapped in without a bump by moving the integral
//!   (`updateHoverThrust`);
//! - the estimator: a one-state Kalman filter on `a_z = g T / T_h − g`
//!   (`HTE_HT_NOISE`, `HTE_ACC_GATE`, `HTE_HT_ERR_INIT`, `HTE_VZ_THR`,
//!   `HTE_THR_RANGE`), with its innovation gate, variance bump after
//!   sustained rejection, adaptive measurement noise, and the 2 s validity
//!   hysteresis.
//!
//! What differs from the aircraft: PX4 fuses the EKF's vertical acceleration
//! (IMU-based); here the acceleration is the measurement's `acc_z` when it
//! has one, else the derivative of the measured climb rate through a
//! first-order filter (`acc_cutoff_hz`). The trajectory's acceleration is
//! the difference of the reference rate between samples (PX4's comes from
//! its jerk-limited trajectory generator).

use crate::estimate::{clamp, Vertical};
use crate::guard::SampleGuard;
use crate::{Controller, Measurement, Telemetry};
use genefis::Real;

/// Parameters, with PX4's defaults and parameter names.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Px4Params {
    /// `MPC_Z_P`: position P gain, 1/s.
    pub z_p: f64,
    /// `MPC_Z_VEL_P_ACC`: velocity P gain, (m/s²)/(m/s).
    pub vel_p: f64,
    /// `MPC_Z_VEL_I_ACC`: velocity I gain, (m/s²)/m.
    pub vel_i: f64,
    /// `MPC_Z_VEL_D_ACC`: velocity D gain, (m/s²)/(m/s²).
    pub vel_d: f64,
    /// `MPC_Z_VEL_MAX_UP`: climb-rate limit, m/s.
    pub vel_max_up: f64,
    /// `MPC_Z_VEL_MAX_DN`: descent-rate limit, m/s.
    pub vel_max_down: f64,
    /// `CONSTANTS_ONE_G`, m/s².
    pub g: f64,
    /// Velocity estimate filter when there is no climb-rate sample, Hz (ours).
    pub vel_cutoff_hz: f64,
    /// `MPC_THR_MIN`: lowest collective.
    pub thr_min: f64,
    /// `MPC_THR_MAX`: highest collective.
    pub thr_max: f64,
    /// `MPC_USE_HTE`: use the hover-thrust estimate once it is valid.
    pub use_hte: bool,
    /// `HTE_HT_NOISE`: hover-thrust process noise, 1/s.
    pub hte_ht_noise: f64,
    /// `HTE_ACC_GATE`: innovation gate, standard deviations.
    pub hte_acc_gate: f64,
    /// `HTE_HT_ERR_INIT`: initial hover-thrust standard deviation.
    pub hte_ht_err_init: f64,
    /// `HTE_VZ_THR`: climb rate above which the measurement counts less, m/s.
    pub hte_vz_thr: f64,
    /// `HTE_THR_RANGE`: how far the estimate may move from `MPC_THR_HOVER`.
    pub hte_thr_range: f64,
    /// Cut-off of the filter on the climb rate's derivative that the
    /// estimator fuses as the vertical acceleration, Hz (ours).
    pub acc_cutoff_hz: f64,
    /// `MC_BAT_SCALE_EN`: scale the thrust by the battery's `scale`
    /// (`Battery::computeScale`), so that the hover thrust stays what it was
    /// at a full pack (PX4's default: off).
    #[cfg_attr(feature = "serde", serde(default))]
    pub bat_scale_en: bool,
    /// `BAT1_N_CELLS`: cells in series (0, PX4's default: unknown, no scaling).
    #[cfg_attr(feature = "serde", serde(default))]
    pub bat_n_cells: u32,
    /// `BAT1_V_EMPTY`: empty cell voltage, V.
    #[cfg_attr(feature = "serde", serde(default = "bat_v_empty"))]
    pub bat_v_empty: f64,
    /// `BAT1_V_CHARGED`: full cell voltage, V.
    #[cfg_attr(feature = "serde", serde(default = "bat_v_charged"))]
    pub bat_v_charged: f64,
    /// `BAT1_V_LOAD_DROP`: cell voltage drop at full throttle, V (used as
    /// `BAT1_R_INTERNAL` = −1 has it).
    #[cfg_attr(feature = "serde", serde(default = "bat_v_load_drop"))]
    pub bat_v_load_drop: f64,
}

impl Px4Params {
    /// Refuse parameters outside their ranges (PX4's own where it has them).
    pub fn check(&self) -> Result<(), crate::ControlError> {
        use crate::in_range;
        for (n, v) in [("z_p", self.z_p), ("vel_p", self.vel_p), ("vel_i", self.vel_i), ("vel_d", self.vel_d)] {
            in_range(n, v, 0.0, 1e3, false)?;
        }
        for (n, v) in [("vel_max_up", self.vel_max_up), ("vel_max_down", self.vel_max_down), ("g", self.g)] {
            in_range(n, v, 0.0, 100.0, true)?;
        }
        in_range("vel_cutoff_hz", self.vel_cutoff_hz, 0.0, 1e3, true)?;
        in_range("acc_cutoff_hz", self.acc_cutoff_hz, 0.0, 1e3, true)?;
        in_range("thr_min", self.thr_min, 0.0, 0.5, false)?;
        in_range("thr_max", self.thr_max, self.thr_min, 1.0, true)?;
        in_range("hte_ht_noise", self.hte_ht_noise, 1e-4, 1.0, false)?;
        in_range("hte_acc_gate", self.hte_acc_gate, 1.0, 10.0, false)?;
        in_range("hte_ht_err_init", self.hte_ht_err_init, 0.0, 1.0, false)?;
        in_range("hte_vz_thr", self.hte_vz_thr, 1.0, 10.0, false)?;
        in_range("hte_thr_range", self.hte_thr_range, 0.01, 0.4, false)?;
        in_range("bat_n_cells", self.bat_n_cells as f64, 0.0, 16.0, false)?;
        in_range("bat_v_empty", self.bat_v_empty, 2.0, 4.5, false)?;
        in_range("bat_v_charged", self.bat_v_charged, self.bat_v_empty, 4.5, true)?;
        in_range("bat_v_load_drop", self.bat_v_load_drop, 0.07, 0.5, false)
    }
}

fn bat_v_empty() -> f64 {
    3.6
}
fn bat_v_charged() -> f64 {
    4.05
}
fn bat_v_load_drop() -> f64 {
    0.3
}

impl Px4Params {
    /// PX4's defaults with `MPC_Z_P`, `MPC_Z_VEL_P_ACC` and `MPC_Z_VEL_I_ACC`
    /// from `hexafly tune px4`: the minimum-ITAE search of `pid-tuned` and
    /// the G-controller, on the same flights and grid, within PX4's
    /// published ranges.
    pub fn searched() -> Self {
        Self { z_p: 0.42086829892785793, vel_p: 4.189448023738848, vel_i: 2.932613616617193, ..Self::default() }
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
            thr_min: 0.12,
            thr_max: 1.0,
            use_hte: true,
            hte_ht_noise: 0.0036,
            hte_acc_gate: 3.0,
            hte_ht_err_init: 0.1,
            hte_vz_thr: 2.0,
            hte_thr_range: 0.2,
            acc_cutoff_hz: 10.0,
            bat_scale_en: false,
            bat_n_cells: 0,
            bat_v_empty: bat_v_empty(),
            bat_v_charged: bat_v_charged(),
            bat_v_load_drop: bat_v_load_drop(),
        }
    }
}

/// PX4's hover-thrust estimator: the hover collective `T_h` as the one
/// state of a Kalman filter whose measurement is the vertical acceleration,
/// `a_z = g T / T_h − g` for the collective `T` that produced it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HoverThrustEstimator<F = f64> {
    hover: F,
    var: F,
    process_var: F,
    acc_var: F,
    acc_var_scale: F,
    gate: F,
    lo: F,
    hi: F,
    g: F,
    dt: F,
    residual_lpf: F,
    ratio_lpf: F,
    test_ratio: F,
    held_for: F,
    valid: bool,
}

impl<F: Real> HoverThrustEstimator<F> {
    /// Time constant of the residual's and the test ratio's low-pass, s.
    const LPF_TAU: f64 = 1.0;
    /// Time constant of the measurement-noise learning, s.
    const NOISE_TAU: f64 = 2.0;
    /// How long the validity test must pass before the estimate is used, s.
    const VALID_AFTER: f64 = 2.0;

    /// Start at `hover` (`MPC_THR_HOVER`), with the parameters of `p`.
    pub fn new(hover: f64, p: &Px4Params) -> Self {
        let c = F::from_f64;
        Self {
            hover: c(hover.clamp(0.1, 0.9)),
            var: c(p.hte_ht_err_init * p.hte_ht_err_init),
            process_var: c(p.hte_ht_noise * p.hte_ht_noise),
            acc_var: c(5.0),
            acc_var_scale: F::ONE,
            gate: c(p.hte_acc_gate),
            lo: c((hover - p.hte_thr_range).clamp(0.0, 0.8)),
            hi: c((hover + p.hte_thr_range).clamp(0.2, 0.9)),
            g: c(p.g),
            dt: c(0.02),
            residual_lpf: F::ZERO,
            ratio_lpf: F::ZERO,
            test_ratio: F::ZERO,
            held_for: F::ZERO,
            valid: false,
        }
    }

    /// The estimate.
    pub fn hover_thrust(&self) -> f64 {
        self.hover.to_f64()
    }

    /// Its variance.
    pub fn variance(&self) -> f64 {
        self.var.to_f64()
    }

    /// Whether the estimate has been trusted (variance below 1e-3 and the
    /// innovation test passing) for at least 2 s.
    pub fn valid(&self) -> bool {
        self.valid
    }

    /// The state does not move between samples; its variance grows.
    pub fn predict(&mut self, dt: F) {
        self.var += self.process_var * dt * dt;
        self.dt = dt;
    }

    /// Fuse the vertical acceleration `acc_up` (m/s², up positive) that the
    /// collective `thrust` produced, at climb rate `vz` (the measurement
    /// counts less above `vz_thr`).
    pub fn fuse(&mut self, acc_up: F, thrust: F, vz: F, vz_thr: F) {
        // In f64 every conversion is the identity: the same numbers as
        // before the type was generic.
        let (c, one, zero) = (F::from_f64, F::ONE, F::ZERO);
        let scale = (vz.abs() - vz_thr + one).max(one);
        self.acc_var_scale = scale * scale;
        let g = self.g;
        let h = -g * thrust / (self.hover * self.hover);
        let r = self.acc_var * self.acc_var_scale;
        let innov_var = (h * self.var * h + r).max(r);
        let predicted = |hover: F| g * thrust / hover - g;
        let innov = acc_up - predicted(self.hover);
        let k = self.var * h / innov_var;
        let ratio = innov * innov / (self.gate * self.gate * innov_var);
        let mut residual = innov;
        if ratio < one {
            self.hover = clamp(self.hover + k * innov, self.lo, self.hi);
            self.var = clamp((one - k * h) * self.var, c(1e-10), one);
            residual = acc_up - predicted(self.hover);
        } else if self.ratio_lpf.abs() > c(0.2) {
            // Measurements rejected for a while: the hover thrust changed
            // (or the filter diverged); widen the state to recover.
            self.var += c(1e3) * self.process_var * self.dt;
        }
        let signed = if innov < zero { -ratio } else { ratio };
        let a = self.dt / (c(Self::LPF_TAU) + self.dt);
        self.residual_lpf = (one - a) * self.residual_lpf + a * residual;
        self.ratio_lpf = (one - a) * self.ratio_lpf + a * clamp(signed, -one, one);
        let an = self.dt / (c(Self::NOISE_TAU) + self.dt);
        let unbiased = residual - self.residual_lpf;
        self.acc_var = clamp((one - an) * self.acc_var + an * (unbiased * unbiased + h * self.var * h), one, c(400.0));
        self.test_ratio = ratio;
        let passing = self.var < c(1e-3) && (self.valid || ratio < one);
        self.held_for = if passing { self.held_for + self.dt } else { zero };
        self.valid = passing && (self.valid || self.held_for >= c(Self::VALID_AFTER));
    }
}

/// The PX4 altitude path, in `f64` (the default) or `f32` arithmetic
/// ([`Px4Altitude::with_precision`]; for a single-precision FPU).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Px4Altitude<F = f64> {
    /// Parameters.
    pub params: Px4Params,
    u_ff: f64,
    hover: F,
    hte: HoverThrustEstimator<F>,
    integ: F,
    est: Vertical<F>,
    acc_sp: F,
    last_u: F,
    battery: BatteryScale<F>,
    guard: SampleGuard,
}

/// PX4's battery thrust scale (`Battery::computeScale`): the pack voltage
/// and the throttle each low-passed with a 1 s time constant, the cell
/// voltage corrected for the load drop, its state of charge between
/// `BAT1_V_EMPTY` and `BAT1_V_CHARGED`, and `scale = V_charged / V_cell`
/// within [1, 1.3].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BatteryScale<F = f64> {
    /// The filtered voltage and throttle, once a voltage has been seen.
    filt: Option<(F, F)>,
    scale: F,
}

impl<F: Real> Default for BatteryScale<F> {
    fn default() -> Self {
        Self { filt: None, scale: F::ZERO }
    }
}

impl<F: Real> BatteryScale<F> {
    /// The scale after a sample of pack voltage `v` (V) with the last
    /// throttle `thr`; 1 without a usable voltage or with scaling off.
    pub fn update(&mut self, p: &Px4Params, v: F, thr: F, dt: F) -> F {
        let (c, one, zero) = (F::from_f64, F::ONE, F::ZERO);
        if !(p.bat_scale_en && p.bat_n_cells > 0 && v.is_finite() && v > c(2.1) && dt.is_finite() && dt > zero) {
            return self.scale.max(one);
        }
        let a = dt / (one + dt);
        let (vf, tf) = match self.filt {
            Some((vf, tf)) => (vf + a * (v - vf), tf + a * (thr - tf)),
            None => (v, thr),
        };
        self.filt = Some((vf, tf));
        let cell = vf / c(p.bat_n_cells as f64) + tf * c(p.bat_v_load_drop);
        let range = c(p.bat_v_charged - p.bat_v_empty);
        let soc = clamp((cell - c(p.bat_v_empty)) / range, zero, one);
        let s = c(p.bat_v_charged) / (c(p.bat_v_empty) + range * soc);
        self.scale = if s.is_finite() { clamp(s, one, c(1.3)) } else { one };
        self.scale
    }
}

impl Px4Altitude {
    /// The path told hover collective `u_ff` in [0, 1] (`MPC_THR_HOVER`);
    /// the parameters are checked ([`Px4Params::check`]).
    pub fn new(params: Px4Params, u_ff: f64) -> Result<Self, crate::ControlError> {
        Self::with_precision(params, u_ff)
    }
}

impl<F: Real> Px4Altitude<F> {
    /// [`Px4Altitude::new`] in the float type `F`
    /// (`Px4Altitude::<f32>::with_precision`).
    pub fn with_precision(params: Px4Params, u_ff: f64) -> Result<Self, crate::ControlError> {
        params.check()?;
        crate::check_feed_forward(u_ff)?;
        let hte = HoverThrustEstimator::new(u_ff, &params);
        Ok(Self {
            params,
            u_ff,
            hover: hte.hover,
            hte,
            integ: F::ZERO,
            est: Vertical::default(),
            acc_sp: F::ZERO,
            last_u: F::from_f64(u_ff),
            battery: BatteryScale::default(),
            guard: SampleGuard::new(u_ff),
        })
    }

    /// The hover-thrust estimator.
    pub fn estimator(&self) -> &HoverThrustEstimator<F> {
        &self.hte
    }

    /// The hover collective in use (told, or estimated once valid).
    pub fn hover_thrust(&self) -> f64 {
        self.hover.to_f64()
    }
}

impl<F: Real> Controller for Px4Altitude<F> {
    fn name(&self) -> &str {
        "px4"
    }

    fn reset(&mut self) {
        self.hte = HoverThrustEstimator::new(self.u_ff, &self.params);
        self.hover = self.hte.hover;
        self.integ = F::ZERO;
        self.est = Vertical::default();
        self.acc_sp = F::ZERO;
        self.last_u = F::from_f64(self.u_ff);
        self.battery = BatteryScale::default();
        self.guard.reset(self.u_ff);
    }

    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
        if let Some(t) = self.guard.intercept(m.h, self.u_ff) {
            return t;
        }
        // In f64 every conversion below is the identity: the same numbers
        // as before the type was generic.
        let p = self.params;
        let (c, zero) = (F::from_f64, F::ZERO);
        let (g, h, dt) = (c(p.g), c(m.h), c(dt));
        let h_ref = if h_ref.is_finite() { c(h_ref) } else { h };
        let ff = if h_ref_dot.is_finite() { c(h_ref_dot) } else { zero };
        let ok_dt = dt.is_finite() && dt > zero;
        let x = self.est.update(m, ff, dt, ok_dt, p.vel_cutoff_hz, p.acc_cutoff_hz);
        let (vel, first) = (x.vel, !x.has_acc);
        // The hover-thrust estimator (mc_hover_thrust_estimator), then the
        // swap of the hover thrust without a bump (updateHoverThrust).
        if p.use_hte && ok_dt && !first {
            self.hte.predict(dt);
            self.hte.fuse(x.acc, self.last_u, vel, c(p.hte_vz_thr));
            if self.hte.valid() {
                let new = self.hte.hover;
                self.integ += (self.acc_sp + g) * self.hover / new - g - self.acc_sp;
                self.hover = new;
            }
        }
        let acc_ff = x.ref_acc;
        let e = h_ref - h;
        let vel_sp = clamp(c(p.z_p) * e + ff, -c(p.vel_max_down), c(p.vel_max_up));
        let ve = vel_sp - vel;
        self.integ = clamp(self.integ, -g, g);
        let acc = acc_ff + c(p.vel_p) * ve + self.integ - c(p.vel_d) * x.acc;
        let u_unsat = self.hover * (F::ONE + acc / g);
        // Anti-windup: stop integrating when the thrust saturates in the
        // direction the error pushes.
        let (thr_min, thr_max) = (c(p.thr_min), c(p.thr_max));
        let sat_up = u_unsat >= thr_max && ve >= zero;
        let sat_down = u_unsat <= thr_min && ve <= zero;
        if !(sat_up || sat_down) && ok_dt {
            self.integ += c(p.vel_i) * ve * dt;
        }
        self.acc_sp = acc;
        let u = clamp(u_unsat, thr_min, thr_max);
        let u = if u.is_finite() { u } else { c(self.u_ff) };
        // The estimator and the scale see the thrust before the battery
        // scale (mc_rate_control applies it after the position loop).
        let scale = self.battery.update(&p, c(m.voltage), self.last_u, dt);
        self.last_u = u;
        let u = (u * scale).min(F::ONE).to_f64();
        self.guard.commanded(u);
        let hover = self.hover.to_f64();
        Telemetry {
            u,
            e: e.to_f64(),
            e_dot: (ff - vel).to_f64(),
            u_ff: hover,
            u_feedback: u - hover,
            ..Default::default()
        }
    }
}
