//! Campaigns as Slurm array jobs (`hexafly campaign run FILE --slurm N`): an
//! N-task array whose task K flies `--shard K/N` into `OUT/shards/K`, and a
//! merge job that depends on it (`afterok`). The scripts name the exact
//! binary (and its SHA-256) and the campaign file's SHA-256: a task on a
//! node with another binary or an edited file refuses to run. `resume`
//! lists the shards that are missing or incomplete and resubmits only those
//! (or only the merge, when every shard is complete but the merged result is
//! not), and refuses a job whose campaign inputs or binary have changed.

use super::monte_carlo::{read_shard, Campaign, ShardId};
use crate::common::{is_sha256_hex, read_capped, sha256_file, LabError, MAX_CONFIG_BYTES};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Most tasks of an array.
pub const MAX_TASKS: usize = 100_000;

/// What the scripts were written for (`OUT/slurm/job.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// Array tasks (shards) N.
    pub shards: usize,
    /// The campaign file, absolute.
    pub campaign: PathBuf,
    /// Its SHA-256.
    pub campaign_sha256: String,
    /// The hexafly binary, absolute.
    pub binary: PathBuf,
    /// Its SHA-256.
    pub binary_sha256: String,
    /// Runs of the campaign.
    pub runs: usize,
    /// Campaign seed.
    pub seed: u64,
    /// The output folder, absolute.
    pub out: PathBuf,
    /// `--partition`, if any.
    pub partition: Option<String>,
    /// `--time`, if any.
    pub time: Option<String>,
}

fn werr(path: &Path) -> impl Fn(std::io::Error) -> LabError + '_ {
    move |e| LabError::Write { path: path.to_path_buf(), source: e }
}

/// `--array=2,5`: only these tasks.
fn array_arg(tasks: &[usize]) -> String {
    format!("--array={}", tasks.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(","))
}

/// `'…'` for the shell.
fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// Check a `--partition` or `--time` value: what sbatch accepts, nothing a
/// shell line could misread.
fn check_word(key: &str, v: &str) -> Result<(), LabError> {
    let ok = !v.is_empty() && v.len() <= 64 && v.chars().all(|c| c.is_ascii_alphanumeric() || "-_:.,".contains(c));
    if ok {
        Ok(())
    } else {
        Err(LabError::Invalid(format!("{key} should be 1 to 64 characters from A-Z a-z 0-9 - _ : . , but is {v:?}")))
    }
}

/// Check a path that goes into a generated script: no control character
/// (a newline would end the `#SBATCH` line and start a command of its
/// own), and for the log folder, which goes on a `#SBATCH` line, no `%`
/// (Slurm's filename patterns) and no white space (sbatch splits the line
/// there).
fn check_path(key: &str, p: &Path, in_sbatch_line: bool) -> Result<(), LabError> {
    let s = p.to_string_lossy();
    let bad = s.chars().find(|c| c.is_control() || (in_sbatch_line && (*c == '%' || c.is_whitespace())));
    match bad {
        None => Ok(()),
        Some(c) => Err(LabError::Invalid(format!(
            "{key}: a path in a Slurm job may not hold {} (it would be read as part of the job script), but {:?} does",
            if c == '%' {
                "`%` (a Slurm filename pattern)".to_string()
            } else if c.is_whitespace() && !c.is_control() {
                "white space (sbatch splits a `#SBATCH` line there)".to_string()
            } else {
                format!("the control character {c:?}")
            },
            s.chars().take(200).collect::<String>()
        ))),
    }
}

