//! # hexafly-lab
//!
//! Everything around the flight: references, metrics, the flight loop with
//! its observers, the paper's experiment, CSV/JSON writers, SVG plots, the
//! HTML page, and GENEFIS on data files (`hexafly learn`). Every metric is
//! defined in the repository's `docs/metrics.md`.

//!
//! Fly a controller on a reference of your own and read its metrics (the
//! same as `examples/fly_reference.rs`):
//!
//! ```
//! use hexafly_lab::flight::{fly, FlightConfig, Nominal};
//! use hexafly_lab::reference::Reference;
//! use hexafly_lab::reproduce::{controller, nominal_hover, row};
//!
//! let reference = Reference::Sine { amplitude: 1.0, freq: 0.2 };
//! let config = FlightConfig { duration: 5.0, ..FlightConfig::default() };
//! let mut c = controller("g-controller", nominal_hover().unwrap()).unwrap();
//! let f = fly(&Default::default(), &config, &reference, c.as_mut(), &mut Nominal, &mut []).unwrap();
//! let m = row("sine", "g-controller", &reference, &f, &config);
//! assert_eq!(m.status, hexafly_lab::flight::FlightStatus::Ok);
//! assert!(m.rmse_m < 0.2, "RMSE {}", m.rmse_m);
//! ```

#![warn(missing_docs)]

pub mod ablation;
pub mod campaign;
pub mod error;
pub mod flight;
pub mod kind;
pub mod learn;
pub mod metrics;
pub mod mission;
pub mod output;
pub mod plot;
pub mod reference;
pub mod report;
pub mod reproduce;
pub mod scenario;
pub mod settings;
pub mod slurm;
pub mod suite;
pub mod tune;

pub use error::LabError;
