//! Monte Carlo campaigns over randomised scenarios, their shards and merge,
//! and Slurm array jobs that fly the shards on a cluster.

mod monte_carlo;
pub mod slurm;

pub use monte_carlo::*;
