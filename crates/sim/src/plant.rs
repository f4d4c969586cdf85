//! The hexacopter plant: state, inputs, faults, payload and the RK4 step.

use crate::error::SimError;
use crate::ground::Contact;
use crate::params::PlantModel;
use crate::quat::{dcm_earth_to_body, euler_from_quat};
use crate::rigid_body::{derivatives, MassProps};
use crate::rk4::{rk4_step, OdeState};
use crate::rotor::RotorSolution;
use crate::N_ROTORS;
use nalgebra::{Matrix3, Vector3, Vector4};

/// The plant state (`docs/plant.md`, "Frames and state").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Earth-frame (NED) position `[X, Y, Z]`, m. Altitude is `−Z`.
    pub pos: Vector3<f64>,
    /// Body velocity `[u, v, w]`, m/s.
    pub vel: Vector3<f64>,
    /// Body rates `[p, q, r]`, rad/s.
    pub rates: Vector3<f64>,
    /// Attitude quaternion `[q0, q1, q2, q3]`, scalar first.
    pub quat: Vector4<f64>,
    /// Rotor speeds Ω_i, rad/s.
    pub omega: [f64; N_ROTORS],
    /// Sliding-mass positions `[x_s, y_s]`, m.
    pub slide: [f64; 2],
    /// Charge drawn from the pack since the start, C (0 without a pack).
    pub charge: f64,
    /// Energy drawn at the pack's terminals since the start, J (0 without a pack).
    pub energy: f64,
}

impl OdeState for State {
    #[inline]
    fn axpy(&self, h: f64, d: &Self) -> Self {
        State {
            pos: self.pos + d.pos * h,
            vel: self.vel + d.vel * h,
            rates: self.rates + d.rates * h,
            quat: self.quat + d.quat * h,
            omega: core::array::from_fn(|i| self.omega[i] + h * d.omega[i]),
            slide: [self.slide[0] + h * d.slide[0], self.slide[1] + h * d.slide[1]],
            charge: self.charge + h * d.charge,
            energy: self.energy + h * d.energy,
        }
    }
}

impl State {
    /// Altitude `h = −Z`, m (up positive).
    #[inline]
    pub fn altitude(&self) -> f64 {
        -self.pos.z
    }

    /// Vertical speed `ḣ`, m/s (up positive), from the earth-frame velocity.
    #[inline]
    pub fn climb_rate(&self) -> f64 {
        -(dcm_earth_to_body(&self.quat).transpose() * self.vel).z
    }

    /// Euler angles `(φ, θ, ψ)`, rad.
    pub fn euler(&self) -> Vector3<f64> {
        euler_from_quat(&self.quat)
    }

    fn all_finite(&self) -> Option<&'static str> {
        if !self.pos.iter().all(|x| x.is_finite()) {
            Some("position")
        } else if !self.vel.iter().all(|x| x.is_finite()) {
            Some("velocity")
        } else if !self.rates.iter().all(|x| x.is_finite()) {
            Some("body rates")
        } else if !self.quat.iter().all(|x| x.is_finite()) {
            Some("quaternion")
        } else if !self.omega.iter().all(|x| x.is_finite()) {
            Some("rotor speed")
        } else if !self.slide.iter().all(|x| x.is_finite()) {
            Some("sliding mass")
        } else if !(self.charge.is_finite() && self.energy.is_finite()) {
            Some("battery charge")
        } else {
            None
        }
    }
}

/// Inputs held constant over one plant step (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// Rotor speed commands, rad/s (clipped to the motor range), with
    /// `actuation = "ideal"`.
    pub omega_cmd: [f64; N_ROTORS],
    /// ESC throttles (duty) in [0, 1], with `actuation = "motor"`.
    pub throttle: [f64; N_ROTORS],
    /// Sliding-mass position commands `[x, y]`, m (clipped to the travel).
    pub slide_cmd: [f64; 2],
    /// Wind velocity in earth axes (NED), m/s: an updraft has negative z.
    pub wind: Vector3<f64>,
}

