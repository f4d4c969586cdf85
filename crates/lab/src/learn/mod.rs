//! GENEFIS on data streams, apart from the flight lab: an online regressor
//! on CSV files (`hexafly learn`) and the learner's regression suite
//! (`hexafly learn-suite`). It uses only the bottom layer and the output
//! staging.

mod data;
pub mod suite;

pub use data::*;
