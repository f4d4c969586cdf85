//! One flight, a control period at a time: the loop that `fly`, the
//! Gymnasium task and its vector form all run. The reference gives `h_d(t)`,
//! the environment the wind, the events and the measurement; the vehicle
//! (attitude loop, mixer, plant) steps at the plant rate under a collective
//! held for one control period; a [`Reward`] scores each period.

use crate::common::Reference;
use hexafly_control::Measurement;
use hexafly_sim::{SimError, StepStatus, Vehicle, VehicleParams};
use nalgebra::Vector3;

/// Rates, duration and start of a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightConfig {
    /// Flight duration, s.
    pub duration: f64,
    /// Plant RK4 step, s (default 1 ms).
    pub plant_dt: f64,
    /// Controller sample time, s (default 10 ms).
    pub control_dt: f64,
    /// Start altitude above the ground, m (default 10).
    pub start_altitude: f64,
}

/// Most controller samples one flight may take (the scenario files cap
/// what they record far lower; this bounds what the API accepts).
pub const MAX_FLIGHT_SAMPLES: f64 = 1e9;

impl FlightConfig {
    /// Check the rates and the duration: every value finite and positive,
    /// a control period of at least one plant step, at most
    /// [`MAX_FLIGHT_SAMPLES`] control samples.
    pub fn check(&self) -> Result<(), SimError> {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !(ok(self.duration) && ok(self.plant_dt) && ok(self.control_dt)) {
            return Err(SimError::BadInput("flight duration, plant_dt and control_dt must be finite and > 0"));
        }
        if self.control_dt < self.plant_dt {
            return Err(SimError::BadInput("control_dt must be at least plant_dt"));
        }
        if self.duration / self.control_dt > MAX_FLIGHT_SAMPLES {
            return Err(SimError::BadInput("duration / control_dt must be at most 1e9 control samples"));
        }
        if !(self.start_altitude.is_finite() && self.start_altitude >= 0.0) {
            return Err(SimError::BadInput("start_altitude must be finite and ≥ 0"));
        }
        Ok(())
    }
}

impl Default for FlightConfig {
    fn default() -> Self {
        Self { duration: 20.0, plant_dt: 1e-3, control_dt: 1e-2, start_altitude: 10.0 }
    }
}

/// Hooks that act on the vehicle and the measurement during a flight
/// (disturbances, faults, sensors). The nominal flight uses [`Nominal`].
pub trait Environment {
    /// Wind in earth axes at time `t` (m/s), and any change to the vehicle
    /// (faults, payload) due at `t`.
    fn before_step(&mut self, t: f64, vehicle: &mut Vehicle) -> Vector3<f64>;
    /// The measurement the controller sees of true altitude `h`, speed
    /// `h_dot` and vertical acceleration `acc` (m/s², the mean over the
    /// control period before the sample, as an IMU's velocity increments
    /// give it; NaN at the first sample).
    fn measure(&mut self, t: f64, h: f64, h_dot: f64, acc: f64) -> Measurement;
}

/// No wind, ideal altitude and climb-rate sensors, no accelerometer.
#[derive(Debug, Clone, Copy, Default)]
pub struct Nominal;

impl Environment for Nominal {
    fn before_step(&mut self, _t: f64, _v: &mut Vehicle) -> Vector3<f64> {
        Vector3::zeros()
    }
    fn measure(&mut self, _t: f64, h: f64, h_dot: f64, _acc: f64) -> Measurement {
        Measurement::new(h, h_dot)
    }
}

impl<E: Environment + ?Sized> Environment for &mut E {
    fn before_step(&mut self, t: f64, vehicle: &mut Vehicle) -> Vector3<f64> {
        (**self).before_step(t, vehicle)
    }
    fn measure(&mut self, t: f64, h: f64, h_dot: f64, acc: f64) -> Measurement {
        (**self).measure(t, h, h_dot, acc)
    }
}

/// What the vehicle sees at the start of a control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensed {
    /// Time, s.
    pub t: f64,
    /// True altitude relative to the start, m.
    pub h: f64,
    /// True vertical speed, m/s.
    pub h_dot: f64,
    /// What the sensors report of them (NaN where a sample is missing).
    pub measurement: Measurement,
    /// The reference `h_d(t)`, m.
    pub h_ref: f64,
    /// Its rate `ḣ_d(t)`, m/s.
    pub h_ref_rate: f64,
}

/// How a control period ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Still flying.
    Flying,
    /// The plant ended the flight (ground, tipped over).
    Crashed,
    /// The state became non-finite (the plant's message).
    Diverged(String),
}

