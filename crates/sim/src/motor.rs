//! Brushless DC motors behind ESCs (`docs/plant.md`, "Motor and ESC"):
//! the collective becomes a throttle. Each ESC applies `d V` (duty `d`
//! times the bus voltage) to a motor of speed constant `K_v`, winding
//! resistance `R_m` and no-load current `I_0`:
//!
//! `I = (d V − k_e Ω)/R_m`, `J Ω̇ = k_e (I − I_0 φ(Ω)) − η Q(Ω)`,
//!
//! `k_e = 60/(2π K_v)` V·s/rad (equal to the torque constant in SI units),
//! `φ(Ω) = tanh(Ω/10 rad/s)` so that friction vanishes at rest, `Q` the
//! blade-element torque and `η` the rotor's efficiency. The winding
//! inductance (an electrical time constant of about 0.2 ms) is neglected.
//! An ideal ESC passes power: the pack current is `Σ d_i I_i`.

use crate::error::ParamError;
use crate::params::check_range;
use serde::{Deserialize, Serialize};

/// `[plant.motor]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotorParams {
    /// Speed constant K_v, rpm/V.
    pub kv: f64,
    /// Winding resistance R_m, Ω.
    pub resistance: f64,
    /// No-load current I_0, A.
    pub no_load_current: f64,
    /// Rotor (motor bell and propeller) inertia about the shaft J, kg·m².
    pub inertia: f64,
    /// The mixer's *nominal* thrust curve: normalised thrust
    /// `x = (1 − f) d + f d²` (PX4's `THR_MDL_FAC`); the mixer inverts it
    /// to turn each rotor's thrust into a duty. The plant's true curve
    /// follows from the motor and the rotor, so the difference is model
    /// error, as on a real vehicle. The default is ArduPilot's shipped
    /// `MOT_THST_EXPO` (0.65); the fit to this motor and rotor is 0.98.
    pub thrust_curve: f64,
    /// Bus voltage when the pack is not modelled, V.
    pub supply_voltage: f64,
    /// The ESC's current limit per motor, A: beyond it the ESC lowers the
    /// voltage it applies (a spin-up from rest draws tens of amperes). It
    /// limits motoring current; braking current (`d V < k_e Ω`, the ESC's
    /// complementary switching returning power to the bus) is not limited.
    pub current_limit: f64,
}

impl Default for MotorParams {
    fn default() -> Self {
        Self {
            kv: 340.0,
            resistance: 0.12,
            no_load_current: 0.5,
            inertia: 1.0e-4,
            thrust_curve: 0.65,
            supply_voltage: 25.2,
            current_limit: 30.0,
        }
    }
}

/// Speed scale of the friction ramp `tanh(Ω/Ω_f)`, rad/s.
pub const FRICTION_RAMP: f64 = 10.0;
const INV_FRICTION_RAMP: f64 = 1.0 / FRICTION_RAMP;

/// `tanh(Ω/Ω_f)`; beyond `Ω/Ω_f = 19.1` it is 1.0 to the last bit, so
/// the flying rotor skips the hyperbolic tangent.
#[inline]
pub fn friction_ramp(omega: f64) -> f64 {
    let x = omega * INV_FRICTION_RAMP;
    if x > 19.1 {
        1.0
    } else {
        x.tanh()
    }
}

/// A validated motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motor {
    /// Back-EMF (and torque) constant k_e, V·s/rad.
    pub k_e: f64,
    /// Winding resistance, Ω.
    pub resistance: f64,
    /// `1/R_m`, 1/Ω.
    pub inv_resistance: f64,
    /// No-load current, A.
    pub no_load_current: f64,
    /// Rotor inertia, kg·m².
    pub inertia: f64,
    /// `1/J`, 1/(kg·m²).
    pub inv_inertia: f64,
    /// Nominal thrust-curve factor f.
    pub thrust_curve: f64,
    /// Bus voltage without a pack, V.
    pub supply_voltage: f64,
    /// ESC current limit per motor, A.
    pub current_limit: f64,
}