impl Job {
    /// The job for `campaign` (its file's SHA-256 `campaign_sha256`) with
    /// `runs` and `seed`, `shards` tasks, results under `out`; the binary
    /// is the running one.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        campaign: &Path,
        campaign_sha256: &str,
        runs: usize,
        seed: u64,
        shards: usize,
        out: &Path,
        partition: Option<String>,
        time: Option<String>,
    ) -> Result<Self, LabError> {
        if !(1..=MAX_TASKS.min(runs)).contains(&shards) {
            return Err(LabError::Invalid(format!(
                "--slurm should be in [1, {}] (at most one task per run), but is {shards}",
                MAX_TASKS.min(runs)
            )));
        }
        if let Some(p) = &partition {
            check_word("--partition", p)?;
        }
        if let Some(t) = &time {
            check_word("--time", t)?;
        }
        let abs = |p: &Path| {
            std::path::absolute(p)
                .map_err(|e| LabError::File { file: p.to_path_buf(), what: format!("no absolute path: {e}") })
        };
        // The absolute paths are what the scripts hold (a working folder
        // with a newline in its name counts too).
        let (campaign, out) = (abs(campaign)?, abs(out)?);
        check_path("--out", &out, true)?;
        check_path("the campaign file", &campaign, false)?;
        let binary =
            std::env::current_exe().map_err(|e| LabError::Invalid(format!("cannot find the hexafly binary: {e}")))?;
        check_path("the hexafly binary", &binary, false)?;
        let binary_sha256 = sha256_file(&binary)
            .map_err(|e| LabError::File { file: binary.clone(), what: format!("cannot read: {e}") })?;
        Ok(Self {
            shards,
            campaign,
            campaign_sha256: campaign_sha256.into(),
            binary_sha256,
            binary,
            runs,
            seed,
            out,
            partition,
            time,
        })
    }

    /// The folder of shard `k`.
    pub fn shard_dir(&self, k: usize) -> PathBuf {
        self.out.join("shards").join(k.to_string())
    }

    /// The scripts' folder.
    pub fn script_dir(&self) -> PathBuf {
        self.out.join("slurm")
    }

    fn header(&self, name: &str, log: &str) -> String {
        let mut s = format!(
            "#!/bin/bash\n#SBATCH --job-name={name}\n#SBATCH --output={}\n",
            self.script_dir().join("logs").join(log).display()
        );
        if let Some(p) = &self.partition {
            let _ = writeln!(s, "#SBATCH --partition={p}");
        }
        if let Some(t) = &self.time {
            let _ = writeln!(s, "#SBATCH --time={t}");
        }
        let _ = write!(
            s,
            "set -eu\nbin={}\nif [ \"$(sha256sum \"$bin\" | cut -d' ' -f1)\" != '{}' ]; then\n    echo \"hexafly: $bin is not the binary this job was written for (sha256 {})\" >&2\n    exit 3\nfi\n",
            quote(&self.binary),
            self.binary_sha256,
            self.binary_sha256
        );
        s
    }

    /// The array script: task K flies shard K/N (one worker thread per
    /// allocated CPU) and refuses an edited campaign file.
    pub fn array_script(&self) -> String {
        let mut s = self.header("hexafly-shards", "shard-%a.log");
        s = s.replacen("#SBATCH --output", &format!("#SBATCH --array=0-{}\n#SBATCH --output", self.shards - 1), 1);
        let _ = write!(
            s,
            "k=\"$SLURM_ARRAY_TASK_ID\"\nexec \"$bin\" campaign run {} --runs {} --seed {} --shard \"$k/{}\" --expect-sha256 {} --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\" --out {}/\"$k\"\n",
            quote(&self.campaign),
            self.runs,
            self.seed,
            self.shards,
            self.campaign_sha256,
            quote(&self.out.join("shards"))
        );
        s
    }

    /// The merge script: every shard folder into `OUT/merged`, named by
    /// the job folder (`campaign merge --job OUT`), so that the script and
    /// its command line stay short for any number of shards.
    pub fn merge_script(&self) -> String {
        let mut s = self.header("hexafly-merge", "merge.log");
        let _ = writeln!(s, "exec \"$bin\" campaign merge --job {}", quote(&self.out));
        s
    }

    /// The shard folders, in order.
    pub fn shard_dirs(&self) -> Vec<PathBuf> {
        (0..self.shards).map(|k| self.shard_dir(k)).collect()
    }

    /// Write `job.json`, `array.sh`, `merge.sh` and a `logs` folder into
    /// `OUT/slurm` (all or nothing).
    pub fn write(&self) -> Result<(), LabError> {
        let stage = crate::output::Staged::begin(&self.script_dir())?;
        let d = stage.dir();
        std::fs::create_dir_all(d.join("logs")).map_err(werr(&d.join("logs")))?;
        let json = serde_json::to_string_pretty(self).expect("job serialises");
        for (name, text) in [("job.json", json), ("array.sh", self.array_script()), ("merge.sh", self.merge_script())] {
            let p = d.join(name);
            std::fs::write(&p, text).map_err(werr(&p))?;
        }
        stage.commit()
    }

    /// Read `OUT/slurm/job.json`, refusing sizes this tool could not have
    /// written (every loop over the shards is bounded by them): runs in
    /// [1, 1e7], shards in [1, runs], a 64-hex campaign hash.
    pub fn load(out: &Path) -> Result<Self, LabError> {
        let path = out.join("slurm").join("job.json");
        let text = read_capped(&path, MAX_CONFIG_BYTES)?;
        let job: Self =
            serde_json::from_str(&text).map_err(|e| LabError::File { file: path.clone(), what: e.to_string() })?;
        let bad = |what: String| LabError::File { file: path.clone(), what };
        if !(1..=super::monte_carlo::MAX_RUNS).contains(&job.runs) {
            return Err(bad(format!("runs should be in [1, {}], but is {}", super::monte_carlo::MAX_RUNS, job.runs)));
        }
        if !(1..=job.runs).contains(&job.shards) {
            return Err(bad(format!("shards should be in [1, {}] (the runs), but is {}", job.runs, job.shards)));
        }
        if !is_sha256_hex(&job.campaign_sha256) {
            return Err(bad("campaign_sha256 should be 64 lowercase hexadecimal digits".into()));
        }
        Ok(job)
    }

    /// The identity shard `k` must carry.
    fn expected(&self, k: usize) -> ShardId {
        ShardId {
            campaign_sha256: self.campaign_sha256.clone(),
            seed: self.seed,
            runs: self.runs,
            shard: k,
            shards: self.shards,
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    /// Refuse to resubmit when what the tasks would check has changed: the
    /// campaign's inputs (its file, the base scenario, reference CSVs: the
    /// hash the scripts pass as `--expect-sha256`) or the binary. Every task
    /// would refuse to run, and the merge would never start.
    pub fn check_unchanged(&self) -> Result<(), LabError> {
        let now = Campaign::load(&self.campaign)?;
        if now.sha256() != self.campaign_sha256 {
            return Err(LabError::File {
                file: self.campaign.clone(),
                what: format!(
                    "the campaign's inputs have changed since the job was written (sha256 now {}, the job's {}): every task would refuse to run; restore them, or write a new job with `campaign run {} --slurm {} --out NEW`",
                    now.sha256(),
                    self.campaign_sha256,
                    self.campaign.display(),
                    self.shards
                ),
            });
        }
        let now = sha256_file(&self.binary).map_err(|e| LabError::File {
            file: self.binary.clone(),
            what: format!("the job's binary cannot be read: {e}"),
        })?;
        if now != self.binary_sha256 {
            return Err(LabError::File {
                file: self.binary.clone(),
                what: format!(
                    "the hexafly binary has changed since the job was written (sha256 now {now}, the job's {}): every task would refuse to run; write a new job with this binary",
                    self.binary_sha256
                ),
            });
        }
        Ok(())
    }

    /// The merged result's folder.
    pub fn merged_dir(&self) -> PathBuf {
        self.out.join("merged")
    }

    /// Whether `OUT/merged` holds this job's complete merged result.
    pub fn merged(&self) -> bool {
        let whole = ShardId { shard: 0, shards: 1, ..self.expected(0) };
        read_shard(&self.merged_dir()).ok() == Some(whole)
    }

    /// Shards without a complete folder of this job's identity.
    pub fn missing(&self) -> Vec<usize> {
        (0..self.shards).filter(|&k| read_shard(&self.shard_dir(k)).ok() != Some(self.expected(k))).collect()
    }

    /// The lines that submit the array (only tasks `tasks`, or all) and the
    /// merge job after it.
    pub fn sbatch_lines(&self, tasks: Option<&[usize]>) -> String {
        let array = tasks.map_or(String::new(), |t| format!(" {}", array_arg(t)));
        format!(
            "ARRAY=$(sbatch --parsable{array} {})\nsbatch --parsable --dependency=afterok:$ARRAY {}\n",
            quote(&self.script_dir().join("array.sh")),
            quote(&self.script_dir().join("merge.sh"))
        )
    }

    /// Submit the array (only `tasks`, or all) and the merge job; returns
    /// both job ids.
    pub fn submit(&self, tasks: Option<&[usize]>) -> Result<(String, String), LabError> {
        let mut a = vec!["--parsable".to_string()];
        if let Some(t) = tasks {
            a.push(array_arg(t));
        }
        a.push(self.script_dir().join("array.sh").display().to_string());
        let array = sbatch(&a)?;
        let merge = self.submit_merge(Some(&array))?;
        Ok((array, merge))
    }

    /// Submit the merge job (after array job `after`, or now); returns its id.
    pub fn submit_merge(&self, after: Option<&str>) -> Result<String, LabError> {
        let mut a = vec!["--parsable".to_string()];
        if let Some(id) = after {
            a.push(format!("--dependency=afterok:{id}"));
        }
        a.push(self.script_dir().join("merge.sh").display().to_string());
        sbatch(&a)
    }
}

/// Run `sbatch ARGS`; the job id it prints.
fn sbatch(args: &[String]) -> Result<String, LabError> {
    let out =
        Command::new("sbatch").args(args).output().map_err(|e| LabError::Invalid(format!("cannot run sbatch: {e}")))?;
    if !out.status.success() {
        return Err(LabError::Invalid(format!(
            "sbatch {} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    let id = String::from_utf8_lossy(&out.stdout).trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(LabError::Invalid(format!("sbatch printed no job id: {:?}", String::from_utf8_lossy(&out.stdout))));
    }
    Ok(id)
}