/// A rotor's health.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorFault {
    /// Thrust and torque efficiency η ∈ [0, 1] (0: rotor lost).
    pub efficiency: f64,
    /// When `Some(Ω)`, the rotor is stuck at that speed, rad/s.
    pub stuck: Option<f64>,
}

impl Default for RotorFault {
    fn default() -> Self {
        Self { efficiency: 1.0, stuck: None }
    }
}

/// Whether the vehicle is still flying after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepStatus {
    /// Above the ground.
    Flying,
    /// Touched the flat ground (`h ≤ 0`) without landing gear, or with it
    /// touched down too fast or tipped over; the flight is over.
    Crashed,
}

/// The pack's terminals at the start of the last step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Electrical {
    /// Terminal voltage, V.
    pub voltage: f64,
    /// Pack current, A (negative when the motors regenerate).
    pub current: f64,
}

/// Most touchdowns a plant remembers (a bouncing flight keeps only the first).
pub const MAX_TOUCHDOWNS: usize = 64;

/// The hexacopter plant (no controller inside).
#[derive(Debug, Clone)]
pub struct Hexacopter {
    model: PlantModel,
    state: State,
    t: f64,
    faults: [RotorFault; N_ROTORS],
    payload_mass: f64,
    payload_offset: Vector3<f64>,
    warm: [f64; N_ROTORS],
    warm_mid: Option<[f64; N_ROTORS]>,
    rotors: [RotorSolution; N_ROTORS],
    crashed: bool,
    crash_cause: Option<&'static str>,
    nominal_mass: MassProps,
    electrical: Electrical,
    in_contact: bool,
    touchdowns: Vec<(f64, f64)>,
}

/// Earth z (NED, down positive) of the body point `r` of a vehicle at
/// `pos_z`, from the last column of `C_bn`: `Z + (C_bnᵀ r)_z`. The ground
/// is at 0, so a positive value is a depth below it.
#[inline]
fn earth_z(pos_z: f64, c_bn: &Matrix3<f64>, r: &Vector3<f64>) -> f64 {
    pos_z + c_bn[(0, 2)] * r.x + c_bn[(1, 2)] * r.y + c_bn[(2, 2)] * r.z
}