/// The bus at one instant: its voltage, each motor's current and the pack current.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bus<const N: usize> {
    /// Bus (pack terminal) voltage, V.
    pub voltage: f64,
    /// Each motor's winding current, A.
    pub motor_current: [f64; N],
    /// Pack current, A.
    pub pack_current: f64,
}

impl MotorParams {
    /// Validate every field.
    pub fn check(&self) -> Result<Motor, ParamError> {
        check_range("kv", self.kv, 1.0, 1e5, false, false)?;
        check_range("resistance", self.resistance, 1e-4, 100.0, false, false)?;
        check_range("no_load_current", self.no_load_current, 0.0, 100.0, false, false)?;
        check_range("inertia", self.inertia, 1e-7, 1.0, false, false)?;
        check_range("thrust_curve", self.thrust_curve, 0.0, 1.0, false, false)?;
        check_range("supply_voltage", self.supply_voltage, 0.5, 1000.0, false, false)?;
        check_range("current_limit", self.current_limit, 0.1, 1e4, false, false)?;
        Ok(Motor {
            k_e: 60.0 / (core::f64::consts::TAU * self.kv),
            resistance: self.resistance,
            inv_resistance: 1.0 / self.resistance,
            no_load_current: self.no_load_current,
            inertia: self.inertia,
            inv_inertia: 1.0 / self.inertia,
            thrust_curve: self.thrust_curve,
            supply_voltage: self.supply_voltage,
            current_limit: self.current_limit,
        })
    }
}

impl Motor {
    /// Winding current at duty `d`, bus voltage `v` and speed `omega`, A.
    #[inline]
    pub fn current(&self, d: f64, v: f64, omega: f64) -> f64 {
        (d * v - self.k_e * omega) * self.inv_resistance
    }

    /// The bus for duties `d` and speeds `omega`, fed by a pack of
    /// open-circuit voltage `E` and resistance `R_b` (`pack = Some((E, R_b))`)
    /// or by the fixed supply. An ideal ESC passes power, so the pack
    /// current is `Σ V_applied,i I_i / V`. A motor below its current limit
    /// sees `d V`: with `g = R_b/R_m` the bus solves
    /// `A V² − B V + R_b P_c = 0`, `A = 1 + g Σ d²`, `B = E + g Σ d k_e Ω`,
    /// where `P_c` is the power of the motors held at the limit (their
    /// current fixed, their voltage `k_e Ω + R_m I_lim`). Which motors are
    /// held depends on `V`, so the set is grown until it is consistent.
    pub fn bus<const N: usize>(&self, d: &[f64; N], omega: &[f64; N], pack: Option<(f64, f64)>) -> Bus<N> {
        let lim = self.current_limit;
        let solve = |held: &[bool; N]| -> f64 {
            let Some((e, r_b)) = pack else { return self.supply_voltage };
            let g = r_b * self.inv_resistance;
            let (mut a, mut b, mut p_c) = (1.0, e, 0.0);
            for i in 0..N {
                if held[i] {
                    p_c += (self.k_e * omega[i] + self.resistance * lim) * lim;
                } else {
                    a += g * d[i] * d[i];
                    b += g * d[i] * self.k_e * omega[i];
                }
            }
            if p_c == 0.0 {
                b / a
            } else {
                (b + (b * b - 4.0 * a * r_b * p_c).max(0.0).sqrt()) / (2.0 * a)
            }
        };
        // Usually no motor is at its limit: one solve, one pass.
        let mut held = [false; N];
        let mut v = solve(&held);
        let mut motor_current: [f64; N] = core::array::from_fn(|i| self.current(d[i], v, omega[i]));
        if motor_current.iter().any(|&i| i > lim) {
            // Grow the held set until it is consistent with the voltage it gives.
            for _ in 0..N {
                let mut grew = false;
                for i in 0..N {
                    if !held[i] && self.current(d[i], v, omega[i]) > lim {
                        held[i] = true;
                        grew = true;
                    }
                }
                if !grew {
                    break;
                }
                v = solve(&held);
            }
            motor_current = core::array::from_fn(|i| if held[i] { lim } else { self.current(d[i], v, omega[i]) });
        }
        // The ESC passes power: d V I when it applies d V, V_applied I when it limits.
        let inv_v = 1.0 / v.max(1e-9);
        let mut pack_current = 0.0;
        for i in 0..N {
            pack_current += if held[i] {
                (self.k_e * omega[i] + self.resistance * lim) * lim * inv_v
            } else {
                d[i] * motor_current[i]
            };
        }
        Bus { voltage: v, motor_current, pack_current }
    }

