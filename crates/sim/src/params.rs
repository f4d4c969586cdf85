//! The plant's parameters: one struct with the defaults of `docs/plant.md`, loadable
//! from TOML, validated once into a [`PlantModel`] (linfa's pattern: an
//! unchecked struct and a checked one).

use crate::battery::{Battery, BatteryParams};
use crate::error::ParamError;
use crate::ground::{Contact, GroundEffect, GroundParams};
use crate::motor::{Motor, MotorParams};
use crate::rotor::{RotorModel, RotorParams};
use crate::N_ROTORS;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Every plant parameter, with the defaults of `docs/plant.md` ("Default
/// parameters"). Unknown keys are refused when deserialising.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantParams {
    /// Which effects are on by default: `paper` (the paper's plant: exact
    /// thrust inversion, no pack, no ground) or `realistic` (pack, motors
    /// and ESCs, ground effect and landing gear). Each effect can also be
    /// switched on or off alone.
    pub preset: Preset,
    /// `ideal` (the mixer commands rotor speeds `sqrt(T/k_T)`, exact) or
    /// `motor` (throttle through ESCs and DC motors; default with `realistic`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actuation: Option<Actuation>,
    /// The battery pack.
    pub battery: BatteryParams,
    /// Motors and ESCs (used with `actuation = "motor"`).
    pub motor: MotorParams,
    /// Ground effect and landing gear.
    pub ground: GroundParams,
    /// Take-off mass m, kg (paper, Table I), in [0.001, 10000]. Includes the centred sliding masses.
    pub mass: f64,
    /// Roll inertia Ix, kg·m².
    pub ix: f64,
    /// Pitch inertia Iy, kg·m².
    pub iy: f64,
    /// Yaw inertia Iz, kg·m².
    pub iz: f64,
    /// Product of inertia Ixz, kg·m².
    pub ixz: f64,
    /// Gravitational acceleration g, m/s².
    pub gravity: f64,
    /// Air density ρ, kg/m³.
    pub rho: f64,
    /// Arm length L from the centre to each hub, m.
    pub arm: f64,
    /// Hub height along body z (negative: above the CG), m.
    pub rotor_height: f64,
    /// Blade radius R, m.
    pub radius: f64,
    /// Blades per rotor N_b.
    pub blades: f64,
    /// Blade chord c, m.
    pub chord: f64,
    /// Lift-curve slope a, 1/rad.
    pub lift_slope: f64,
    /// Blade pitch θ0 at 0.75 R, rad.
    pub theta0: f64,
    /// Profile drag coefficient C_D0.
    pub cd0: f64,
    /// Induced power factor k_ind.
    pub k_ind: f64,
    /// Profile power forward-flight factor κ.
    pub kappa: f64,
    /// Whether the rotors produce the in-plane H-force.
    pub h_force: bool,
    /// Minimum rotor speed, rad/s.
    pub omega_min: f64,
    /// Maximum rotor speed, rad/s.
    pub omega_max: f64,
    /// Motor time constant τ_m, s.
    pub tau_motor: f64,
    /// Body drag coefficients (x, y, z), N/(m/s)².
    pub drag: [f64; 3],
    /// Each sliding mass m_s, kg.
    pub slide_mass: f64,
    /// Sliding-mass travel limit (±), m.
    pub slide_travel: f64,
    /// Sliding-mass servo time constant τ_s, s.
    pub slide_tau: f64,
    /// Sliding-mass servo rate limit, m/s.
    pub slide_rate: f64,
    /// Body-z position of both rails (0: through the CG), m.
    pub slide_rail_z: f64,
}

/// `[plant] preset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The paper's plant.
    #[default]
    Paper,
    /// Every effect of `docs/plant.md` on.
    Realistic,
}

/// `[plant] actuation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Actuation {
    /// Exact inversion of static thrust: rotor-speed commands.
    Ideal,
    /// Throttle to ESC duty to DC motor.
    Motor,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            preset: Preset::Paper,
            actuation: None,
            battery: BatteryParams::default(),
            motor: MotorParams::default(),
            ground: GroundParams::default(),
            mass: 3.0,
            ix: 0.04,
            iy: 0.04,
            iz: 0.06,
            ixz: 0.0,
            gravity: 9.81,
            rho: 1.225,
            arm: 0.30,
            rotor_height: -0.05,
            radius: 0.127,
            blades: 2.0,
            chord: 0.0203,
            lift_slope: 5.7,
            theta0: 0.273,
            cd0: 0.025,
            k_ind: 1.15,
            kappa: 4.65,
            h_force: true,
            omega_min: 100.0,
            omega_max: 850.0,
            tau_motor: 0.04,
            drag: [0.04, 0.04, 0.05],
            slide_mass: 0.25,
            slide_travel: 0.10,
            slide_tau: 0.05,
            slide_rate: 0.5,
            slide_rail_z: 0.0,
        }
    }
}