/// Inertia of a point mass `m` at `r`: `m(|r|² I − r rᵀ)`.
#[inline]
fn point_inertia(m: f64, r: &Vector3<f64>) -> Matrix3<f64> {
    (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * m
}

impl Hexacopter {
    /// A plant in trimmed hover at `altitude` metres, level, heading north.
    pub fn new(model: PlantModel, altitude: f64) -> Self {
        let omega_h = model.hover_omega(model.params().mass);
        let li = model.rotor.static_inflow();
        let nominal_mass = MassProps::new(model.params().mass, model.inertia);
        let mut plant = Self {
            state: State {
                pos: Vector3::new(0.0, 0.0, -altitude),
                vel: Vector3::zeros(),
                rates: Vector3::zeros(),
                quat: Vector4::new(1.0, 0.0, 0.0, 0.0),
                omega: [omega_h; N_ROTORS],
                slide: [0.0; 2],
                charge: 0.0,
                energy: 0.0,
            },
            model,
            t: 0.0,
            faults: [RotorFault::default(); N_ROTORS],
            payload_mass: 0.0,
            payload_offset: Vector3::zeros(),
            warm: [li; N_ROTORS],
            warm_mid: None,
            rotors: [RotorSolution::default(); N_ROTORS],
            crashed: false,
            crash_cause: None,
            nominal_mass,
            electrical: Electrical::default(),
            in_contact: false,
            touchdowns: Vec::new(),
        };
        let omega = plant.trim_hover_omega();
        plant.state.omega = [omega; N_ROTORS];
        // Before the first step the pack shows its open-circuit voltage.
        if let Some(b) = &plant.model.battery {
            plant.electrical = Electrical { voltage: b.ocv(0.0), current: 0.0 };
        }
        plant.record_rotors();
        plant
    }

    /// The rotors' outputs (thrust, torque, shaft power) at the current
    /// state in still air, so that they describe the start before the first
    /// step (a step records them at its start). The inflow guesses of the
    /// first step are left as they were: the flight is the same bit for bit.
    fn record_rotors(&mut self) {
        let inputs = Inputs {
            omega_cmd: self.state.omega,
            throttle: [0.0; N_ROTORS],
            slide_cmd: self.state.slide,
            wind: Vector3::zeros(),
        };
        let (mut rotors, mut elec, mut warm) = (self.rotors, self.electrical, self.warm);
        let state = self.state;
        self.ctx().derivative(&state, &inputs, &mut warm, Some((&mut rotors, &mut elec)));
        self.rotors = rotors;
    }

    /// A plant resting level on its landing gear, rotors still (at `Ω_min`
    /// with ideal actuation), the gear compressed to carry the weight.
    /// `None` without landing gear.
    pub fn on_ground(model: PlantModel) -> Option<Self> {
        let gear = model.contact?;
        let mut plant = Self::new(model, 1.0);
        let sag = plant.total_mass() * plant.model.params().gravity / (4.0 * gear.stiffness);
        plant.state.pos.z = -(gear.feet[0].z - sag);
        let idle = if plant.model.motor.is_some() { 0.0 } else { plant.model.params().omega_min };
        plant.state.omega = [idle; N_ROTORS];
        plant.in_contact = true;
        plant.record_rotors();
        Some(plant)
    }

    /// The code's own trim solve: the rotor speed at which six rotors at rest
    /// in still air carry the current total weight, found by Newton on Ω with
    /// the blade-element rotor (`Ω ← Ω sqrt(T*/T(Ω))`).
    pub fn trim_hover_omega(&self) -> f64 {
        let target = self.total_mass() * self.model.params().gravity / N_ROTORS as f64;
        let mut omega = self.model.hover_omega(self.total_mass());
        let mut li = self.model.rotor.static_inflow();
        for _ in 0..20 {
            let s = self.model.rotor.solve(omega, 0.0, 0.0, li);
            li = s.lambda_i;
            if s.thrust <= 0.0 {
                break;
            }
            let next = omega * (target / s.thrust).sqrt();
            let done = (next - omega).abs() < 1e-12 * omega;
            omega = next;
            if done {
                break;
            }
        }
        omega
    }

    /// The validated model.
    pub fn model(&self) -> &PlantModel {
        &self.model
    }

    /// Current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Replace the state (for tests and scenario set-up).
    pub fn set_state(&mut self, s: State) {
        self.state = s;
    }

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Rotor solutions at the start of the last step (thrust, torque, power...).
    pub fn rotors(&self) -> &[RotorSolution; N_ROTORS] {
        &self.rotors
    }

    /// Total shaft power at the start of the last step, W.
    pub fn shaft_power(&self) -> f64 {
        self.rotors.iter().map(|r| r.power).sum()
    }

    /// Whether the flight is over: the ground touched without landing gear,
    /// or with it too fast or tipped over (see [`crash_cause`](Self::crash_cause)).
    pub fn crashed(&self) -> bool {
        self.crashed
    }

    /// Why the plant crashed, if it did.
    pub fn crash_cause(&self) -> Option<&'static str> {
        self.crash_cause
    }

    /// Whether a foot of the landing gear touches the ground.
    pub fn in_contact(&self) -> bool {
        self.in_contact
    }

    /// Each touchdown so far: (time, descent speed in m/s), at most [`MAX_TOUCHDOWNS`].
    pub fn touchdowns(&self) -> &[(f64, f64)] {
        &self.touchdowns
    }

    /// Pack voltage and current at the start of the last step (the
    /// open-circuit voltage before the first; zeros without a pack).
    pub fn electrical(&self) -> Electrical {
        self.electrical
    }

    /// Whether the pack is empty (`false` without a pack).
    pub fn pack_empty(&self) -> bool {
        self.model.battery.as_ref().is_some_and(|b| b.empty(self.state.charge))
    }

    /// The pack's state of charge (`None` without a pack).
    pub fn soc(&self) -> Option<f64> {
        self.model.battery.as_ref().map(|b| b.soc(self.state.charge))
    }

    /// Mass including the payload, kg.
    pub fn total_mass(&self) -> f64 {
        self.model.params().mass + self.payload_mass
    }

    /// Set rotor `i`'s fault. A stuck rotor is held at its stuck speed.
    pub fn set_fault(&mut self, i: usize, fault: RotorFault) -> Result<(), SimError> {
        if i >= N_ROTORS {
            return Err(SimError::BadInput("rotor index must be in 0..=5"));
        }
        if !(0.0..=1.0).contains(&fault.efficiency) {
            return Err(SimError::BadInput("rotor efficiency must be in [0, 1]"));
        }
        if let Some(w) = fault.stuck {
            if !w.is_finite() || w < 0.0 {
                return Err(SimError::BadInput("stuck rotor speed must be finite and ≥ 0"));
            }
            self.state.omega[i] = w;
        }
        self.faults[i] = fault;
        Ok(())
    }

    /// Rotor faults in force.
    pub fn faults(&self) -> &[RotorFault; N_ROTORS] {
        &self.faults
    }

    /// Attach a payload of `mass` kg at body offset `offset` (m) from the
    /// reference point; replaces any previous payload.
    pub fn set_payload(&mut self, mass: f64, offset: Vector3<f64>) -> Result<(), SimError> {
        if !mass.is_finite() || mass < 0.0 || !offset.iter().all(|x| x.is_finite()) {
            return Err(SimError::BadInput("payload mass must be finite and ≥ 0, offset finite"));
        }
        self.payload_mass = mass;
        self.payload_offset = offset;
        Ok(())
    }

    /// One RK4 step of `dt` seconds with inputs held constant.
    pub fn step(&mut self, inputs: &Inputs, dt: f64) -> Result<StepStatus, SimError> {
        if self.crashed {
            return Ok(StepStatus::Crashed);
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::BadInput("step size must be finite and > 0"));
        }
        if !inputs.omega_cmd.iter().chain(inputs.slide_cmd.iter()).chain(inputs.wind.iter()).all(|x| x.is_finite()) {
            return Err(SimError::BadInput("rotor, sliding-mass and wind inputs must be finite"));
        }
        if !inputs.throttle.iter().all(|x| x.is_finite()) {
            return Err(SimError::BadInput("throttle inputs must be finite"));
        }
        let ctx = self.ctx();
        let mut rotors = self.rotors;
        let mut elec = self.electrical;
        // Each stage's inflow Newton starts from a prediction of its λ_i:
        // the last solution at the same time, or a straight line through
        // the two latest solutions (stage 2 from the previous step's
        // midpoint and stage 1, stage 4 from stages 1 and 3). The guess only
        // sets how many Newton steps a solve takes, not where it stops.
        let mut lam = [[0.0; N_ROTORS]; 4];
        let (last, mid) = (self.warm, self.warm_mid);
        let mut stage = 0;
        let next = rk4_step(
            |_t, x: &State| {
                let line = |a: &[f64; N_ROTORS], b: &[f64; N_ROTORS]| -> [f64; N_ROTORS] {
                    core::array::from_fn(|i| 2.0 * b[i] - a[i])
                };
                let mut guess = match stage {
                    0 => last,
                    1 => mid.map_or(lam[0], |m| line(&m, &lam[0])),
                    2 => lam[1],
                    _ => line(&lam[0], &lam[2]),
                };
                let rec = if stage == 0 { Some((&mut rotors, &mut elec)) } else { None };
                let d = ctx.derivative(x, inputs, &mut guess, rec);
                lam[stage] = guess;
                stage += 1;
                d
            },
            self.t,
            &self.state,
            dt,
        );
        let mut next = next;
        next.quat *= 1.0 / next.quat.norm();
        if self.model.motor.is_some() {
            // A motor does not turn backwards: the speed is held at 0.
            for w in next.omega.iter_mut() {
                *w = w.max(0.0);
            }
        }
        if let Some(what) = next.all_finite() {
            return Err(SimError::NonFinite { t: self.t + dt, what });
        }
        // A touchdown's speed is the one before the gear acts: the step's start.
        let before = core::mem::replace(&mut self.state, next);
        self.warm = lam[3];
        self.warm_mid = Some(lam[2]);
        self.rotors = rotors;
        self.electrical = elec;
        self.t += dt;
        let cause = match self.model.contact {
            None => (self.state.altitude() <= 0.0).then_some("touched the ground"),
            Some(gear) => self.contact_events(&before, &gear),
        };
        if let Some(cause) = cause {
            self.crashed = true;
            self.crash_cause = Some(cause);
            return Ok(StepStatus::Crashed);
        }
        Ok(StepStatus::Flying)
    }

    /// Touchdown bookkeeping with landing gear: a new contact records its
    /// descent speed; too fast a touchdown, the body itself on the ground or
    /// a tilt beyond 60° while in contact ends the flight.
    fn contact_events(&mut self, before: &State, gear: &Contact) -> Option<&'static str> {
        let s = &self.state;
        let c_bn = dcm_earth_to_body(&s.quat);
        let touching = s.pos.z + gear.reach >= 0.0 && gear.feet.iter().any(|f| earth_z(s.pos.z, &c_bn, f) > 0.0);
        let mut cause = None;
        if touching && !self.in_contact {
            let speed = -before.climb_rate();
            if self.touchdowns.len() < MAX_TOUCHDOWNS {
                self.touchdowns.push((self.t, speed));
            }
            if speed > gear.crash_speed {
                cause = Some("touched down faster than ground.crash_speed");
            }
        }
        self.in_contact = touching;
        if s.altitude() <= 0.0 {
            cause = Some("the body touched the ground");
        } else if touching && c_bn[(2, 2)] < 0.5 {
            cause = Some("tipped over on the ground");
        }
        cause
    }

    fn ctx(&self) -> Ctx<'_> {
        Ctx {
            model: &self.model,
            faults: &self.faults,
            payload_mass: self.payload_mass,
            payload_offset: self.payload_offset,
            nominal: &self.nominal_mass,
            ocv: self.model.battery.as_ref().map(|b| (self.state.charge, b.ocv_line(self.state.charge))),
        }
    }

    /// The state derivative at `x` (for analysis and tests): the same
    /// function that RK4 integrates.
    pub fn derivative(&self, x: &State, inputs: &Inputs) -> State {
        let ctx = self.ctx();
        let mut warm = self.warm;
        ctx.derivative(x, inputs, &mut warm, None)
    }
}

