//! # hexafly-sim
//!
//! The medium-fidelity hexacopter plant described, with its equations,
//! parameters and the numbers the tests check, in the repository's
//! `docs/plant.md`: a 6-DOF
//! rigid body with quaternion attitude, six blade-element rotors whose thrust
//! and inflow are solved together by Newton's method, first-order motors, a
//! hexa-X mixer, two servo-driven sliding masses, body drag, wind through the
//! rotors, per-rotor faults, payload steps and a fixed-step RK4 integrator.
//!
//! [`Vehicle`] wraps the plant with the inner attitude loop and the
//! allocator, so that an altitude controller only commands a normalised
//! collective `u ∈ [0, 1]`. The plant knows no altitude controller.
//!
//! `[plant] preset = "realistic"` adds a LiPo pack, DC motors behind ESCs
//! (the collective becomes a throttle through a nominal thrust curve),
//! ground effect and landing gear; the default `paper` preset is the
//! paper's plant.
//!
//! Vortex-ring state (`−2 < V_n/v_h < 0`) is outside momentum theory and is
//! not modelled: results for descent faster than about 1.5 m/s are
//! momentum-theory extrapolations.

#![warn(missing_docs)]

mod attitude;
mod battery;
mod disturbance;
mod error;
mod ground;
mod mixer;
mod motor;
mod params;
mod plant;
pub mod quat;
pub mod rigid_body;
pub mod rk4;
mod rotor;
mod sensors;
mod vehicle;

pub use attitude::{AttitudeController, AttitudeParams};
pub use battery::{Battery, BatteryParams, CUTOFF_CELL_V, MAX_DOD};
pub use disturbance::{Dryden, Gust, Turbulence};
pub use error::{ParamError, SimError};
pub use ground::{GroundEffect, GroundParams};
pub use mixer::Mixer;
pub use motor::{Bus, Motor, MotorParams, FRICTION_RAMP};
pub use params::{Actuation, PlantModel, PlantParams, Preset};
pub use plant::{Hexacopter, Inputs, RotorFault, State, StepStatus, MAX_TOUCHDOWNS};
pub use rotor::{RotorModel, RotorParams, RotorSolution};
pub use sensors::{ChannelModel, Sensors};
pub use vehicle::{Vehicle, VehicleParams};

/// Number of rotors of the hexa-X airframe.
pub const N_ROTORS: usize = 6;
