//! `hexafly`: a thin command line over `hexafly-lab` (parse, call, print).

use clap::{Parser, Subcommand};
use hexafly_lab::common::LabError;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "hexafly", version = hexafly_lab::output::VERSION, about = "Evolving neuro-fuzzy hexacopter altitude control: reproduce, fly, learn")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly the paper's four references with every controller, the G-controller's ablation and
    /// the learning demonstration; print the tables and write into the output folder: table.json
    /// (every metric, the ablation and the learning curves), table.md, index.html, one CSV per
    /// flight (`REFERENCE-CONTROLLER.csv`) and per reference the altitude, error, collective,
    /// control-split and rule-count SVGs.
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "out/reproduce")]
        out: PathBuf,
    },
    /// Fly scenario files with their controllers; print the metrics tables, write files.
    /// Every file is checked before any of them flies.
    Run {
        /// The scenario files (TOML).
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Output folder [default: out/FILE-STEM]; with several files, the folder that
        /// holds FILE-STEM of each [default: out].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Monte Carlo over randomised scenarios, in parallel; `campaign merge DIR...` joins shards;
    /// `campaign FILE --slurm N` writes (and with --submit submits) a Slurm array job;
    /// `campaign resume DIR` resubmits the shards of such a job that are missing.
    Campaign {
        /// The campaign file (TOML), `merge` followed by shard folders, or `resume` and the
        /// --out folder of a --slurm job.
        #[arg(num_args = 0..)]
        args: Vec<PathBuf>,
        /// Runs [default: the campaign file's `runs`; 100 with --scenario].
        #[arg(long)]
        runs: Option<usize>,
        /// Campaign seed [default: the campaign file's `seed`; 0 with --scenario].
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Fly only shard K of N (runs with index mod N = K), as `K/N`.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
        /// Fly this scenario file in every run (fresh turbulence and sensor
        /// seeds) instead of reading a campaign file.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Output folder (with --slurm: the job's folder, holding slurm/, shards/ and merged/).
        #[arg(long, default_value = "out/campaign")]
        out: PathBuf,
        /// Write a Slurm job of N array tasks (one shard each, into OUT/shards/K) and a merge job
        /// (into OUT/merged) that runs after them, instead of flying here.
        #[arg(long)]
        slurm: Option<usize>,
        /// Slurm partition of the jobs.
        #[arg(long, requires = "slurm")]
        partition: Option<String>,
        /// Slurm time limit of each job (e.g. 01:00:00).
        #[arg(long, requires = "slurm")]
        time: Option<String>,
        /// Submit the --slurm jobs with sbatch and print their ids.
        #[arg(long, requires = "slurm")]
        submit: bool,
        /// Refuse to fly unless the campaign file has this SHA-256 (the --slurm tasks use it).
        #[arg(long)]
        expect_sha256: Option<String>,
    },
    /// Rerun the search behind `pid-paper`, `pid-tuned`, the G-controller's defaults or its
    /// rule-base-off ablation and print the result.
    Tune {
        /// `pid-paper` (match the paper's PID response), `pid-tuned`, `g-controller` or
        /// `g-controller-no-rules` (minimum ITAE on the constant and step references and two
        /// model-free flights).
        #[arg(value_parser = ["pid-paper", "pid-tuned", "g-controller", "g-controller-no-rules"])]
        which: String,
    },
    /// GENEFIS as an online regressor on CSV data (header row; last column is the target).
    Learn {
        /// Training file (one pass, test-then-train).
        #[arg(long)]
        train: PathBuf,
        /// Test file, predicted with the model frozen and, on a copy, prequentially.
        #[arg(long)]
        test: Option<PathBuf>,
        /// Target column name (default: the last column).
        #[arg(long)]
        target: Option<String>,
        /// Print the report as one JSON object.
        #[arg(long)]
        json: bool,
        /// Folder for predictions.csv.
        #[arg(long, default_value = "out/learn")]
        out: PathBuf,
    },
    /// The learner benchmark suite: GENEFIS (default parameters) beside linear least squares.
    LearnSuite {
        /// Print the report as one JSON object.
        #[arg(long)]
        json: bool,
        /// Also write the suite's data as CSV files into this folder.
        #[arg(long)]
        data: Option<PathBuf>,
        /// Also run the ablation: the paper-literal learner and each mechanism switched back or off.
        #[arg(long)]
        ablation: bool,
        /// Also run the suite under seven small perturbations of the defaults and print the spread.
        #[arg(long)]
        spread: bool,
    },
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s.split_once('/').ok_or_else(|| format!("`{s}`: a shard is K/N, e.g. 0/4"))?;
    let (k, n): (usize, usize) = (
        k.parse().map_err(|_| format!("`{k}` is not a shard index"))?,
        n.parse().map_err(|_| format!("`{n}` is not a shard count"))?,
    );
    if n == 0 || k >= n {
        return Err(format!("shard {k}/{n}: K should be in [0, N), N ≥ 1"));
    }
    Ok((k, n))
}