/// One control period as the reward sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition<'a> {
    /// Time at the end of the period, s.
    pub t: f64,
    /// True tracking error `h_d − h` at the end of the period, m.
    pub error: f64,
    /// The collective held over the period.
    pub u: f64,
    /// Its change from the period before.
    pub du: f64,
    /// How the period ended.
    pub outcome: &'a Outcome,
}

/// A score for each control period (reinforcement learning); `()` scores
/// nothing.
pub trait Reward {
    /// The reward of one period.
    fn reward(&mut self, step: &Transition<'_>) -> f64;
}

impl Reward for () {
    fn reward(&mut self, _: &Transition<'_>) -> f64 {
        0.0
    }
}

/// How [`TrackingReward`] scores a period of length `dt` with cost
/// `c = e² + w (Δu)²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RewardForm {
    /// `−c` per period, and [`TrackingReward::crash_penalty`] on the
    /// period that ends the flight early.
    PerSample,
    /// `−dt · min(c, cap)` per period: the return is minus the time
    /// integral of the capped cost (m²·s), within `[−cap · duration, 0]`
    /// whatever the control rate. The period that ends the flight early
    /// scores `−cap` from its start to the flight's duration, as if the
    /// cost stayed at its cap: ending a flight is never better than flying
    /// on.
    Integral {
        /// Cap on the cost of one period, m² (an error of √cap metres).
        cap: f64,
        /// The flight's duration, s.
        duration: f64,
    },
}

/// `−(e² + w (Δu)²)` per period in the form [`RewardForm`] gives it, and a
/// penalty on the period that ends in a crash, a divergence or a
/// non-finite error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingReward {
    /// Weight `w` of the squared change of collective.
    pub effort_weight: f64,
    /// Reward of the period that ends the flight early
    /// ([`RewardForm::PerSample`]).
    pub crash_penalty: f64,
    /// The form.
    pub form: RewardForm,
    /// The control period, s.
    pub dt: f64,
}

impl Default for TrackingReward {
    fn default() -> Self {
        Self { effort_weight: 0.1, crash_penalty: -100.0, form: RewardForm::PerSample, dt: 0.01 }
    }
}

impl TrackingReward {
    /// The integral form for a flight of `duration` s at control period
    /// `dt`, the cost capped at `cap` m².
    pub fn integral(cap: f64, duration: f64, dt: f64) -> Self {
        Self { form: RewardForm::Integral { cap, duration }, dt, ..Self::default() }
    }

    /// The reward of a period that ends at `t` with the flight ended early.
    pub fn ended_early(&self, t: f64) -> f64 {
        match self.form {
            RewardForm::PerSample => self.crash_penalty,
            RewardForm::Integral { cap, duration } => -cap * ((duration - t).max(0.0) + self.dt),
        }
    }
}

impl Reward for TrackingReward {
    fn reward(&mut self, s: &Transition<'_>) -> f64 {
        if *s.outcome != Outcome::Flying || !s.error.is_finite() {
            return self.ended_early(s.t);
        }
        let c = s.error * s.error + self.effort_weight * s.du * s.du;
        match self.form {
            RewardForm::PerSample => -c,
            RewardForm::Integral { cap, .. } => -self.dt * c.min(cap),
        }
    }
}

/// The result of [`Stepper::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The reward of the period.
    pub reward: f64,
    /// How it ended.
    pub outcome: Outcome,
    /// Whether the flight reached its duration.
    pub truncated: bool,
}

impl Step {
    /// Whether the flight ended early (crash or divergence).
    pub fn terminated(&self) -> bool {
        self.outcome != Outcome::Flying
    }
}

/// A flight stepped one control period at a time.
#[derive(Debug, Clone)]
pub struct Stepper<E: Environment, R: Reward = ()> {
    vehicle: Vehicle,
    env: E,
    start: Vehicle,
    reference: Reference,
    config: FlightConfig,
    reward: R,
    h0: f64,
    per: usize,
    n: usize,
    k: usize,
    u: f64,
    sensed: Option<Sensed>,
    prev_climb: Option<f64>,
    end: Outcome,
}

