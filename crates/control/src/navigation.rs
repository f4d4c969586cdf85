//! The vertical navigation filter an autopilot flies on: the altitude
//! sensor fused with the vertical accelerometer, so that the climb rate is
//! the integral of a measured acceleration rather than the derivative of a
//! noisy altitude.
//!
//! A third-order complementary filter with one time constant τ, as
//! ArduCopter's `AP_InertialNav` had it before its EKF (`INAV_TC_Z`,
//! default 5 s, gains `k1 = 3/τ`, `k2 = 3/τ²`, `k3 = 1/τ³`: a triple pole
//! at `s = −1/τ`): the accelerometer drives altitude and climb rate; the
//! altitude error corrects the altitude (`k1`), the climb rate (`k2`) and
//! an accelerometer bias (`k3`). Ours, where ArduPilot's differs: each
//! sample is predicted to its time with the acceleration measured over the
//! period before it and then corrected with the altitude of the same time
//! (ArduPilot corrects against a stored estimate 150 ms old, its
//! barometer's delay); a missing altitude sample corrects nothing (ArduPilot
//! applies the last error again); a missing acceleration predicts with the
//! bias estimate alone, so the filter still smooths an altitude-only
//! sensor.
//!
//! It knows no plant: kinematics only. `no_std`, no allocation, in `f64`
//! or `f32`.

use crate::{in_range, ControlError, Measurement};
use genefis::Real;

/// `INAV_TC_Z`: ArduCopter's default vertical time constant, s.
pub const INAV_TC_Z: f64 = 5.0;

/// The longest time constant accepted, s (ArduPilot's `set_time_constant_z`
/// takes `0 < τ < 30`).
pub const MAX_TIME_CONSTANT: f64 = 30.0;

/// The vertical complementary filter (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct InertialNav<F = f64> {
    k1: F,
    k2: F,
    k3: F,
    /// Altitude from the integrated acceleration alone, m.
    base: F,
    /// The summed altitude corrections, m.
    correction: F,
    /// Climb rate, m/s.
    vel: F,
    /// Bias correction added to the measured acceleration, m/s².
    acc_correction: F,
    started: bool,
}

impl<F: Real> InertialNav<F> {
    /// A filter with time constant `time_constant` s, in `(0, 30]`. The
    /// discrete update diverges when τ is below about two sample periods;
    /// keep it at ten or more (scenario files require that).
    pub fn new(time_constant: f64) -> Result<Self, ControlError> {
        in_range("time_constant", time_constant, 0.0, MAX_TIME_CONSTANT, true)?;
        let tau = time_constant;
        Ok(Self::with_gains(
            F::from_f64(3.0 / tau),
            F::from_f64(3.0 / (tau * tau)),
            F::from_f64(1.0 / (tau * tau * tau)),
        ))
    }

    /// No sample seen yet, with gains `k1`, `k2`, `k3`.
    fn with_gains(k1: F, k2: F, k3: F) -> Self {
        Self { k1, k2, k3, base: F::ZERO, correction: F::ZERO, vel: F::ZERO, acc_correction: F::ZERO, started: false }
    }

    /// Back to the state at construction (no sample seen).
    pub fn reset(&mut self) {
        *self = Self::with_gains(self.k1, self.k2, self.k3);
    }

    /// The estimated altitude (m), climb rate (m/s) and the accelerometer
    /// bias the filter has taken out (m/s², subtracted from the
    /// measurement); NaN altitude and rate before the first altitude.
    pub fn estimate(&self) -> (F, F, F) {
        let bias = F::ZERO - self.acc_correction;
        if !self.started {
            let nan = F::from_f64(f64::NAN);
            return (nan, nan, bias);
        }
        (self.base + self.correction, self.vel, bias)
    }

    /// One sample `dt` s after the last: predict with the measured
    /// acceleration `acc` (m/s², up positive, gravity removed; NaN when
    /// there is none), then correct with the altitude `h` (m; NaN when the
    /// sample is missing). The first finite altitude starts the filter
    /// there, at the climb rate `h_dot0` if that is finite, else at rest.
    /// A `dt` that is not finite and positive changes nothing. Returns the
    /// estimated altitude and climb rate.
    pub fn update(&mut self, h: F, acc: F, h_dot0: F, dt: F) -> (F, F) {
        if !self.started {
            if h.is_finite() {
                self.base = h;
                self.vel = if h_dot0.is_finite() { h_dot0 } else { F::ZERO };
                self.started = true;
            }
        } else if dt.is_finite() && dt > F::ZERO {
            let a = if acc.is_finite() { acc } else { F::ZERO };
            let dv = (a + self.acc_correction) * dt;
            self.base += (self.vel + dv * F::from_f64(0.5)) * dt;
            self.vel += dv;
            if h.is_finite() {
                let err = h - (self.base + self.correction);
                self.acc_correction += err * self.k3 * dt;
                self.vel += err * self.k2 * dt;
                self.correction += err * self.k1 * dt;
            }
        }
        let (h, v, _) = self.estimate();
        (h, v)
    }