pub(crate) use hexafly_param::short;

/// Check `v` lies in an interval; `lo_open`/`hi_open` choose the brackets.
pub(crate) fn check_range(
    field: &str,
    v: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
    hi_open: bool,
) -> Result<(), ParamError> {
    use hexafly_param::Interval as I;
    let kind = match (lo_open, hi_open) {
        (false, false) => I::Closed,
        (true, false) => I::OpenBelow,
        (false, true) => I::OpenAbove,
        (true, true) => I::Open,
    };
    hexafly_param::in_range(field, v, lo, hi, kind)
}

/// `v > 0`, finite.
pub(crate) fn positive(field: &str, v: f64) -> Result<(), ParamError> {
    check_range(field, v, 0.0, f64::INFINITY, true, true)
}

/// `v ≥ 0`, finite.
pub(crate) fn non_negative(field: &str, v: f64) -> Result<(), ParamError> {
    check_range(field, v, 0.0, f64::INFINITY, false, true)
}

impl PlantParams {
    /// Validate every field once and derive the constants of the model.
    pub fn check(self) -> Result<PlantModel, ParamError> {
        let p = &self;
        // A physical range, so that a tiny mass is blamed on `mass` and not
        // on a field checked against it (`slide_mass`).
        check_range("mass", p.mass, 1e-3, 1e4, false, false)?;
        positive("ix", p.ix)?;
        positive("iy", p.iy)?;
        positive("iz", p.iz)?;
        let lim = (p.ix * p.iz).sqrt();
        check_range("ixz", p.ixz, -lim, lim, true, true)?;
        non_negative("gravity", p.gravity)?;
        positive("rho", p.rho)?;
        // Physical ranges: a hexacopter's arm and rotor from 1 cm up, so that
        // a tiny value is refused here, not met as a singular mixer.
        check_range("arm", p.arm, 0.01, 10.0, false, false)?;
        check_range("rotor_height", p.rotor_height, -1.0, 1.0, false, false)?;
        check_range("radius", p.radius, 0.01, 5.0, false, false)?;
        check_range("blades", p.blades, 1.0, 12.0, false, false)?;
        positive("chord", p.chord)?;
        positive("lift_slope", p.lift_slope)?;
        check_range("theta0", p.theta0, 0.0, 0.8, true, false)?;
        non_negative("cd0", p.cd0)?;
        non_negative("k_ind", p.k_ind)?;
        non_negative("kappa", p.kappa)?;
        non_negative("omega_min", p.omega_min)?;
        check_range("omega_max", p.omega_max, p.omega_min, f64::INFINITY, true, true)?;
        positive("tau_motor", p.tau_motor)?;
        for (i, d) in p.drag.iter().enumerate() {
            non_negative(["drag[0]", "drag[1]", "drag[2]"][i], *d)?;
        }
        check_range("slide_mass", p.slide_mass, 0.0, p.mass, false, true)?;
        positive("slide_travel", p.slide_travel)?;
        positive("slide_tau", p.slide_tau)?;
        positive("slide_rate", p.slide_rate)?;
        check_range("slide_rail_z", p.slide_rail_z, -1.0, 1.0, false, false)?;
        let realistic = p.preset == Preset::Realistic;
        let battery = if p.battery.enabled.unwrap_or(realistic) {
            Some(p.battery.check().map_err(|e| e.prefixed("battery"))?)
        } else {
            None
        };
        let actuation = p.actuation.unwrap_or(if realistic { Actuation::Motor } else { Actuation::Ideal });
        let motor =
            if actuation == Actuation::Motor { Some(p.motor.check().map_err(|e| e.prefixed("motor"))?) } else { None };
        let contact = if p.ground.contact.unwrap_or(realistic) {
            Some(p.ground.check_contact().map_err(|e| e.prefixed("ground"))?)
        } else {
            None
        };
        let effect = p.ground.effect.unwrap_or(realistic);
        let (cd0, theta0) = (p.cd0, p.theta0);
        let model = PlantModel::derive(self, battery, motor, effect, contact);
        if let (Some(m), false) = (&model.motor, model.t_max.is_finite() && model.t_max > 0.0) {
            // Full throttle turns the rotor only while V/R_m exceeds the no-load current.
            let v = model.battery.as_ref().map_or(m.supply_voltage, |b| b.ocv(0.0));
            let most = v / m.no_load_current.max(f64::MIN_POSITIVE);
            return Err(ParamError::new(
                "motor.resistance",
                format!("[0.0001, {}) (V / no_load_current, or the motor never turns)", short(most)),
                short(m.resistance),
            ));
        }
        // The mixer commands yaw through the rotors' drag torque: without
        // profile or induced drag it has no yaw authority and no inverse.
        if !(model.k_q.is_finite() && model.k_q > 0.0) {
            return Err(ParamError::new(
                "cd0",
                "(0, inf) when k_ind = 0 (without a drag torque the mixer cannot command yaw)",
                short(cd0),
            ));
        }
        if !(model.t_max.is_finite() && model.t_max > 0.0) {
            return Err(ParamError::new(
                "theta0",
                format!("a pitch at which the rotor makes thrust (T_max = {})", short(model.t_max)),
                short(theta0),
            ));
        }
        Ok(model)
    }

