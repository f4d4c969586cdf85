//! The command line's arguments (clap derive): one enum of modes, each a
//! struct of its arguments, parsed before anything runs.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "hexafly", version = hexafly_lab::output::VERSION, about = "Evolving neuro-fuzzy hexacopter altitude control: reproduce, fly, learn")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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
        #[command(flatten)]
        hil: HilArgs,
    },
    /// Measure the controller firmware on the emulated Cortex-M4F: flash and RAM by section,
    /// and per controller a step's instructions, stack and heap (the G-controller at 1, 4 and
    /// 16 rules); print the table, write embedded.json and embedded.md.
    Embedded {
        /// The firmware image (ELF), built in crates/firmware.
        firmware: PathBuf,
        /// Steps timed per controller (1 to 5000).
        #[arg(long, default_value_t = 500)]
        steps: u32,
        /// Output folder.
        #[arg(long, default_value = "out/embedded")]
        out: PathBuf,
        /// The emulator.
        #[arg(long, default_value = "qemu-system-arm")]
        qemu: PathBuf,
    },
    /// Monte Carlo campaigns over randomised scenarios: fly one (here or as a Slurm array job),
    /// merge its shards, resume a Slurm job.
    #[command(subcommand)]
    Campaign(CampaignCommand),
    /// Rerun the search behind `pid-paper`, `pid-tuned`, the G-controller's defaults or its
    /// rule-base-off ablation and print the result.
    Tune {
        /// Which search: `pid-paper` matches the paper's PID response; the others minimise ITAE
        /// on the constant and step references, two model-free flights, small steps, a load
        /// flight and steps on the realistic plant, with a guard against ringing on a fast sine.
        #[arg(value_enum)]
        which: TuneTarget,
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
        /// Opt-in: refit all consequents jointly by least squares every N
        /// samples (slower, often more accurate; docs/learner.md).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
        refit_every: Option<u64>,
        /// The refit reads the last N samples.
        #[arg(long, value_name = "N", default_value_t = 3000, requires = "refit_every",
              value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
        refit_window: u64,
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

/// What `hexafly tune` searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TuneTarget {
    /// The PID matched to the paper's PID response.
    PidPaper,
    /// The PID with feed-forward, minimum ITAE.
    PidTuned,
    /// The G-controller's α bounds and SMC gain.
    GController,
    /// The rule-base-off variant's α bounds.
    GControllerNoRules,
    /// PX4's MPC_Z_P, MPC_Z_VEL_P_ACC, MPC_Z_VEL_I_ACC, within PX4's published ranges.
    Px4,
    /// ArduPilot's PSC_POSZ_P, PSC_VELZ_P, PSC_ACCZ_I, within ArduPilot's ranges.
    Ardupilot,
}

#[derive(Subcommand)]
pub enum CampaignCommand {
    /// Fly a campaign file (or one scenario file with fresh seeds per run) in parallel and write
    /// runs.csv and the summary; or write (and submit) it as a Slurm array job.
    Run(CampaignRun),
    /// Join the shard folders of one campaign (written with --shard K/N) into the result an
    /// unsharded run gives, byte for byte; refuses shards of different campaigns, seeds, run
    /// counts, shard counts or versions, a shard given twice, missing shards and incomplete
    /// folders.
    Merge {
        /// The shard folders (each the --out of one `campaign run FILE --shard K/N`).
        #[arg(required_unless_present = "job", conflicts_with = "job")]
        shards: Vec<PathBuf>,
        /// Merge every shard of this `campaign run FILE --slurm N` job (the --out given with
        /// --slurm: its shards/0 .. shards/N-1) into its merged/ folder, as its merge job does.
        #[arg(long)]
        job: Option<PathBuf>,
        /// Output folder [default: out/campaign; with --job, the job's merged/].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Resubmit, with sbatch, only the shards of a `campaign run FILE --slurm N` job that are
    /// missing or incomplete, and its merge job.
    Resume {
        /// The job's folder (the --out given with --slurm).
        job: PathBuf,
    },
}

#[derive(Args)]
pub struct CampaignRun {
    /// The campaign file (TOML).
    #[arg(required_unless_present = "scenario", conflicts_with = "scenario")]
    pub file: Option<PathBuf>,
    /// Fly this scenario file in every run (fresh turbulence and sensor seeds) instead of
    /// reading a campaign file.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Runs [default: the campaign file's `runs`; 100 with --scenario].
    #[arg(long)]
    pub runs: Option<usize>,
    /// Campaign seed [default: the campaign file's `seed`; 0 with --scenario].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Fly only shard K of N (runs with index mod N = K), as `K/N`.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Output folder (with --slurm: the job's folder, holding slurm/, shards/ and merged/).
    #[arg(long, default_value = "out/campaign")]
    pub out: PathBuf,
    /// Write a Slurm job of N array tasks (one shard each, into OUT/shards/K) and a merge job
    /// (into OUT/merged) that runs after them, instead of flying here.
    #[arg(long, conflicts_with = "scenario")]
    pub slurm: Option<usize>,
    /// Slurm partition of the jobs.
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// Slurm time limit of each job (e.g. 01:00:00).
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
    /// Submit the --slurm jobs with sbatch and print their ids.
    #[arg(long, requires = "slurm")]
    pub submit: bool,
    /// Refuse to fly unless the campaign file has this SHA-256 (the --slurm tasks use it).
    #[arg(long)]
    pub expect_sha256: Option<String>,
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

/// Hardware in the loop: `run --hil FIRMWARE`.
#[derive(Args, Clone)]
pub struct HilArgs {
    /// Fly every controller through this firmware image (ELF) on QEMU's emulated Cortex-M4F
    /// (mps2-an386), the plant on the host; also writes hil.json (the link's record and the
    /// comparison with the same controller flown on the host).
    #[arg(long, value_name = "FIRMWARE")]
    pub hil: Option<PathBuf>,
    /// Faults to put on the link, to test it: KIND@SAMPLE,... with KIND one of corrupt,
    /// corrupt-reply, drop, truncate.
    #[arg(long, requires = "hil", value_name = "LIST")]
    pub hil_inject: Option<String>,
    /// Longest wait for the firmware's answer to one sample, s (0.1 to 600).
    #[arg(long, requires = "hil", default_value_t = 5.0)]
    pub hil_timeout: f64,
    /// The emulator.
    #[arg(long, requires = "hil", default_value = "qemu-system-arm")]
    pub qemu: PathBuf,
}
