//! # hexafly-lab
//!
//! Everything around the flight, in layers that import only downwards
//! (`docs/architecture.md` draws them; `tests/layers.rs` checks them):
//!
//! | layer | module | what |
//! |---|---|---|
//! | 0 | [`common`] | errors, controller kinds and the controller factory, references, flight status |
//! | 1 | [`flight`] | the flight loop, its metrics row, mission metrics |
//! | 2 | [`output`] | output staging, flight CSVs, figures, `table.json`, the page |
//! | 3 | [`experiment`] | scenario files (`run`), the paper's table (`reproduce`), the ablation, `tune` |
//! | 4 | [`campaign`] | Monte Carlo campaigns, shards, Slurm jobs |
//! | beside | [`learn`] | GENEFIS on data files and its regression suite (uses only 0 and 2) |
//!
//! Every metric is defined in the repository's `docs/metrics.md`.
//!
//! Fly a controller on a reference of your own and read its metrics (the
//! same as `examples/fly_reference.rs`):
//!
//! ```
//! use hexafly_lab::common::{controller, ControllerKind, FlightStatus, Reference};
//! use hexafly_lab::flight::{fly, nominal_hover, row, FlightConfig, Nominal};
//!
//! let reference = Reference::Sine { amplitude: 1.0, freq: 0.2 };
//! let config = FlightConfig { duration: 5.0, ..FlightConfig::default() };
//! let mut c = controller(ControllerKind::GController, nominal_hover().unwrap()).unwrap();
//! let f = fly(&Default::default(), &config, &reference, c.as_mut(), &mut Nominal, &mut []).unwrap();
//! let m = row("sine", ControllerKind::GController.as_str(), &reference, &f, &config);
//! assert_eq!(m.status, FlightStatus::Ok);
//! assert!(m.rmse_m < 0.2, "RMSE {}", m.rmse_m);
//! ```

#![warn(missing_docs)]

pub mod campaign;
pub mod common;
pub mod experiment;
pub mod flight;
pub mod learn;
pub mod output;