    /// Whether the pack is modelled.
    pub fn battery_on(&self) -> bool {
        self.battery.enabled.unwrap_or(self.preset == Preset::Realistic)
    }

    /// Whether the landing gear is modelled.
    pub fn contact_on(&self) -> bool {
        self.ground.contact.unwrap_or(self.preset == Preset::Realistic)
    }
}

/// Validated plant parameters with the derived constants.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantModel {
    params: PlantParams,
    /// The rotor model shared by all six rotors.
    pub rotor: RotorModel,
    /// Hub positions in body axes, m.
    pub hubs: [Vector3<f64>; N_ROTORS],
    /// Spin signs d_i (+1/−1): yaw moment contribution `d_i Q_i`.
    pub spin: [f64; N_ROTORS],
    /// Rigid-body inertia tensor (sliding masses centred), kg·m².
    pub inertia: Matrix3<f64>,
    /// Static thrust coefficient k_T, N/(rad/s)².
    pub k_t: f64,
    /// Static torque coefficient k_Q, N·m/(rad/s)².
    pub k_q: f64,
    /// Thrust at Ω_min, N.
    pub t_min: f64,
    /// Thrust at Ω_max (ideal actuation) or at full throttle from a full
    /// pack (motor actuation), N: the collective's unit, `T_total = 6 T_max u`.
    pub t_max: f64,
    /// The pack, when modelled.
    pub battery: Option<Battery>,
    /// The motors, with `actuation = "motor"`.
    pub motor: Option<Motor>,
    /// Ground-effect geometry, when on.
    pub ground_effect: Option<GroundEffect>,
    /// Landing gear, when on.
    pub contact: Option<Contact>,
}

impl PlantModel {
    fn derive(
        params: PlantParams,
        battery: Option<Battery>,
        motor: Option<Motor>,
        effect: bool,
        contact: Option<Contact>,
    ) -> Self {
        let rotor = RotorModel::from(RotorParams {
            rho: params.rho,
            radius: params.radius,
            blades: params.blades,
            chord: params.chord,
            lift_slope: params.lift_slope,
            theta0: params.theta0,
            cd0: params.cd0,
            k_ind: params.k_ind,
            kappa: params.kappa,
            h_force: params.h_force,
        });
        let hubs = core::array::from_fn(|i| {
            let psi = (30.0 + 60.0 * i as f64).to_radians();
            Vector3::new(params.arm * psi.cos(), params.arm * psi.sin(), params.rotor_height)
        });
        let spin = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
        let inertia = Matrix3::new(params.ix, 0.0, -params.ixz, 0.0, params.iy, 0.0, -params.ixz, 0.0, params.iz);
        let k_t = rotor.k_t();
        let k_q = rotor.k_q();
        let (t_min, t_max) = match &motor {
            None => (k_t * params.omega_min * params.omega_min, k_t * params.omega_max * params.omega_max),
            Some(m) => {
                // Full throttle from a full pack (or the fixed supply), the pack's sag left out.
                let v = battery.as_ref().map_or(m.supply_voltage, |b| b.cells * b.cell_ocv(0.0));
                let w = m.steady_speed(1.0, v, k_q);
                (0.0, k_t * w * w)
            }
        };
        let ground_effect = if effect { Some(GroundEffect::new(params.radius, &hubs)) } else { None };
        Self { t_min, t_max, battery, motor, ground_effect, contact, rotor, hubs, spin, inertia, k_t, k_q, params }
    }

