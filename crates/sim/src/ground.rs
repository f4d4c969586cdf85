//! The ground (`docs/plant.md`, "Ground effect" and "Ground contact").
//!
//! **Ground effect** by the method of images, in the multirotor form of
//! Sanchez-Cuevas, Heredia and Ollero (2017): each rotor is a source whose
//! image below the ground induces an upwash at every rotor, so that at
//! constant rotor speed
//!
//! `T_IGE/T_OGE = 1 / (1 − (R/4z)² − Σ_{j≠i} R² z / (2 (d_ij² + 4z²)^{3/2}))`
//!
//! with `z` the hub's height above the ground and `d_ij` the distance
//! between rotors i and j. The first term alone is Cheeseman and Bennett's
//! single-rotor result; a quadrotor's two neighbours at `d` and one at
//! `√2 d` give Sanchez-Cuevas et al.'s equation without its body term
//! (which needs a coefficient measured on the airframe, and is not
//! modelled). The images are valid for `z/R ≥ 0.5`; below that the value
//! at `z = 0.5 R` is held.
//!
//! **Ground contact**: four feet on a square of half-width `w` at body
//! depth `gear_height` under the reference point, each a spring-damper
//! normal force `F_n = max(0, k δ + c δ̇)` with regularised Coulomb
//! friction `F_t = −μ F_n v_t / sqrt(|v_t|² + v_ε²)`.

use crate::error::ParamError;
use crate::params::check_range;
use crate::N_ROTORS;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// `[plant.ground]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundParams {
    /// Ground effect on every rotor (default: on with `preset = "realistic"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub effect: Option<bool>,
    /// Landing gear and ground contact (default: on with `preset = "realistic"`).
    /// Without it, touching the ground ends the flight as a crash.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<bool>,
    /// Depth of the feet below the reference point (body z), m.
    pub gear_height: f64,
    /// Half the side of the square the four feet stand on, m.
    pub gear_half_width: f64,
    /// Normal stiffness per foot, N/m.
    pub stiffness: f64,
    /// Normal damping per foot, N·s/m.
    pub damping: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Speed below which friction is regularised (`v_ε`), m/s.
    pub friction_speed: f64,
    /// A touchdown faster than this breaks the gear: a crash, m/s.
    pub crash_speed: f64,
}

impl Default for GroundParams {
    fn default() -> Self {
        Self {
            effect: None,
            contact: None,
            gear_height: 0.20,
            gear_half_width: 0.15,
            stiffness: 1.0e4,
            damping: 150.0,
            friction: 0.8,
            friction_speed: 0.05,
            crash_speed: 4.0,
        }
    }
}

/// Validated landing gear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Feet in body axes, m.
    pub feet: [Vector3<f64>; 4],
    /// Normal stiffness per foot, N/m.
    pub stiffness: f64,
    /// Normal damping per foot, N·s/m.
    pub damping: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Friction regularisation speed, m/s.
    pub friction_speed: f64,
    /// Crash speed, m/s.
    pub crash_speed: f64,
}

impl GroundParams {
    /// Validate the gear (used only when contact is on).
    pub fn check_contact(&self) -> Result<Contact, ParamError> {
        check_range("gear_height", self.gear_height, 0.01, 2.0, false, false)?;
        check_range("gear_half_width", self.gear_half_width, 0.01, 2.0, false, false)?;
        check_range("stiffness", self.stiffness, 10.0, 1e6, false, false)?;
        check_range("damping", self.damping, 0.0, 1e5, false, false)?;
        check_range("friction", self.friction, 0.0, 2.0, false, false)?;
        check_range("friction_speed", self.friction_speed, 1e-3, 1.0, false, false)?;
        check_range("crash_speed", self.crash_speed, 0.1, 100.0, false, false)?;
        let (w, h) = (self.gear_half_width, self.gear_height);
        Ok(Contact {
            feet: [Vector3::new(w, w, h), Vector3::new(-w, w, h), Vector3::new(-w, -w, h), Vector3::new(w, -w, h)],
            stiffness: self.stiffness,
            damping: self.damping,
            friction: self.friction,
            friction_speed: self.friction_speed,
            crash_speed: self.crash_speed,
        })
    }
}

/// Ground-effect geometry: rotor radius and the squared distances between rotors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundEffect {
    /// Rotor radius R, m.
    pub radius: f64,
    /// `d_ij²` for every pair (0 on the diagonal), m².
    pub d2: [[f64; N_ROTORS]; N_ROTORS],
}

impl GroundEffect {
    /// The geometry of rotors at `hubs` (body axes) of radius `radius`.
    pub fn new(radius: f64, hubs: &[Vector3<f64>; N_ROTORS]) -> Self {
        let d2 = core::array::from_fn(|i| {
            core::array::from_fn(|j| {
                let d = hubs[i] - hubs[j];
                d.x * d.x + d.y * d.y
            })
        });
        Self { radius, d2 }
    }

    /// `T_IGE/T_OGE` of rotor `i` with its hub `z` metres above the ground.
    #[inline]
    pub fn ratio(&self, i: usize, z: f64) -> f64 {
        let r = self.radius;
        let z = z.max(0.5 * r);
        let r2 = r * r;
        let mut s = r2 / (16.0 * z * z);
        let four_z2 = 4.0 * z * z;
        for j in 0..N_ROTORS {
            if j != i {
                let x = self.d2[i][j] + four_z2;
                s += 0.5 * r2 * z / (x * x.sqrt());
            }
        }
        1.0 / (1.0 - s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_rotor_term_is_cheeseman_bennett() {
        // With the neighbours far away only the rotor's own image remains.
        let far: [Vector3<f64>; N_ROTORS] = core::array::from_fn(|i| Vector3::new(1e6 * i as f64, 0.0, 0.0));
        let g = GroundEffect::new(0.127, &far);
        for z_over_r in [0.5f64, 0.75, 1.0, 2.0, 4.0] {
            let z = z_over_r * 0.127;
            let cb = 1.0 / (1.0 - (1.0 / (4.0 * z_over_r)).powi(2));
            assert!((g.ratio(0, z) / cb - 1.0).abs() < 1e-9, "z/R {z_over_r}");
        }
    }

    #[test]
    fn gear_checks_name_the_key() {
        let e = GroundParams { stiffness: 0.0, ..Default::default() }.check_contact().unwrap_err();
        assert_eq!(e.field, "stiffness");
    }
}
