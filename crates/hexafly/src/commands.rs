//! One function per command: call the lab, print what it returns. Each
//! returns the exit status (0, or 1 when every flight of a scenario
//! crashed); an error is printed by `main` and exits 2.

use crate::cli::{CampaignCommand, CampaignRun, HilArgs, TuneTarget};
use hexafly_hil::host::QemuConfig;
use hexafly_lab::campaign::{self, slurm::Job, Campaign, Options};
use hexafly_lab::common::{in_range, Interval};
use hexafly_lab::common::{table_text, ControllerKind, FlightStatus, LabError};
use hexafly_lab::experiment::scenario::HilOptions;
use hexafly_lab::experiment::scenario::{self, Scenario};
use hexafly_lab::experiment::{reproduce, tune};
use hexafly_lab::flight::parse_injections;
use hexafly_lab::output::Staged;
use hexafly_lab::output::{
    format_ablation, format_adaptation_summary, format_learning, format_table, verdict, CRITERION,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

pub fn reproduce(out: &Path) -> Result<ExitCode, LabError> {
    let start = Instant::now();
    let table = reproduce::reproduce(out)?;
    print!("{}", format_table(&table));
    print!("{}", verdict(&table));
    if let Some(a) = &table.ablation {
        println!("\nablation (RMSE, m; `rule-base-off` re-searched by `hexafly tune g-controller-no-rules`):");
        print!("{}", format_ablation(a));
        println!(
            "g-controller vs rule-base-off, mean RMSE over {}: {:.1} % better",
            CRITERION.join(", "),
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
        print!("{}", format_learning(l));
    }
    if let Some(a) = &table.adaptation {
        println!("\nadaptation (long flights with events; details in table.md and index.html):");
        print!("{}", format_adaptation_summary(a));
    }
    println!("wrote {} in {:.2} s", out.display(), start.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}

fn hil_options(a: &HilArgs) -> Result<Option<HilOptions>, LabError> {
    let Some(firmware) = &a.hil else { return Ok(None) };
    in_range(None, "--hil-timeout", a.hil_timeout, 0.1, 600.0, Interval::Closed)?;
    if !firmware.is_file() {
        return Err(LabError::Invalid(format!(
            "--hil: {}: no such file (build it: see docs/embedded.md)",
            firmware.display()
        )));
    }
    let inject = match &a.hil_inject {
        Some(s) => parse_injections(s)?,
        None => Vec::new(),
    };
    let qemu = QemuConfig {
        qemu: a.qemu.clone(),
        timeout: std::time::Duration::from_secs_f64(a.hil_timeout),
        ..QemuConfig::default()
    };
    Ok(Some(HilOptions { firmware: firmware.clone(), qemu, inject }))
}

pub fn run(scenarios: &[PathBuf], out: Option<&Path>, hil: &HilArgs) -> Result<ExitCode, LabError> {
    let hil = hil_options(hil)?;
    let stem = |p: &Path| p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
    // Every file is checked before any flies; several files need distinct stems.
    for (i, p) in scenarios.iter().enumerate() {
        Scenario::load(p)?;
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
    for file in scenarios {
        let dir = match (out, scenarios.len()) {
            (Some(o), 1) => o.to_path_buf(),
            (Some(o), _) => o.join(stem(file)),
            (None, _) => PathBuf::from("out").join(stem(file)),
        };
        let (table, hil_flights) = scenario::run(file, &dir, hil.as_ref())?;
        print!("{}", format_table(&table));
        for h in &hil_flights {
            let l = &h.link;
            let t = &h.host_twin;
            println!(
                "hil {}: {} samples sent, {} commands; damaged at the firmware {}, at the host {}, lost {}, held {}; vs the host: {}/{} samples identical, max |dh| {:.3e} m",
                l.controller, l.samples_sent, l.commands, l.damaged_at_firmware, l.damaged_at_host, l.lost_at_firmware, l.held,
                t.identical_samples, t.samples, t.max_abs_dh_m
            );
            if let Some(why) = &l.failure {
                eprintln!("{}: {}: the HIL flight failed: {why}", file.display(), l.controller);
                code = ExitCode::from(1);
            }
        }
        println!("wrote {}", dir.display());
        if table.rows.iter().all(|r| r.status != FlightStatus::Ok) {
            eprintln!("{}: every controller crashed, diverged or failed (the files are written)", file.display());
            code = ExitCode::from(1);
        }
    }
    Ok(code)
}

pub fn campaign(cmd: CampaignCommand) -> Result<ExitCode, LabError> {
    let start = Instant::now();
    let mut merged = None;
    let (records, id, out) = match cmd {
        CampaignCommand::Run(args) => match campaign_run(args)? {
            Some(done) => done,
            None => return Ok(ExitCode::SUCCESS),
        },
        CampaignCommand::Merge { shards, job, out } => {
            let (shards, out) = match job {
                Some(job) => {
                    let job = Job::load(&job)?;
                    (job.shard_dirs(), out.unwrap_or_else(|| job.merged_dir()))
                }
                None => (shards, out.unwrap_or_else(|| PathBuf::from("out/campaign"))),
            };
            // The result must not replace one of its inputs.
            let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
                (Ok(x), Ok(y)) => x == y,
                _ => false,
            };
            if let Some(s) = shards.iter().find(|s| same(s, &out)) {
                return Err(LabError::Invalid(format!(
                    "campaign merge: --out {} is one of the shard folders it reads ({}); choose another folder",
                    out.display(),
                    s.display()
                )));
            }
            let (records, id) = campaign::merge(&shards)?;
            merged = Some(shards.len());
            (records, id, out)
        }
        CampaignCommand::Resume { job } => return resume(&job),
    };
    let summary = campaign::write(&out, &records, &id)?;
    print!("{}", campaign::format_summary(&summary));
    match merged {
        Some(k) => println!(
            "merged {} flights from {k} shards in {:.1} s; wrote {}",
            records.len(),
            start.elapsed().as_secs_f64(),
            out.display()
        ),
        None => {
            println!("{} flights in {:.1} s; wrote {}", records.len(), start.elapsed().as_secs_f64(), out.display())
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `campaign run`: the records to write, or `None` when a Slurm job was
/// written instead.
type Flown = (Vec<campaign::RunRecord>, campaign::ShardId, PathBuf);

fn campaign_run(a: CampaignRun) -> Result<Option<Flown>, LabError> {
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let opts = Options { runs: a.runs, seed: a.seed, jobs: a.jobs, shard: a.shard, progress };
    let (c, source, changed) = match (&a.scenario, &a.file) {
        (Some(scn), _) => (
            Campaign::from_scenario(scn, a.runs.unwrap_or(100), a.seed.unwrap_or(0))?,
            scn,
            "the scenario's inputs are not the expected ones",
        ),
        (None, Some(file)) => {
            (Campaign::load(file)?, file, "the campaign's inputs have changed since the job was written")
        }
        (None, None) => unreachable!("clap requires a file or --scenario"),
    };
    if let Some(h) = &a.expect_sha256 {
        if h != c.sha256() {
            return Err(LabError::Invalid(format!(
                "{}: {changed} (--expect-sha256 {h}, but they hash to {})",
                source.display(),
                c.sha256()
            )));
        }
    }
    if let (Some(n), Some(file)) = (a.slurm, &a.file) {
        let id = c.identity(&opts);
        let job = Job::new(file, c.sha256(), id.runs, id.seed, n, &a.out, a.partition, a.time)?;
        job.write()?;
        println!("wrote {} (array of {n} tasks) and merge.sh", job.script_dir().join("array.sh").display());
        if a.submit {
            let (array, merge) = job.submit(None)?;
            println!("submitted array job {array} and merge job {merge}");
        } else {
            print!("submit with:\n{}", job.sbatch_lines(None));
        }
        return Ok(None);
    }
    // An output folder that cannot be written is found before the flights,
    // not after them: stage it (and let go) first.
    drop(Staged::begin(&a.out)?);
    Ok(Some((c.fly(&opts)?, c.identity(&opts), a.out)))
}

fn resume(dir: &Path) -> Result<ExitCode, LabError> {
    let job = Job::load(dir)?;
    job.check_unchanged()?;
    let missing = job.missing();
    if missing.is_empty() {
        if job.merged() {
            println!(
                "all {} shards of {} and their merge are complete; nothing to resubmit",
                job.shards,
                dir.display()
            );
        } else {
            let merge = job.submit_merge(None)?;
            println!(
                "all {} shards are complete but {} is not; submitted merge job {merge}",
                job.shards,
                job.merged_dir().display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let list: Vec<String> = missing.iter().map(|k| k.to_string()).collect();
    println!("missing or incomplete shards: {} (of {})", list.join(", "), job.shards);
    let (array, merge) = job.submit(Some(&missing))?;
    println!("submitted array job {array} (tasks {}) and merge job {merge}", list.join(","));
    Ok(ExitCode::SUCCESS)
}

/// A search whose every point crashed or overshot has no result to print.
fn found(cost: f64) -> Result<(), LabError> {
    if cost.is_finite() {
        Ok(())
    } else {
        Err(LabError::Invalid(format!(
            "the search found no point of its grid that flies every search flight without a crash or an overshoot above {} %",
            tune::MAX_OVERSHOOT_PCT
        )))
    }
}

pub fn tune(which: TuneTarget) -> Result<ExitCode, LabError> {
    let variant = match which {
        TuneTarget::GController => Some((tune::GVariant::Full, "GControllerParams::default()")),
        TuneTarget::GControllerNoRules => Some((tune::GVariant::NoRules, "NO_RULES_ALPHA_MAX")),
        TuneTarget::PidPaper | TuneTarget::PidTuned | TuneTarget::Px4 | TuneTarget::Ardupilot => None,
    };
    let autopilot = match which {
        TuneTarget::Px4 => Some(tune::Autopilot::Px4),
        TuneTarget::Ardupilot => Some(tune::Autopilot::ArduPilot),
        _ => None,
    };
    if let Some(which) = autopilot {
        let (x, cost) = tune::search_autopilot(which);
        found(cost)?;
        let (name, values, constant) = match which {
            tune::Autopilot::Px4 => {
                let p = tune::px4_point(x, hexafly_lab::flight::nominal_hover()?).expect("the best point is in range");
                let v = vec![
                    ("z_p", format!("{:?}", p.z_p)),
                    ("vel_p", format!("{:?}", p.vel_p)),
                    ("vel_i", format!("{:?}", p.vel_i)),
                ];
                (ControllerKind::Px4, v, "Px4Params::searched() in crates/control/src/px4.rs")
            }
            tune::Autopilot::ArduPilot => {
                let p = tune::ardupilot_point(x).expect("the best point is in range");
                let v = vec![
                    ("pos_z_p", format!("{:?}", p.pos_z_p)),
                    ("vel_z_p", format!("{:?}", p.vel_z_p)),
                    ("acc_z_i", format!("{:?}", p.acc_z_i)),
                ];
                (ControllerKind::Ardupilot, v, "ArduPilotParams::searched() in crates/control/src/ardupilot.rs")
            }
        };
        let line: Vec<String> = values.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        println!("{name}: {} (ITAE {cost:.4})", line.join(", "));
        println!("as scenario settings (or paste into {constant}):\n");
        let values: Vec<(&str, String)> = values.into_iter().collect();
        print!("{}", table_text(name.as_str(), &values));
        return Ok(ExitCode::SUCCESS);
    }
    if let Some((variant, target)) = variant {
        let (x, cost) = tune::search_g(variant);
        found(cost)?;
        match variant {
            tune::GVariant::Full => {
                println!("g-controller: alpha1_max = {}, alpha2_max = {}, g0 = {} (ITAE {cost:.4})", x[0], x[1], x[2])
            }
            tune::GVariant::NoRules => {
                println!("g-controller-no-rules: alpha_max = [{}, {}, {}] (ITAE {cost:.4})", x[0], x[1], x[2])
            }
        }
        println!("as scenario settings (or paste into {target} in crates/control/src/gcontroller.rs):\n");
        print!("{}", tune::g_table(variant, x));
        return Ok(ExitCode::SUCCESS);
    }
    let (name, target, constant) = match which {
        TuneTarget::PidPaper => (ControllerKind::PidPaper, tune::Target::PaperPid, "PAPER"),
        _ => (ControllerKind::PidTuned, tune::Target::MinItae, "TUNED"),
    };
    let (g, cost) = tune::search(target);
    found(cost)?;
    println!("{name}: kp = {}, ki = {}, kd = {} (cost {cost:.4})", g.kp, g.ki, g.kd);
    println!("as scenario settings (or paste into PidGains::{constant} in crates/control/src/pid.rs):\n");
    let values = [("kp", format!("{:?}", g.kp)), ("ki", format!("{:?}", g.ki)), ("kd", format!("{:?}", g.kd))];
    print!("{}", table_text(name.as_str(), &values));
    Ok(ExitCode::SUCCESS)
}

/// `name value` for each input, the first 16 (then how many more): which
/// inputs the target bends along.
fn relevance_line(rel: &[(String, f64)]) -> String {
    const SHOWN: usize = 16;
    let mut line: Vec<String> = rel.iter().take(SHOWN).map(|(n, r)| format!("{n} {r:.2}")).collect();
    if rel.len() > SHOWN {
        line.push(format!("and {} more (--json has them all)", rel.len() - SHOWN));
    }
    line.join(", ")
}

pub fn learn(
    train: &Path,
    test: Option<&Path>,
    target: Option<&str>,
    refit: Option<(usize, usize)>,
    json: bool,
    out: &Path,
) -> Result<ExitCode, LabError> {
    let report = hexafly_lab::learn::run(train, test, target, refit)?;
    let path = hexafly_lab::learn::write_predictions(out, &report)?;
    if json {
        println!("{}", serde_json::to_string(&report).expect("report serialises"));
        return Ok(ExitCode::SUCCESS);
    }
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
    println!(
        "output         rule base weight {:.2} against the online linear fit's; {} changes declared by the linear fit, {} rule bases replaced by a fresh one",
        s.stack_weight, s.linear_changes, s.rule_bases_replaced
    );
    println!("inputs         relevance {}", relevance_line(&s.input_relevance));
    if let Some((every, window)) = refit {
        println!(
            "refit          every {every} over the last {window} samples: {} refits, {} window restarts on a detected change",
            s.refits, s.refit_changes
        );
    }
    println!("samples/s      {:.0}", s.samples_per_s);
    for w in &s.warnings {
        println!("warning        {w}");
    }
    println!("predictions    {}", path.display());
    Ok(ExitCode::SUCCESS)
}

pub fn learn_suite(json: bool, data: Option<&Path>, ablation: bool, spread: bool) -> Result<ExitCode, LabError> {
    use hexafly_lab::learn::suite;
    if let Some(dir) = data {
        suite::write_data(dir)?;
    }
    let report = suite::run()?;
    if json {
        println!("{}", serde_json::to_string(&report).expect("report serialises"));
    } else {
        print!("{}", suite::markdown(&report));
    }
    if ablation {
        print!("\n{}", suite::ablation()?);
    }
    if spread {
        print!("\n{}", suite::spread()?);
    }
    Ok(ExitCode::SUCCESS)
}

pub fn embedded(firmware: &Path, steps: u32, out: &Path, qemu: &Path) -> Result<ExitCode, LabError> {
    in_range(None, "--steps", steps as f64, 1.0, 5000.0, Interval::Closed)?;
    let cfg = QemuConfig { qemu: qemu.to_path_buf(), ..QemuConfig::default() };
    let report = hexafly_lab::experiment::embedded::measure(firmware, &cfg, steps as u16)?;
    let md = hexafly_lab::experiment::embedded::format_markdown(&report);
    let stage = Staged::begin(out)?;
    let json = serde_json::to_string_pretty(&report).expect("the report serialises") + "\n";
    let write = |name: &str, text: &str| {
        let p = stage.dir().join(name);
        std::fs::write(&p, text).map_err(|e| LabError::Invalid(format!("{}: {e}", p.display())))
    };
    write("embedded.json", &json)?;
    write("embedded.md", &md)?;
    stage.commit()?;
    print!("{md}");
    println!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}
