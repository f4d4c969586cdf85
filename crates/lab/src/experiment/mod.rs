//! The experiments, the top of the flight lab: scenario files (`hexafly
//! run`), the paper's table (`hexafly reproduce`), the G-controller's
//! ablation, the learning benchmark (adaptation) and the parameter searches (`hexafly tune`).

pub mod ablation;
pub mod adaptation;
pub mod embedded;
pub mod reproduce;
pub mod scenario;
pub mod tune;