    /// Shaft torque the motor delivers at winding current `i` and speed `omega`, N·m.
    #[inline]
    pub fn shaft_torque(&self, i: f64, omega: f64) -> f64 {
        self.k_e * (i - self.no_load_current * friction_ramp(omega))
    }

    /// Steady speed at duty `d` and constant voltage `v` against a load
    /// `k_q Ω²` (the static rotor), from the positive root of
    /// `k_q Ω² + (k_e²/R) Ω − k_e (d V/R − I_0) = 0` (friction at full
    /// strength, `Ω ≫` [`FRICTION_RAMP`]), rad/s.
    pub fn steady_speed(&self, d: f64, v: f64, k_q: f64) -> f64 {
        let (a, b) = (k_q, self.k_e * self.k_e / self.resistance);
        let c = -self.k_e * (d * v / self.resistance - self.no_load_current);
        if c >= 0.0 {
            return 0.0;
        }
        2.0 * (-c) / (b + (b * b - 4.0 * a * c).sqrt())
    }

    /// The nominal thrust curve's inverse: the duty for normalised thrust `x ∈ [0, 1]`.
    #[inline]
    pub fn duty_for_thrust_fraction(&self, x: f64) -> f64 {
        let x = x.clamp(0.0, 1.0);
        let f = self.thrust_curve;
        if f <= 0.0 {
            return x;
        }
        let g = 1.0 - f;
        // The positive root of f d² + g d − x = 0, written without cancellation.
        2.0 * x / (g + (g * g + 4.0 * f * x).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_curve_inverts() {
        let m = MotorParams::default().check().unwrap();
        for i in 0..=20 {
            let d = i as f64 / 20.0;
            let x = (1.0 - m.thrust_curve) * d + m.thrust_curve * d * d;
            assert!((m.duty_for_thrust_fraction(x) - d).abs() < 1e-12);
        }
        let lin = Motor { thrust_curve: 0.0, ..m };
        assert_eq!(lin.duty_for_thrust_fraction(0.3), 0.3);
    }

    #[test]
    fn bus_without_limit_solves_the_linear_equation_and_limit_holds_current() {
        let m = MotorParams { current_limit: 1e4, ..Default::default() }.check().unwrap();
        let (d, w) = ([0.5, 0.6, 0.7], [300.0, 400.0, 500.0]);
        let (e, r_b) = (25.0, 0.05);
        let bus = m.bus(&d, &w, Some((e, r_b)));
        // V = E − R_b Σ d_i I_i with I_i = (d_i V − k_e Ω_i)/R_m.
        let back = e - r_b * bus.pack_current;
        assert!((bus.voltage - back).abs() < 1e-12);
        for i in 0..3 {
            assert!((bus.motor_current[i] - m.current(d[i], bus.voltage, w[i])).abs() < 1e-12);
        }
        // From rest at full duty every motor is held at the limit, and the
        // pack delivers exactly the held motors' power.
        let lim = MotorParams::default().check().unwrap();
        let bus = lim.bus(&[1.0; 3], &[0.0; 3], Some((e, r_b)));
        assert!(bus.motor_current.iter().all(|&i| i == 30.0));
        let p_motors: f64 = 3.0 * lim.resistance * 30.0 * 30.0;
        assert!((bus.voltage * bus.pack_current - p_motors).abs() < 1e-9);
        assert!((bus.voltage - (e - r_b * bus.pack_current)).abs() < 1e-9);
    }

    #[test]
    fn out_of_range_is_named() {
        let e = MotorParams { kv: 0.0, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.name, "kv");
        let e = MotorParams { thrust_curve: 1.5, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.to_string(), "thrust_curve should be in [0, 1], but is 1.5");
    }
}
