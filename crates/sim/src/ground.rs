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
    /// The farthest foot from the reference point, m: with the reference
    /// point higher than this above the ground no foot can touch it.
    pub reach: f64,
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
        let feet = [Vector3::new(w, w, h), Vector3::new(-w, w, h), Vector3::new(-w, -w, h), Vector3::new(w, -w, h)];
        Ok(Contact {
            reach: feet.iter().map(|f| f.norm()).fold(0.0, f64::max),
            feet,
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
    /// When every rotor sees the same distances to the others (a regular
    /// hexagon: 0 once, `L` and `√3 L` twice, `2L` once), those distinct
    /// `d²` with their counts, so a rotor's sum has four terms, not six.
    classes: Option<[(f64, f64); 4]>,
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
        // The distinct distances seen from rotor 0, if every rotor sees the same.
        let sorted = |i: usize| {
            let mut v: [f64; N_ROTORS] = d2[i];
            v.sort_by(f64::total_cmp);
            v
        };
        let first = sorted(0);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.max(1e-12);
        let mut classes: Vec<(f64, f64)> = Vec::new();
        for &x in &first {
            match classes.last_mut() {
                Some((d, n)) if close(x, *d) => *n += 1.0,
                _ => classes.push((x, 1.0)),
            }
        }
        let same = (1..N_ROTORS).all(|i| sorted(i).iter().zip(&first).all(|(a, b)| close(*a, *b)));
        let classes = match (same, classes.as_slice()) {
            (true, &[a, b, c, d]) if a.0 == 0.0 => Some([a, b, c, d]),
            _ => None,
        };
        Self { radius, d2, classes }
    }

    /// `T_IGE/T_OGE` of rotor `i` with its hub `z` metres above the ground.
    /// The rotor's own image is the `d_ii = 0` term of the same sum
    /// (`R² z / (2 (4z²)^{3/2}) = (R/4z)²`), so one loop covers all six.
    #[inline]
    pub fn ratio(&self, i: usize, z: f64) -> f64 {
        let r = self.radius;
        let z = z.max(0.5 * r);
        let (half_r2z, four_z2) = (0.5 * r * r * z, 4.0 * z * z);
        let mut s = 0.0;
        for d2 in &self.d2[i] {
            let x = d2 + four_z2;
            s += half_r2z / (x * x.sqrt());
        }
        1.0 / (1.0 - s)
    }

    /// [`ratio`](Self::ratio) of all six rotors at hub heights `z`. On a
    /// regular hexagon the sum has four distance classes; the own image's
    /// `(4z²)^{3/2} = 8z³` needs no square root, and over a common
    /// denominator `P = Π t_c` (`t_c = (d_c² + 4z²)^{3/2}`) the ratio is
    /// `P / (P − ½R² z Σ_c n_c Π_{k≠c} t_k)`: three square roots and one
    /// division per rotor.
    #[inline(always)]
    pub fn ratios(&self, z: &[f64; N_ROTORS]) -> [f64; N_ROTORS] {
        let Some([c0, c1, c2, c3]) = self.classes else {
            return core::array::from_fn(|i| self.ratio(i, z[i]));
        };
        let r = self.radius;
        let half_r2 = 0.5 * r * r;
        core::array::from_fn(|i| {
            let z = z[i].max(0.5 * r);
            let four_z2 = 4.0 * z * z;
            let t0 = 2.0 * z * four_z2;
            let (x1, x2, x3) = (c1.0 + four_z2, c2.0 + four_z2, c3.0 + four_z2);
            let (t1, t2, t3) = (x1 * x1.sqrt(), x2 * x2.sqrt(), x3 * x3.sqrt());
            let (t01, t23) = (t0 * t1, t2 * t3);
            let num = c0.1 * t1 * t23 + c1.1 * t0 * t23 + c2.1 * t01 * t3 + c3.1 * t01 * t2;
            let p = t01 * t23;
            p / (p - half_r2 * z * num)
        })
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
    fn grouped_sum_equals_the_full_sum_on_the_hexagon() {
        let hubs: [Vector3<f64>; N_ROTORS] = core::array::from_fn(|i| {
            let psi = (30.0 + 60.0 * i as f64).to_radians();
            Vector3::new(0.3 * psi.cos(), 0.3 * psi.sin(), -0.05)
        });
        let g = GroundEffect::new(0.127, &hubs);
        assert!(g.classes.is_some());
        let z = [0.1, 0.2, 0.25, 0.3, 0.5, 3.0];
        let grouped = g.ratios(&z);
        for i in 0..N_ROTORS {
            assert!((grouped[i] / g.ratio(i, z[i]) - 1.0).abs() < 1e-14, "{i}");
        }
        // Rotors off the hexagon take the full sum.
        let mut odd = hubs;
        odd[0].x += 0.05;
        let g = GroundEffect::new(0.127, &odd);
        assert!(g.classes.is_none());
        assert_eq!(g.ratios(&z)[2], g.ratio(2, z[2]));
    }

    #[test]
    fn gear_checks_name_the_key() {
        let e = GroundParams { stiffness: 0.0, ..Default::default() }.check_contact().unwrap_err();
        assert_eq!(e.name, "stiffness");
    }
}