    /// The validated parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Hover rotor speed for the nominal mass: `Ω_h = sqrt(m g / (6 k_T))`
    /// (exact: static thrust is `k_T Ω²`).
    pub fn hover_omega(&self, mass: f64) -> f64 {
        (mass * self.params.gravity / (N_ROTORS as f64 * self.k_t)).sqrt()
    }

    /// Hover collective `u_h = m g / (6 T_max)`.
    pub fn hover_collective(&self, mass: f64) -> f64 {
        mass * self.params.gravity / (N_ROTORS as f64 * self.t_max)
    }

    /// An upper bound of the upward acceleration, m/s², of a vehicle of
    /// `mass` kg climbing with its centre of mass at least `altitude` m above
    /// the ground, on no wind: every rotor at [`t_max`](Self::t_max) (full
    /// throttle from a full pack, or Ω_max), times the ground effect at that
    /// altitude (the hubs sit above the centre of mass, where it is
    /// weaker), level, against gravity. Climbing only lowers a rotor's
    /// thrust (the inflow grows), a fault or tilt only lowers the total,
    /// and drag opposes the climb, so no flight of this plant climbs faster.
    pub fn max_climb_acceleration(&self, mass: f64, altitude: f64) -> f64 {
        let ge = self
            .ground_effect
            .as_ref()
            .map_or(1.0, |g| (0..N_ROTORS).map(|i| g.ratio(i, altitude)).fold(1.0, f64::max));
        N_ROTORS as f64 * self.t_max * ge / mass - self.params.gravity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_give_spec_coefficients() {
        let m = PlantParams::default().check().unwrap();
        assert!((m.rotor.solidity() - 0.1018).abs() < 1e-4);
        assert!((m.k_t / 1.4197e-5 - 1.0).abs() < 1e-3, "k_T = {}", m.k_t);
        assert!((m.k_q / 2.150e-7 - 1.0).abs() < 1e-3, "k_Q = {}", m.k_q);
        assert!((m.t_max / 10.26 - 1.0).abs() < 1e-3, "T_max = {}", m.t_max);
        assert!((m.hover_collective(3.0) / 0.478 - 1.0).abs() < 2e-3);
    }

    #[test]
    fn invalid_values_name_field_and_range() {
        let e = PlantParams { mass: -1.0, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.to_string(), "mass should be in [0.001, 10000], but is -1");
        // A tiny mass is blamed on `mass`, in short form.
        let e = PlantParams { mass: 1e-300, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.to_string(), "mass should be in [0.001, 10000], but is 1e-300");
        let e = PlantParams { iy: -0.1, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.name, "iy");
        let e = PlantParams { slide_travel: 0.0, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.name, "slide_travel");
        assert_eq!(e.range, "(0, inf)");
        let e = PlantParams { omega_max: 50.0, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.name, "omega_max");
        let e = PlantParams { mass: f64::NAN, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.name, "mass");
    }

    #[test]
    fn a_motor_that_cannot_turn_is_named() {
        let mut p = PlantParams { actuation: Some(Actuation::Motor), ..Default::default() };
        p.motor.resistance = 100.0;
        let e = p.check().unwrap_err();
        assert_eq!(
            e.to_string(),
            "motor.resistance should be in [0.0001, 50.4) (V / no_load_current, or the motor never turns), but is 100"
        );
    }

    #[test]
    fn toml_overrides_and_unknown_keys() {
        let p: PlantParams = toml::from_str("mass = 3.5\ndrag = [0.1, 0.1, 0.2]").unwrap();
        assert_eq!(p.mass, 3.5);
        assert_eq!(p.ix, 0.04);
        let e = toml::from_str::<PlantParams>("masss = 3.5").unwrap_err().to_string();
        assert!(e.contains("unknown field `masss`"), "{e}");
        let e = toml::from_str::<PlantParams>("mass = \"heavy\"").unwrap_err().to_string();
        assert!(e.contains("mass") || e.contains("invalid type"), "{e}");
    }
}
