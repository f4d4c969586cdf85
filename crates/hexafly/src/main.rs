//! `hexafly`: a thin command line over `hexafly-lab` (parse, call, print).

use clap::{Parser, Subcommand};
use hexafly_lab::LabError;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "hexafly", version, about = "Evolving neuro-fuzzy hexacopter altitude control: reproduce, fly, learn")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly the paper's four references with every controller; print the table, write files.
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "out/reproduce")]
        out: PathBuf,
    },
    /// Rerun the gain search behind `pid-paper` or `pid-tuned` and print the gains.
    Tune {
        /// `pid-paper` (match the paper's PID response) or `pid-tuned` (minimum ITAE).
        #[arg(value_parser = ["pid-paper", "pid-tuned"])]
        which: String,
    },
    /// GENEFIS as an online regressor on CSV data (header row; last column is the target).
    Learn {
        /// Training file (one pass, test-then-train).
        #[arg(long)]
        train: PathBuf,
        /// Test file, predicted with the model frozen (or prequentially).
        #[arg(long)]
        test: Option<PathBuf>,
        /// Target column name (default: the last column).
        #[arg(long)]
        target: Option<String>,
        /// On the test file, predict then learn each sample.
        #[arg(long)]
        prequential: bool,
        /// Print the report as one JSON object.
        #[arg(long)]
        json: bool,
        /// Folder for predictions.csv.
        #[arg(long, default_value = "out/learn")]
        out: PathBuf,
    },
}

fn run(cli: Cli) -> Result<(), LabError> {
    match cli.command {
        Command::Reproduce { out } => {
            let start = std::time::Instant::now();
            let table = hexafly_lab::reproduce::reproduce(&out)?;
            print!("{}", hexafly_lab::reproduce::format_table(&table));
            for other in ["pid-paper", "pid-tuned", "px4"] {
                let (won, cells, missed) = hexafly_lab::reproduce::score(&table, other);
                println!("g-controller vs {other:<9}: better in {won}/{cells} cells (RMSE, rise, settling)");
                if !missed.is_empty() && other == "pid-paper" {
                    println!("  not better: {}", missed.join("; "));
                }
            }
            println!("wrote {} in {:.2} s", out.display(), start.elapsed().as_secs_f64());
            Ok(())
        }
        Command::Tune { which } => {
            let target = if which == "pid-paper" {
                hexafly_lab::tune::Target::PaperPid
            } else {
                hexafly_lab::tune::Target::MinItae
            };
            let (g, cost) = hexafly_lab::tune::search(target);
            println!("{which}: kp = {}, ki = {}, kd = {} (cost {cost:.4})", g.kp, g.ki, g.kd);
            println!(
                "paste into PidGains::{} in crates/control/src/pid.rs",
                if which == "pid-paper" { "PAPER" } else { "TUNED" }
            );
            Ok(())
        }
        Command::Learn { train, test, target, prequential, json, out } => {
            let report = hexafly_lab::learn::run(&train, test.as_deref(), target.as_deref(), prequential)?;
            let path = hexafly_lab::learn::write_predictions(&out, &report)?;
            if json {
                println!("{}", serde_json::to_string(&report).expect("report serialises"));
            } else {
                println!("evaluated on   {}", report.evaluated_on);
                println!("samples        {} train, {} test", report.samples_train, report.samples_test);
                println!("RMSE           {:.6}", report.rmse);
                println!("NDEI           {:.6}", report.ndei);
                println!("rules          {} final, {} peak", report.rules_final, report.rules_peak);
                println!("samples/s      {:.0}", report.samples_per_s);
                println!("predictions    {}", path.display());
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