struct Ctx<'a> {
    model: &'a PlantModel,
    faults: &'a [RotorFault; N_ROTORS],
    payload_mass: f64,
    payload_offset: Vector3<f64>,
    nominal: &'a MassProps,
    /// The pack's open-circuit voltage line `(q0, (E, dE/dq))` at the step's start.
    ocv: Option<(f64, (f64, f64))>,
}

impl Ctx<'_> {
    #[inline]
    fn derivative(
        &self,
        x: &State,
        inp: &Inputs,
        warm: &mut [f64; N_ROTORS],
        mut record: Option<(&mut [RotorSolution; N_ROTORS], &mut Electrical)>,
    ) -> State {
        let p = self.model.params();
        let c_bn = dcm_earth_to_body(&x.quat);
        let wind_b = &(c_bn * inp.wind);
        let w = x.rates;
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        let mut omega_dot = [0.0; N_ROTORS];
        // Each rotor's air velocity first, then all six inflow solves side by side.
        let mut v_rel = [Vector3::zeros(); N_ROTORS];
        let (mut v_n, mut v_t, mut omega) = ([0.0; N_ROTORS], [0.0; N_ROTORS], [0.0; N_ROTORS]);
        for i in 0..N_ROTORS {
            let r_i = &self.model.hubs[i];
            v_rel[i] = x.vel + w.cross(r_i) - wind_b;
            v_n[i] = -v_rel[i].z;
            v_t[i] = (v_rel[i].x * v_rel[i].x + v_rel[i].y * v_rel[i].y).sqrt();
            omega[i] = match self.faults[i].stuck {
                Some(s) => s,
                None => x.omega[i],
            };
        }
        if self.model.motor.is_some() {
            for w in omega.iter_mut() {
                *w = w.max(0.0);
            }
        }
        let sols = self.model.rotor.solve_all(&omega, &v_n, &v_t, warm);
        // Ground effect at each hub's height above the ground, `−(Z + (C_bnᵀ r_i)_z)`
        // (a factor of exactly 1 without it).
        let ge = match &self.model.ground_effect {
            Some(ge) => ge.ratios(&core::array::from_fn(|i| -earth_z(x.pos.z, &c_bn, &self.model.hubs[i]))),
            None => [1.0; N_ROTORS],
        };
        let inv_tau = 1.0 / p.tau_motor;
        for i in 0..N_ROTORS {
            let r_i = &self.model.hubs[i];
            let fault = &self.faults[i];
            let sol = RotorSolution { thrust: sols[i].thrust * ge[i], c_t: sols[i].c_t * ge[i], ..sols[i] };
            warm[i] = sol.lambda_i;
            if let Some((rec, _)) = record.as_mut() {
                rec[i] = sol;
            }
            let eta = fault.efficiency;
            // The H-force opposes the in-plane air velocity.
            let k = -self.model.rotor.h_force_per_speed(omega[i] * self.model.rotor.params.radius, sol.v_i);
            let f_i = Vector3::new(k * v_rel[i].x, k * v_rel[i].y, -sol.thrust) * eta;
            force += f_i;
            moment += r_i.cross(&f_i);
            moment.z += self.model.spin[i] * sol.torque * eta;
            omega_dot[i] = if fault.stuck.is_some() || self.model.motor.is_some() {
                0.0
            } else {
                (inp.omega_cmd[i].clamp(p.omega_min, p.omega_max) - x.omega[i]) * inv_tau
            };
        }
        // The pack and the motors: bus voltage, currents, rotor accelerations.
        let (mut charge_dot, mut energy_dot) = (0.0, 0.0);
        if self.model.motor.is_some() || self.model.battery.is_some() {
            let e = self.ocv.map(|(q0, (e0, slope))| e0 + slope * (x.charge - q0));
            let (v, i_b) = match &self.model.motor {
                Some(m) => {
                    let d: [f64; N_ROTORS] = core::array::from_fn(|i| inp.throttle[i].clamp(0.0, 1.0));
                    let pack = self.model.battery.as_ref().zip(e).map(|(b, e)| (e, b.r_pack));
                    let bus = m.bus(&d, &omega, pack);
                    for i in 0..N_ROTORS {
                        if self.faults[i].stuck.is_none() {
                            let load = sols[i].torque * self.faults[i].efficiency;
                            let acc = (m.shaft_torque(bus.motor_current[i], omega[i]) - load) * m.inv_inertia;
                            // Held at rest rather than turned backwards.
                            omega_dot[i] = if x.omega[i] <= 0.0 { acc.max(0.0) } else { acc };
                        }
                    }
                    (bus.voltage, bus.pack_current)
                }
                None => match (&self.model.battery, e) {
                    (Some(b), Some(e)) => {
                        let shaft: f64 = (0..N_ROTORS).map(|i| sols[i].power * self.faults[i].efficiency).sum();
                        let i_b = b.current_for_power(e, shaft / b.drive_efficiency);
                        (e - b.r_pack * i_b, i_b)
                    }
                    _ => (0.0, 0.0),
                },
            };
            if self.model.battery.is_some() {
                charge_dot = i_b;
                energy_dot = v * i_b;
            }
            if let Some((_, el)) = record.as_mut() {
                **el = Electrical { voltage: v, current: i_b };
            }
        }
        // Body drag on the air-relative velocity.
        let v_air = x.vel - wind_b;
        for j in 0..3 {
            force[j] -= p.drag[j] * v_air[j].abs() * v_air[j];
        }
        if let Some(gear) = self.model.contact.as_ref().filter(|g| x.pos.z + g.reach >= 0.0) {
            // Each foot: spring-damper normal force, regularised Coulomb friction.
            let c_nb = c_bn.transpose();
            for f in &gear.feet {
                let depth = earth_z(x.pos.z, &c_bn, f);
                if depth <= 0.0 {
                    continue;
                }
                let v_foot = c_nb * (x.vel + w.cross(f));
                let normal = (gear.stiffness * depth + gear.damping * v_foot.z).max(0.0);
                let slip =
                    (v_foot.x * v_foot.x + v_foot.y * v_foot.y + gear.friction_speed * gear.friction_speed).sqrt();
                let k = -gear.friction * normal / slip;
                let f_earth = Vector3::new(k * v_foot.x, k * v_foot.y, -normal);
                let f_body = c_bn * f_earth;
                force += f_body;
                moment += f.cross(&f_body);
            }
        }
        // Sliding-mass servos: rate-limited first order within the travel.
        let mut slide_dot = [0.0; 2];
        let mut slide_acc = [0.0; 2];
        for j in 0..2 {
            let cmd = inp.slide_cmd[j].clamp(-p.slide_travel, p.slide_travel);
            let v = (cmd - x.slide[j]) / p.slide_tau;
            if v.abs() <= p.slide_rate {
                slide_dot[j] = v;
                slide_acc[j] = -v / p.slide_tau;
            } else {
                slide_dot[j] = p.slide_rate.copysign(v);
            }
        }
        let total_mass = p.mass + self.payload_mass;
        let f_sp = force / total_mass;
        let moved = x.slide[0] != 0.0 || x.slide[1] != 0.0;
        let mp = if moved || self.payload_mass > 0.0 {
            let z = p.slide_rail_z;
            let r_x = Vector3::new(x.slide[0], 0.0, z);
            let r_y = Vector3::new(0.0, x.slide[1], z);
            let ms = p.slide_mass;
            // Moment of each point mass: −m r × (f_sp + r̈).
            moment -= r_x.cross(&(f_sp + Vector3::new(slide_acc[0], 0.0, 0.0))) * ms;
            moment -= r_y.cross(&(f_sp + Vector3::new(0.0, slide_acc[1], 0.0))) * ms;
            // The two masses at r_x and r_y less the same masses at r_0 (where
            // the airframe's inertia counts them): m_s [[y², 0, −xz],
            // [0, x², −yz], [−xz, −yz, x² + y²]] in closed form.
            let (sx, sy) = (x.slide[0], x.slide[1]);
            let (xz, yz) = (-ms * sx * z, -ms * sy * z);
            let slides = Matrix3::new(ms * sy * sy, 0.0, xz, 0.0, ms * sx * sx, yz, xz, yz, ms * (sx * sx + sy * sy));
            let mut inertia = self.model.inertia + slides;
            if self.payload_mass > 0.0 {
                moment -= self.payload_offset.cross(&f_sp) * self.payload_mass;
                inertia += point_inertia(self.payload_mass, &self.payload_offset);
            }
            MassProps::new(total_mass, inertia)
        } else {
            *self.nominal
        };
        let rb = derivatives(&x.vel, &w, &x.quat, &c_bn, &mp, &force, &moment, p.gravity);
        State {
            pos: rb.pos,
            vel: rb.vel,
            rates: rb.rates,
            quat: rb.quat,
            omega: omega_dot,
            slide: slide_dot,
            charge: charge_dot,
            energy: energy_dot,
        }
    }
}