impl<E: Environment, R: Reward> Stepper<E, R> {
    /// A flight of the vehicle `vehicle` on `reference` in `env`, scored by
    /// `reward`; `config` is checked. Altitudes are relative to the start:
    /// the start altitude, or the reference point's height when resting on
    /// the landing gear.
    pub fn new(
        vehicle: &VehicleParams,
        config: &FlightConfig,
        reference: Reference,
        env: E,
        reward: R,
    ) -> Result<Self, SimError> {
        config.check()?;
        let vehicle = Vehicle::new(vehicle.clone(), config.start_altitude)
            .map_err(|_| SimError::BadInput("invalid vehicle parameters"))?;
        let h0 = vehicle.plant().state().altitude();
        let u = vehicle.nominal_hover_collective();
        Ok(Self {
            start: vehicle.clone(),
            vehicle,
            env,
            reference,
            config: *config,
            reward,
            h0,
            per: (config.control_dt / config.plant_dt).round().max(1.0) as usize,
            n: (config.duration / config.control_dt).round() as usize,
            k: 0,
            u,
            sensed: None,
            prev_climb: None,
            end: Outcome::Flying,
        })
    }

    /// Back to the start in environment `env` (a fresh one, or the same
    /// kind with other seeds): the vehicle as it was made, the first sample.
    pub fn reset(&mut self, env: E) {
        self.vehicle = self.start.clone();
        self.env = env;
        self.u = self.vehicle.nominal_hover_collective();
        self.k = 0;
        self.sensed = None;
        self.prev_climb = None;
        self.end = Outcome::Flying;
    }

    /// Time of the current control sample, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.config.control_dt
    }

    /// Control samples in the whole flight.
    pub fn horizon(&self) -> usize {
        self.n
    }

    /// Samples taken so far.
    pub fn samples(&self) -> usize {
        self.k
    }

    /// Whether the flight is over (its duration reached, or ended early).
    pub fn done(&self) -> bool {
        self.end != Outcome::Flying || self.k >= self.n
    }

    /// The vehicle as it is now.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The reference.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// The flight's rates and duration.
    pub fn config(&self) -> &FlightConfig {
        &self.config
    }

    /// The collective held over the last period (before the first: the
    /// designed vehicle's hover collective).
    pub fn last_command(&self) -> f64 {
        self.u
    }

    /// What the vehicle and its sensors see at the current sample. The
    /// sensors are read once per sample; asking again returns the same.
    pub fn sense(&mut self) -> Sensed {
        if let Some(s) = self.sensed {
            return s;
        }
        let t = self.time();
        let st = self.vehicle.plant().state();
        let (h, h_dot) = (st.altitude() - self.h0, st.climb_rate());
        let acc = self.prev_climb.map_or(f64::NAN, |prev| (h_dot - prev) / self.config.control_dt);
        self.prev_climb = Some(h_dot);
        let mut measurement = self.env.measure(t, h, h_dot, acc);
        // A pack's terminal voltage, as a power module reports it.
        if self.vehicle.plant().model().battery.is_some() {
            measurement.voltage = self.vehicle.plant().electrical().voltage;
        }
        let s = Sensed { t, h, h_dot, measurement, h_ref: self.reference.value(t), h_ref_rate: self.reference.rate(t) };
        self.sensed = Some(s);
        s
    }

    /// Hold collective `u` (a non-finite `u` holds the last one; it is
    /// clamped to [0, 1] by the vehicle) for one control period. After the
    /// flight is over nothing moves: reward 0 and how the flight ended.
    pub fn step(&mut self, u: f64) -> Result<Step, SimError> {
        if self.done() {
            let truncated = self.end == Outcome::Flying;
            return Ok(Step { reward: 0.0, outcome: self.end.clone(), truncated });
        }
        self.sense();
        let u = if u.is_finite() { u } else { self.u };
        let du = u - self.u;
        self.u = u;
        let t = self.time();
        let mut outcome = Outcome::Flying;
        for j in 0..self.per {
            let tp = t + j as f64 * self.config.plant_dt;
            let wind = self.env.before_step(tp, &mut self.vehicle);
            match self.vehicle.step(u, wind, self.config.plant_dt) {
                Ok(StepStatus::Flying) => {}
                Ok(StepStatus::Crashed) => {
                    outcome = Outcome::Crashed;
                    break;
                }
                Err(e @ SimError::NonFinite { .. }) => {
                    outcome = Outcome::Diverged(e.to_string());
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        self.k += 1;
        self.sensed = None;
        let t1 = self.time();
        let error = self.reference.value(t1) - (self.vehicle.plant().state().altitude() - self.h0);
        let reward = self.reward.reward(&Transition { t: t1, error, u, du, outcome: &outcome });
        self.end = outcome.clone();
        Ok(Step { reward, truncated: outcome == Outcome::Flying && self.k >= self.n, outcome })
    }
}
