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
        Command::Learn { train, test, target, json, out, refit_every, refit_window } => {
            let refit = refit_every.map(|n| (n as usize, refit_window as usize));
            commands::learn(&train, test.as_deref(), target.as_deref(), refit, json, &out)
        }
        Command::LearnSuite { json, data, ablation, spread } => {
            commands::learn_suite(json, data.as_deref(), ablation, spread)
        }
    }
}

/// On SIGINT, SIGTERM or SIGHUP: delete this run's staging folders (its
/// `--out` stays as it was; a commit under way finishes first), say so, and
/// exit with 128 + the signal's number, as a shell reports a killed command.
fn clean_up_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else { return };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            for (tmp, out) in hexafly_lab::output::abandon_staging() {
                eprintln!(
                    "interrupted: deleted the unfinished output {}; {} is as it was before this run",
                    tmp.display(),
                    out.display()
                );
            }
            std::process::exit(128 + sig);
        }
    });
}

fn main() -> ExitCode {
    clean_up_on_signals();
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", hexafly_lab::common::bounded_message(&e.to_string()));
            ExitCode::from(2)
        }
    }
}
