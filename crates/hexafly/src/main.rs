//! `hexafly`: a thin command line over `hexafly-lab`. `main` parses the
//! arguments (`cli`), `run` hands each mode to its function (`commands`),
//! and every exit goes through one `ExitCode`: 0, 1 when every flight of a
//! scenario crashed, 2 for an error (clap's usage errors exit 2 as well).

mod cli;
mod commands;

use clap::Parser;
use cli::{Cli, Command};
use hexafly_lab::common::LabError;
use std::process::ExitCode;

fn run(cli: Cli) -> Result<ExitCode, LabError> {
    match cli.command {
        Command::Reproduce { out } => commands::reproduce(&out),
        Command::Run { scenarios, out, hil } => commands::run(&scenarios, out.as_deref(), &hil),
        Command::Embedded { firmware, steps, out, qemu } => commands::embedded(&firmware, steps, &out, &qemu),
        Command::Campaign(cmd) => commands::campaign(cmd),
        Command::Tune { which } => commands::tune(which),
        Command::Learn { train, test, target, json, out } => {
            commands::learn(&train, test.as_deref(), target.as_deref(), json, &out)
        }
        Command::LearnSuite { json, data, ablation, spread } => {
            commands::learn_suite(json, data.as_deref(), ablation, spread)
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
