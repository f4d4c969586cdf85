//! # hexafly-lab
//!
//! Everything around the flight: references, metrics, the flight loop with
//! its observers, the paper's experiment, CSV/JSON writers, SVG plots, the
//! HTML page, and GENEFIS on data files (`hexafly learn`).

#![warn(missing_docs)]

pub mod ablation;
pub mod campaign;
pub mod error;
pub mod flight;
pub mod learn;
pub mod metrics;
pub mod output;
pub mod plot;
pub mod reference;
pub mod reproduce;
pub mod scenario;
pub mod settings;
pub mod slurm;
pub mod suite;
pub mod tune;

pub use error::LabError;
