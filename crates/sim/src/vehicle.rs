//! The vehicle an altitude controller flies: the plant plus the inner
//! attitude loop, the allocator (rotors for fast moment demand, sliding
//! masses for slow trim) and the mixer. Its only control input is the
//! normalised collective `u ∈ [0, 1]`, `T_total = 6 T_max u`.

use crate::attitude::{AttitudeController, AttitudeParams};
use crate::error::{ParamError, SimError};
use crate::mixer::Mixer;
use crate::params::PlantParams;
use crate::plant::{Hexacopter, Inputs, StepStatus};
use crate::N_ROTORS;
use nalgebra::{Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// Everything the vehicle is built from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Plant parameters.
    pub plant: PlantParams,
    /// Attitude-loop gains.
    pub attitude: AttitudeParams,
    /// Whether slow moment demand goes to the sliding masses.
    #[serde(skip)]
    pub disable_sliding_masses: bool,
}

/// Plant + attitude loop + allocator + mixer.
#[derive(Debug, Clone)]
pub struct Vehicle {
    plant: Hexacopter,
    attitude: AttitudeController,
    mixer: Mixer,
    use_masses: bool,
    heading: f64,
    last_thrusts: [f64; N_ROTORS],
    last_collective: f64,
    mixer_eta: [f64; N_ROTORS],
}

impl Vehicle {
    /// A vehicle in trimmed hover at `altitude` metres, or resting on its
    /// landing gear for `altitude = 0` (which needs the gear).
    pub fn new(params: VehicleParams, altitude: f64) -> Result<Self, ParamError> {
        let contact = params.plant.contact_on();
        let on_ground = altitude == 0.0 && contact;
        // With landing gear a start in the air must have the feet clear of the ground.
        let lowest = if contact { params.plant.ground.gear_height } else { 0.0 };
        if !(on_ground || altitude.is_finite() && altitude > 0.0 && altitude >= lowest) {
            let range = if contact {
                format!("0 (on the landing gear) or [{lowest}, inf) (the feet clear of the ground)")
            } else {
                "(0, inf), or 0 with ground.contact".to_string()
            };
            return Err(ParamError::new("altitude", range, altitude));
        }
        let model = params.plant.check().map_err(|e| e.prefixed("plant"))?;
        let attitude = AttitudeController::new(params.attitude).map_err(|e| e.prefixed("attitude"))?;
        let mixer = Mixer::new(&model);
        let plant = match on_ground {
            true => Hexacopter::on_ground(model).ok_or_else(|| ParamError::new("altitude", "(0, inf)", altitude))?,
            false => Hexacopter::new(model, altitude),
        };
        let u_h = plant.model().hover_collective(plant.total_mass());
        Ok(Self {
            plant,
            attitude,
            mixer,
            use_masses: !params.disable_sliding_masses,
            heading: 0.0,
            last_thrusts: [0.0; N_ROTORS],
            last_collective: u_h,
            mixer_eta: [1.0; N_ROTORS],
        })
    }

    /// The plant.
    pub fn plant(&self) -> &Hexacopter {
        &self.plant
    }

    /// The plant, mutably (faults, payload).
    pub fn plant_mut(&mut self) -> &mut Hexacopter {
        &mut self.plant
    }

    /// The mixer.
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// Hover collective for the nominal (payload-free) mass: the feed-forward
    /// every altitude controller is given.
    pub fn nominal_hover_collective(&self) -> f64 {
        let m = self.plant.model();
        m.hover_collective(m.params().mass)
    }

    /// Rotor thrusts the mixer asked for in the last step, N.
    pub fn commanded_thrusts(&self) -> &[f64; N_ROTORS] {
        &self.last_thrusts
    }

    /// The collective applied in the last step.
    pub fn last_collective(&self) -> f64 {
        self.last_collective
    }

    /// One plant step of `dt` with collective `u` (clipped to [0, 1]) and
    /// earth-axes wind `wind` (m/s). A non-finite `u` is refused.
    pub fn step(&mut self, u: f64, wind: Vector3<f64>, dt: f64) -> Result<StepStatus, SimError> {
        if !u.is_finite() {
            return Err(SimError::BadInput("collective must be finite"));
        }
        let u = u.clamp(0.0, 1.0);
        self.last_collective = u;
        // The allocator knows of rotor faults and redistributes thrust.
        let eta: [f64; N_ROTORS] = core::array::from_fn(|i| self.plant.faults()[i].efficiency);
        if eta != self.mixer_eta {
            self.mixer = Mixer::with_efficiency(self.plant.model(), &eta);
            self.mixer_eta = eta;
        }
        let s = *self.plant.state();
        let model = self.plant.model();
        let p = model.params();
        let total = 6.0 * self.mixer.t_max * u;
        let demand =
            self.attitude.update(&s.euler(), &s.rates, &Vector3::new(0.0, 0.0, self.heading), &model.inertia, dt);
        let mut slide_cmd = [0.0; 2];
        let mut rotor_moment = demand.total;
        if self.use_masses && total > 1e-6 && p.slide_mass > 0.0 {
            let m = self.plant.total_mass();
            let k = total * p.slide_mass / m;
            // M_pitch ≈ −T m_s x_s / m, M_roll ≈ +T m_s y_s / m.
            slide_cmd[0] = (-demand.slow.y / k).clamp(-p.slide_travel, p.slide_travel);
            slide_cmd[1] = (demand.slow.x / k).clamp(-p.slide_travel, p.slide_travel);
            rotor_moment.x -= k * s.slide[1];
            rotor_moment.y += k * s.slide[0];
        }
        let f = self.mixer.mix(&Vector4::new(total, rotor_moment.x, rotor_moment.y, rotor_moment.z));
        self.last_thrusts = f;
        // Speed commands for ideal actuation, throttles for motors (the other stays zero).
        let (omega_cmd, throttle) = match &self.plant.model().motor {
            None => (core::array::from_fn(|i| self.mixer.omega_for_thrust(f[i])), [0.0; N_ROTORS]),
            Some(m) => {
                let inv = 1.0 / self.mixer.t_max;
                ([0.0; N_ROTORS], core::array::from_fn(|i| m.duty_for_thrust_fraction(f[i] * inv)))
            }
        };
        self.plant.step(&Inputs { omega_cmd, throttle, slide_cmd, wind }, dt)
    }
}