    /// [`update`](Self::update) on a [`Measurement`] (its `h`, `acc_z`,
    /// and `h_dot` for the start), in `f64`: the measurement the controller
    /// flies on, with the estimated altitude and climb rate and the
    /// bias-corrected acceleration (NaN where there was none); the voltage
    /// as measured.
    pub fn filter(&mut self, m: &Measurement, dt: f64) -> Measurement {
        let (h, v) = self.update(F::from_f64(m.h), F::from_f64(m.acc_z), F::from_f64(m.h_dot), F::from_f64(dt));
        let acc_z = if m.acc_z.is_finite() { m.acc_z + self.acc_correction.to_f64() } else { f64::NAN };
        Measurement { h: h.to_f64(), h_dot: v.to_f64(), voltage: m.voltage, acc_z }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic stand-in for white noise in [−1, 1] (no rand in a
    /// no_std crate's unit tests).
    fn noise(k: u64) -> f64 {
        let x = k.wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    #[test]
    fn gains_are_a_triple_pole_at_minus_one_over_tau() {
        let f = InertialNav::<f64>::new(INAV_TC_Z).unwrap();
        // (s + 1/τ)³ = s³ + 3/τ s² + 3/τ² s + 1/τ³.
        assert_eq!((f.k1, f.k2, f.k3), (0.6, 0.12, 0.008));
        assert!(InertialNav::<f64>::new(0.0).is_err());
        assert!(InertialNav::<f64>::new(30.5).is_err());
        assert!(InertialNav::<f64>::new(f64::NAN).is_err());
    }

    #[test]
    fn a_biased_accelerometer_and_noisy_altitude_give_the_true_climb_rate() {
        // A sine climb, 1 m at 0.05 Hz, sampled at 100 Hz: altitude with
        // 2 cm noise, acceleration with a 0.3 m/s² bias and 0.1 m/s² noise.
        let dt = 0.01;
        let w = 2.0 * core::f64::consts::PI * 0.05;
        let mut f = InertialNav::<f64>::new(INAV_TC_Z).unwrap();
        let (mut sq_v, mut sq_diff, mut sq_h, mut n) = (0.0, 0.0, 0.0, 0.0);
        let mut prev_h = f64::NAN;
        for k in 0..60_000u64 {
            let t = k as f64 * dt;
            let (h, v, a) = ((w * t).sin(), w * (w * t).cos(), -w * w * (w * t).sin());
            let hm = h + 0.02 * 1.732 * noise(2 * k);
            let am = a + 0.3 + 0.1 * 1.732 * noise(2 * k + 1);
            let (he, ve) = f.update(hm, am, f64::NAN, dt);
            if t > 60.0 {
                sq_v += (ve - v).powi(2);
                sq_h += (he - h).powi(2);
                sq_diff += ((hm - prev_h) / dt - v).powi(2);
                n += 1.0;
            }
            prev_h = hm;
        }
        let (rv, rh, rd) = ((sq_v / n).sqrt(), (sq_h / n).sqrt(), (sq_diff / n).sqrt());
        assert!(rv < 0.015, "climb-rate error {rv} m/s");
        assert!(rh < 0.012, "altitude error {rh} m (the sensor's noise is 0.02)");
        assert!(rd > 100.0 * rv, "differencing the altitude gives {rd} m/s, the filter {rv}");
        assert!((f.estimate().2 - 0.3).abs() < 0.02, "bias {}", f.estimate().2);
    }

    #[test]
    fn starts_at_the_first_altitude_and_coasts_through_dropouts() {
        let mut f = InertialNav::<f64>::new(2.0).unwrap();
        let (h, v) = f.update(f64::NAN, 0.0, f64::NAN, 0.01);
        assert!(h.is_nan() && v.is_nan(), "no altitude yet");
        assert_eq!(f.update(4.0, 0.0, 0.5, 0.01), (4.0, 0.5));
        // 100 missing altitudes at a constant climb: the prediction alone.
        for _ in 0..100 {
            f.update(f64::NAN, 0.0, f64::NAN, 0.01);
        }
        let (h, v) = f.update(f64::NAN, 0.0, f64::NAN, 0.01);
        assert!((v - 0.5).abs() < 1e-12 && (h - (4.0 + 0.5 * 1.01)).abs() < 1e-9, "{h} {v}");
        // A bad dt changes nothing.
        let before = f;
        f.update(9.0, 3.0, f64::NAN, f64::NAN);
        f.update(9.0, 3.0, f64::NAN, -1.0);
        assert_eq!(f, before);
        f.reset();
        assert!(f.estimate().0.is_nan());
    }

    #[test]
    fn f32_follows_f64() {
        let (mut a, mut b) = (InertialNav::<f64>::new(5.0).unwrap(), InertialNav::<f32>::new(5.0).unwrap());
        for k in 0..10_000u64 {
            let t = k as f64 * 0.01;
            let h = 0.5 * (0.3 * t).sin() + 0.01 * noise(k);
            let acc = -0.045 * (0.3 * t).sin() + 0.2;
            let (ha, va) = a.update(h, acc, f64::NAN, 0.01);
            let (hb, vb) = b.update(h as f32, acc as f32, f32::NAN, 0.01);
            assert!((ha - hb as f64).abs() < 1e-3 && (va - vb as f64).abs() < 1e-3, "{k}: {ha} {hb} {va} {vb}");
        }
    }
}
