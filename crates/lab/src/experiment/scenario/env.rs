//! A scenario's wind, events and sensors during one flight, and the
//! navigation filter (when it has one) between the sensors and every
//! controller.

use super::checked::Scenario;
use crate::flight::Environment;
use hexafly_control::{InertialNav, Measurement};
use hexafly_sim::{Dryden, Gust, RotorFault, Sensors, Vehicle};
use nalgebra::Vector3;

impl Scenario {
    /// A fresh environment (the same random streams for every controller).
    pub fn environment(&self) -> ScenarioEnv {
        ScenarioEnv {
            dryden: Dryden::new(self.turbulence, self.wind_seed),
            mean: Vector3::from(self.wind_mean),
            gusts: self
                .gusts
                .iter()
                .map(|g| Gust { t0: g.t0, length: g.length, amplitude: g.amplitude, direction: g.axis.direction() })
                .collect(),
            payload: self.payload.iter().map(|p| (p.time, p.mass, Vector3::from(p.offset))).collect(),
            next_payload: 0,
            faults: self.faults.iter().map(|f| (f.time, f.rotor, f.fault)).collect(),
            next_fault: 0,
            sensors: Sensors::new(self.sensors.altitude, self.sensors.climb_rate, self.sensors.seed)
                .with_accelerometer(self.sensors.accelerometer),
            // The time constant was checked with the file.
            nav: self.sensors.estimator.and_then(|e| InertialNav::new(e.time_constant).ok()),
            control_dt: self.config.control_dt,
            plant_dt: self.config.plant_dt,
            wind: Vector3::zeros(),
        }
    }
}

/// Wind, events and sensors of a scenario during one flight.
#[derive(Debug, Clone)]
pub struct ScenarioEnv {
    dryden: Dryden,
    mean: Vector3<f64>,
    gusts: Vec<Gust>,
    payload: Vec<(f64, f64, Vector3<f64>)>,
    next_payload: usize,
    faults: Vec<(f64, usize, RotorFault)>,
    next_fault: usize,
    sensors: Sensors,
    nav: Option<InertialNav>,
    control_dt: f64,
    plant_dt: f64,
    wind: Vector3<f64>,
}

impl Environment for ScenarioEnv {
    fn before_step(&mut self, t: f64, vehicle: &mut Vehicle) -> Vector3<f64> {
        while self.next_payload < self.payload.len() && t >= self.payload[self.next_payload].0 {
            let (_, m, off) = self.payload[self.next_payload];
            let _ = vehicle.plant_mut().set_payload(m, off);
            self.next_payload += 1;
        }
        while self.next_fault < self.faults.len() && t >= self.faults[self.next_fault].0 {
            let (_, i, fault) = self.faults[self.next_fault];
            let _ = vehicle.plant_mut().set_fault(i, fault);
            self.next_fault += 1;
        }
        let s = vehicle.plant().state();
        let v_earth = hexafly_sim::quat::dcm_earth_to_body(&s.quat).transpose() * s.vel;
        // The forming filters use the airspeed relative to the mean wind
        // (the turbulence itself must not set its own time scale).
        let airspeed = (v_earth - self.mean).norm();
        let gust: Vector3<f64> = self.gusts.iter().map(|g| g.velocity(t)).sum();
        self.wind = self.mean + self.dryden.step(self.plant_dt, s.altitude(), airspeed) + gust;
        self.wind
    }

    fn measure(&mut self, _t: f64, h: f64, h_dot: f64, acc: f64) -> Measurement {
        let (h, h_dot) = self.sensors.read(h, h_dot);
        let acc_z = self.sensors.read_accelerometer(acc);
        let m = Measurement { acc_z, ..Measurement::new(h, h_dot) };
        match &mut self.nav {
            Some(nav) => nav.filter(&m, self.control_dt),
            None => m,
        }
    }
}