/// Every command; its exit status is the `Ok` value (0, or 1 when a
/// scenario's every flight crashed), an error exits 2.
fn run(cli: Cli) -> Result<ExitCode, LabError> {
    match cli.command {
        Command::Reproduce { out } => {
            let start = std::time::Instant::now();
            let table = hexafly_lab::experiment::reproduce::reproduce(&out)?;
            print!("{}", hexafly_lab::output::format_table(&table));
            use hexafly_lab::common::ControllerKind as K;
            for other in K::PAPER_TABLE.into_iter().filter(|&k| k != K::GController) {
                let (won, cells, missed) = hexafly_lab::output::score(&table, other.as_str());
                println!(
                    "{} vs {:<9}: better in {won}/{cells} cells (RMSE, rise, settling)",
                    K::GController,
                    other.as_str()
                );
                if !missed.is_empty() && other == K::PidPaper {
                    println!("  not better: {}", missed.join("; "));
                }
            }
            if let Some(a) = &table.ablation {
                println!("\nablation (RMSE, m; `rule-base-off` re-searched by `hexafly tune g-controller-no-rules`):");
                print!("{}", hexafly_lab::output::format_ablation(a));
                println!(
                    "g-controller vs rule-base-off, mean RMSE over {}: {:.1} % better",
                    hexafly_lab::output::CRITERION.join(", "),
                    100.0 * a.gain_over_rule_base_off
                );
                println!(
                    "oracle-trim vs rule-base-off (the true hover collective told at every instant): {:.1} % better",
                    100.0 * a.oracle_trim_gain
                );
                println!(
                    "rule-base share over the second halves of those flights together: {:.2} (per flight in the table)",
                    a.pooled_share
                );
            }
            if let Some(l) = &table.learning {
                println!("\nlearning (windows: the triangle's periods; 5 s windows from the payload step at 10 s):");
                print!("{}", hexafly_lab::output::format_learning(l));
            }
            println!("wrote {} in {:.2} s", out.display(), start.elapsed().as_secs_f64());
            Ok(ExitCode::SUCCESS)
        }
        Command::Run { scenarios, out } => {
            let stem =
                |p: &PathBuf| p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
            // Every file is checked before any flies; several files need distinct stems.
            for (i, p) in scenarios.iter().enumerate() {
                hexafly_lab::experiment::scenario::Scenario::load(p)?;
                if let Some(q) = scenarios[..i].iter().find(|q| stem(q) == stem(p)) {
                    return Err(LabError::Invalid(format!(
                        "{} and {} would write the same folder {}: rename one",
                        q.display(),
                        p.display(),
                        stem(p)
                    )));
                }
            }
            let mut code = ExitCode::SUCCESS;
            for scenario in &scenarios {
                let out = match (&out, scenarios.len()) {
                    (Some(o), 1) => o.clone(),
                    (Some(o), _) => o.join(stem(scenario)),
                    (None, _) => PathBuf::from("out").join(stem(scenario)),
                };
                let table = hexafly_lab::experiment::scenario::run(scenario, &out)?;
                print!("{}", hexafly_lab::output::format_table(&table));
                println!("wrote {}", out.display());
                if table.rows.iter().all(|r| r.status != hexafly_lab::common::FlightStatus::Ok) {
                    eprintln!("{}: every controller crashed or diverged (the files are written)", scenario.display());
                    code = ExitCode::from(1);
                }
            }
            Ok(code)
        }
        Command::Campaign {
            args,
            runs,
            seed,
            jobs,
            shard,
            scenario,
            out,
            slurm,
            partition,
            time,
            submit,
            expect_sha256,
        } => {
            use hexafly_lab::campaign;
            let start = std::time::Instant::now();
            let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
            let opts = campaign::Options { runs, seed, jobs, shard, progress };
            let word = args.first().map(|a| a.as_os_str().to_string_lossy().into_owned());
            let (records, id) = match (scenario, word.as_deref()) {
                (Some(_), Some(_)) => {
                    return Err(LabError::Invalid("give either --scenario FILE or a campaign file, not both".into()))
                }
                (Some(_), None) if slurm.is_some() => {
                    return Err(LabError::Invalid("--slurm needs a campaign file (not --scenario)".into()))
                }
                (Some(scn), None) => {
                    let c = campaign::Campaign::from_scenario(&scn, runs.unwrap_or(100), seed.unwrap_or(0))?;
                    (c.fly(&opts)?, c.identity(&opts))
                }
                (None, None) => {
                    return Err(LabError::Invalid(
                        "campaign needs a campaign file, `merge DIR...`, `resume DIR` or --scenario FILE".into(),
                    ))
                }
                (None, Some("merge")) => {
                    if args.len() < 2 {
                        return Err(LabError::Invalid("campaign merge needs at least one shard folder".into()));
                    }
                    campaign::merge(&args[1..])?
                }
                (None, Some("resume")) => {
                    if args.len() != 2 {
                        return Err(LabError::Invalid(
                            "campaign resume takes the --out folder of a --slurm job".into(),
                        ));
                    }
                    let job = hexafly_lab::campaign::slurm::Job::load(&args[1])?;
                    let missing = job.missing();
                    if missing.is_empty() {
                        println!(
                            "all {} shards of {} are complete; nothing to resubmit",
                            job.shards,
                            args[1].display()
                        );
                        return Ok(ExitCode::SUCCESS);
                    }
                    let list: Vec<String> = missing.iter().map(|k| k.to_string()).collect();
                    println!("missing or incomplete shards: {} (of {})", list.join(", "), job.shards);
                    let (a, m) = job.submit(Some(&missing))?;
                    println!("submitted array job {a} (tasks {}) and merge job {m}", list.join(","));
                    return Ok(ExitCode::SUCCESS);
                }
                (None, Some(_)) => {
                    if args.len() != 1 {
                        return Err(LabError::Invalid(
                            "campaign takes one campaign file (or `merge DIR...`, `resume DIR`)".into(),
                        ));
                    }
                    let c = campaign::Campaign::load(&args[0])?;
                    if let Some(h) = &expect_sha256 {
                        if h != c.sha256() {
                            return Err(LabError::Invalid(format!(
                                "{}: the campaign file has changed since the job was written (sha256 {}, expected {h})",
                                args[0].display(),
                                c.sha256()
                            )));
                        }
                    }
                    if let Some(n) = slurm {
                        let id = c.identity(&opts);
                        let job = hexafly_lab::campaign::slurm::Job::new(
                            &args[0],
                            c.sha256(),
                            id.runs,
                            id.seed,
                            n,
                            &out,
                            partition,
                            time,
                        )?;
                        job.write()?;
                        println!(
                            "wrote {} (array of {n} tasks) and merge.sh",
                            job.script_dir().join("array.sh").display()
                        );
                        if submit {
                            let (a, m) = job.submit(None)?;
                            println!("submitted array job {a} and merge job {m}");
                        } else {
                            print!("submit with:\n{}", job.sbatch_lines(None));
                        }
                        return Ok(ExitCode::SUCCESS);
                    }
                    (c.fly(&opts)?, c.identity(&opts))
                }
            };
            let summary = campaign::write(&out, &records, &id)?;
            print!("{}", campaign::format_summary(&summary));
            println!("{} flights in {:.1} s; wrote {}", records.len(), start.elapsed().as_secs_f64(), out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Tune { which } if which == "g-controller" => {
            let ([a1, a2, g0], cost) =
                hexafly_lab::experiment::tune::search_g(hexafly_lab::experiment::tune::GVariant::Full);
            println!("g-controller: alpha1_max = {a1}, alpha2_max = {a2}, g0 = {g0} (ITAE {cost:.4})");
            println!("as scenario settings (or paste into GControllerParams::default() in crates/control/src/gcontroller.rs):\n");
            print!(
                "{}",
                hexafly_lab::experiment::tune::g_table(hexafly_lab::experiment::tune::GVariant::Full, [a1, a2, g0])
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Tune { which } if which == "g-controller-no-rules" => {
            let ([a1, a2, a3], cost) =
                hexafly_lab::experiment::tune::search_g(hexafly_lab::experiment::tune::GVariant::NoRules);
            println!("g-controller-no-rules: alpha_max = [{a1}, {a2}, {a3}] (ITAE {cost:.4})");
            println!("as scenario settings (or paste into NO_RULES_ALPHA_MAX in crates/control/src/gcontroller.rs):\n");
            print!(
                "{}",
                hexafly_lab::experiment::tune::g_table(hexafly_lab::experiment::tune::GVariant::NoRules, [a1, a2, a3])
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Tune { which } => {
            let target = if which == "pid-paper" {
                hexafly_lab::experiment::tune::Target::PaperPid
            } else {
                hexafly_lab::experiment::tune::Target::MinItae
            };
            let (g, cost) = hexafly_lab::experiment::tune::search(target);
            println!("{which}: kp = {}, ki = {}, kd = {} (cost {cost:.4})", g.kp, g.ki, g.kd);
            println!(
                "as scenario settings (or paste into PidGains::{} in crates/control/src/pid.rs):\n",
                if which == "pid-paper" { "PAPER" } else { "TUNED" }
            );
            print!(
                "{}",
                hexafly_lab::common::table_text(
                    &which,
                    &[("kp", format!("{:?}", g.kp)), ("ki", format!("{:?}", g.ki)), ("kd", format!("{:?}", g.kd))]
                )
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Learn { train, test, target, json, out } => {
            let report = hexafly_lab::learn::run(&train, test.as_deref(), target.as_deref())?;
            let path = hexafly_lab::learn::write_predictions(&out, &report)?;
            if json {
                println!("{}", serde_json::to_string(&report).expect("report serialises"));
            } else {
                let s = &report.scores;
                let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.6}"));
                println!("samples        {} train, {} test", s.samples_train, s.samples_test);
                println!("test, frozen   RMSE {}  NDEI {}", opt(s.rmse_frozen), opt(s.ndei_frozen));
                println!("test, preq.    RMSE {}  NDEI {}", opt(s.rmse_prequential), opt(s.ndei_prequential));
                println!("train, preq.   RMSE {:.6}  NDEI {:.6}", s.rmse_prequential_train, s.ndei_prequential_train);
                println!("rules          {} final, {} peak", s.rules_final, s.rules_peak);
                println!(
                    "structure      {} added, {} pruned, {} replaced, {} merged, {} consequent resets",
                    s.additions, s.prunings, s.replacements, s.merges, s.drifts
                );
                println!("samples/s      {:.0}", s.samples_per_s);
                println!("predictions    {}", path.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::LearnSuite { json, data, ablation, spread } => {
            if let Some(dir) = &data {
                hexafly_lab::learn::suite::write_data(dir)?;
            }
            let report = hexafly_lab::learn::suite::run()?;
            if json {
                println!("{}", serde_json::to_string(&report).expect("report serialises"));
            } else {
                print!("{}", hexafly_lab::learn::suite::markdown(&report));
            }
            if ablation {
                print!("\n{}", hexafly_lab::learn::suite::ablation()?);
            }
            if spread {
                print!("\n{}", hexafly_lab::learn::suite::spread()?);
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `hexafly campaign merge`, for its help text (the words after `campaign`
/// are parsed by the campaign command itself).
#[derive(Parser)]
#[command(
    name = "hexafly campaign merge",
    about = "Join the shard folders of one campaign (written with --shard K/N) into the result an unsharded run \
             gives, byte for byte; refuses shards of different campaigns, seeds, run counts, shard counts or \
             versions, a shard given twice, missing shards and incomplete folders"
)]
struct MergeHelp {
    /// The shard folders (each the --out of one `campaign FILE --shard K/N`).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out/campaign")]
    out: PathBuf,
}

/// `hexafly campaign resume`, for its help text.
#[derive(Parser)]
#[command(
    name = "hexafly campaign resume",
    about = "Resubmit, with sbatch, only the shards of a `campaign FILE --slurm N` job that are missing or \
             incomplete, and its merge job"
)]
struct ResumeHelp {
    /// The job's folder (the --out given with --slurm).
    job: PathBuf,
}

fn main() -> ExitCode {
    let raw: Vec<std::ffi::OsString> = std::env::args_os().collect();
    if raw.len() > 2 && raw[1] == "campaign" && raw[3..].iter().any(|a| a == "-h" || a == "--help") {
        use clap::CommandFactory;
        let help = if raw[2] == "merge" {
            Some(MergeHelp::command().render_long_help())
        } else if raw[2] == "resume" {
            Some(ResumeHelp::command().render_long_help())
        } else {
            None
        };
        if let Some(h) = help {
            print!("{h}");
            return ExitCode::SUCCESS;
        }
    }
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
