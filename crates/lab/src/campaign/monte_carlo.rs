//! Monte Carlo campaigns (`hexafly campaign`): randomised scenarios flown in
//! parallel, a per-run CSV and a summary per controller.
//!
//! Run `i`'s random stream is seeded from the campaign seed and `i` alone
//! (SplitMix64), and results are put back in run order, so the output is
//! the same whatever `--jobs` is; `--shard K/N` flies the runs with
//! `i mod N = K`, and `merge` of all shards gives exactly the unsharded files.

use crate::common::LabError;
use crate::common::{is_sha256_hex, read_capped, sha256_hex, short, ControllerKind, FlightStatus, MAX_CONFIG_BYTES};
use crate::common::{Wave, PAPER_REFERENCES};
use crate::experiment::scenario::{
    fly_scenario, FaultSpec, GustAxis, GustSpec, PayloadSpec, ReferenceSpec, Scenario, ScenarioFile, TurbulenceLevel,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Most runs of a campaign (the file's `runs` and `--runs`).
pub const MAX_RUNS: usize = 10_000_000;
/// Most entries of a campaign's `references`, `wind` and `controllers` lists.
pub const MAX_CHOICES: usize = 100;
/// Most worker threads (`--jobs`).
pub const MAX_JOBS: usize = 256;

/// The scenario file of a base-scenario campaign, read and checked once;
/// each run flies a copy with its own seeds.
#[derive(Debug, Clone)]
struct BaseScenario {
    /// The file as read (its `source` resolves relative paths inside it).
    file: ScenarioFile,
    /// Its validated name.
    name: String,
}

impl BaseScenario {
    fn load(path: &Path) -> Result<Self, LabError> {
        let file = ScenarioFile::parse(path)?;
        let name = Scenario::try_from(file.clone())?.name;
        Ok(Self { file, name })
    }
}

/// A campaign file: either a base scenario varied only by its seeds, or
/// distributions to draw scenarios from. Ranges are `[lo, hi]`, drawn uniformly.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignFile {
    /// Number of runs (overridden by `--runs`).
    #[serde(default = "hundred")]
    pub runs: usize,
    /// Campaign seed (overridden by `--seed`).
    #[serde(default)]
    pub seed: u64,
    /// A scenario file to fly in every run with fresh turbulence and sensor
    /// seeds (relative to the campaign file). Excludes the draws below.
    pub scenario: Option<PathBuf>,
    /// Controllers (default: the four of the paper's table).
    pub controllers: Option<Vec<String>>,
    /// Flight duration, s.
    #[serde(default = "twenty")]
    pub duration: f64,
    /// References to pick from: `constant`, `step`, `sine`, `triangle`.
    #[serde(default = "paper_refs")]
    pub references: Vec<String>,
    /// Turbulence levels to pick from.
    #[serde(default = "no_wind")]
    pub wind: Vec<TurbulenceLevel>,
    /// Mean wind speed range (from a random horizontal direction), m/s.
    #[serde(default)]
    pub mean_wind: [f64; 2],
    /// Probability of a vertical 1-cosine gust.
    #[serde(default)]
    pub gust_probability: f64,
    /// Gust peak range (sign random), m/s.
    #[serde(default = "gust_amp")]
    pub gust_amplitude: [f64; 2],
    /// Probability of a payload step.
    #[serde(default)]
    pub payload_probability: f64,
    /// Payload mass range, kg.
    #[serde(default = "payload_mass")]
    pub payload_mass: [f64; 2],
    /// Probability of a rotor fault (rotor drawn uniformly).
    #[serde(default)]
    pub fault_probability: f64,
    /// Remaining efficiency range of the faulty rotor.
    #[serde(default = "fault_eff")]
    pub fault_efficiency: [f64; 2],
    /// Time range of gusts, payload steps and faults, s.
    #[serde(default = "event_time")]
    pub event_time: [f64; 2],
    /// Altitude sensor noise standard deviation range, m.
    #[serde(default)]
    pub sensor_noise: [f64; 2],
    /// Plant mass factor range.
    #[serde(default = "unit")]
    pub mass_factor: [f64; 2],
}

fn hundred() -> usize {
    100
}
fn twenty() -> f64 {
    20.0
}
fn paper_refs() -> Vec<String> {
    PAPER_REFERENCES.iter().map(|s| s.to_string()).collect()
}
fn no_wind() -> Vec<TurbulenceLevel> {
    vec![TurbulenceLevel::None]
}
fn gust_amp() -> [f64; 2] {
    [1.0, 3.0]
}
fn payload_mass() -> [f64; 2] {
    [0.3, 1.5]
}
fn fault_eff() -> [f64; 2] {
    [0.0, 0.8]
}
fn event_time() -> [f64; 2] {
    [5.0, 15.0]
}
fn unit() -> [f64; 2] {
    [1.0, 1.0]
}

/// The identity of a campaign's inputs: the SHA-256 of its text alone when
/// it reads no other file, else the SHA-256 of that hash and each other
/// file's contents hash, one per line, so that shards flown from a
/// changed base scenario or reference table are not merged as one
/// campaign.
fn inputs_sha256(text: &str, files: &[PathBuf]) -> Result<String, LabError> {
    let own = sha256_hex(text.as_bytes());
    if files.is_empty() {
        return Ok(own);
    }
    let mut lines = own;
    for f in files {
        let bytes = read_capped(f, MAX_CONFIG_BYTES.max(crate::common::MAX_TABLE_BYTES))?;
        lines.push('\n');
        lines.push_str(&sha256_hex(bytes.as_bytes()));
    }
    Ok(sha256_hex(lines.as_bytes()))
}

/// What a shard's results are (`shard.json`, written with them): which
/// campaign file, seed and run count, which shard of how many, by which
/// version of hexafly. `merge` refuses shards whose identities disagree.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardId {
    /// SHA-256 of the campaign file.
    pub campaign_sha256: String,
    /// Campaign seed.
    pub seed: u64,
    /// Runs of the whole campaign.
    pub runs: usize,
    /// This shard's index K.
    pub shard: usize,
    /// Number of shards N (1: the whole campaign).
    pub shards: usize,
    /// hexafly version.
    pub version: String,
}

/// The identity file of a results folder.
pub const SHARD_FILE: &str = "shard.json";

/// Read and check the results folder `dir`: its identity and its runs
/// (`None` for the records when only the identity is wanted).
pub fn read_shard(dir: &Path) -> Result<ShardId, LabError> {
    let path = dir.join(SHARD_FILE);
    let incomplete =
        |what: String| LabError::File { file: dir.to_path_buf(), what: format!("incomplete shard folder: {what}") };
    if !dir.join("runs.csv").is_file() {
        return Err(incomplete("no runs.csv".into()));
    }
    let text = read_capped(&path, MAX_CONFIG_BYTES).map_err(|_| incomplete(format!("no readable {SHARD_FILE}")))?;
    let id: ShardId =
        serde_json::from_str(&text).map_err(|e| LabError::File { file: path.clone(), what: e.to_string() })?;
    id.check().map_err(|what| LabError::File { file: path, what })?;
    Ok(id)
}

impl ShardId {
    /// Refuse an identity no run of `hexafly campaign` writes (a hand-edited
    /// or damaged `shard.json`), before anything is sized by it.
    pub fn check(&self) -> Result<(), String> {
        if !is_sha256_hex(&self.campaign_sha256) {
            let shown: String = self.campaign_sha256.chars().take(80).collect();
            return Err(format!("campaign_sha256 should be 64 lowercase hexadecimal digits, but is `{shown}`"));
        }
        if !(1..=MAX_RUNS).contains(&self.runs) {
            return Err(format!("runs should be in [1, {MAX_RUNS}], but is {}", self.runs));
        }
        if !(1..=self.runs).contains(&self.shards) {
            return Err(format!("shards should be in [1, runs = {}], but is {}", self.runs, self.shards));
        }
        if self.shard >= self.shards {
            return Err(format!("shard should be in [0, shards = {}), but is {}", self.shards, self.shard));
        }
        if self.version.is_empty() || self.version.len() > 64 {
            return Err(format!("version should be a hexafly version, but is {} bytes long", self.version.len()));
        }
        Ok(())
    }
}

/// Options of one invocation.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Runs (None: the file's).
    pub runs: Option<usize>,
    /// Seed (None: the file's).
    pub seed: Option<u64>,
    /// Worker threads (None: rayon's default).
    pub jobs: Option<usize>,
    /// `(k, n)`: fly runs with `i mod n = k`.
    pub shard: Option<(usize, usize)>,
    /// Show a progress bar (hidden anyway when stderr is not a terminal).
    pub progress: bool,
}

/// One flight of a campaign: the per-run CSV row. Besides the results it
/// holds what the run drew, one column per quantity (empty where the run
/// drew nothing of that kind; a base-scenario campaign draws only seeds).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Run index.
    pub run: usize,
    /// Controller.
    pub controller: String,
    /// What was drawn, in words.
    pub scenario: String,
    /// `ok`, `crashed` or `diverged` (anything else in a shard is refused).
    pub status: FlightStatus,
    /// RMSE, m.
    pub rmse_m: f64,
    /// Worst |e|, m.
    pub max_abs_error_m: f64,

    /// Reference name.
    pub reference: Option<String>,
    /// Turbulence level.
    pub turbulence: Option<String>,
    /// Mean wind speed, m/s.
    pub mean_wind_mps: Option<f64>,
    /// Gust peak, m/s (positive up).
    pub gust_mps: Option<f64>,
    /// Gust start, s.
    pub gust_t_s: Option<f64>,
    /// Payload mass, kg.
    pub payload_kg: Option<f64>,
    /// Payload time, s.
    pub payload_t_s: Option<f64>,
    /// Faulty rotor.
    pub fault_rotor: Option<usize>,
    /// Its remaining efficiency.
    pub fault_efficiency: Option<f64>,
    /// Fault time, s.
    pub fault_t_s: Option<f64>,
    /// Altitude sensor noise, m.
    pub noise_m: Option<f64>,
    /// Plant mass factor.
    pub mass_factor: Option<f64>,
    /// Turbulence seed.
    pub wind_seed: u64,
}

/// Statistics of one controller over a campaign.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerSummary {
    /// Controller.
    pub controller: String,
    /// Flights.
    pub runs: usize,
    /// Flights that crashed.
    pub crashes: usize,
    /// Mean RMSE of the flights that did not crash, m.
    pub rmse_mean_m: f64,
    /// Median RMSE, m.
    pub rmse_median_m: f64,
    /// 95th percentile RMSE (nearest rank), m.
    pub rmse_p95_m: f64,
    /// Worst RMSE, m.
    pub rmse_worst_m: f64,
    /// Worst |e| of any flight, m.
    pub max_abs_error_worst_m: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Schema version.
    pub version: u32,
    /// Runs summarised.
    pub runs: usize,
    /// Per controller.
    pub controllers: Vec<ControllerSummary>,
}

/// SplitMix64: the per-run seed from the campaign seed and the run index.
pub fn run_seed(seed: u64, run: usize) -> u64 {
    let mut z = seed ^ (run as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn invalid(file: &Path, what: String) -> LabError {
    LabError::Invalid(format!("{}: {what}", file.display()))
}

fn check_pair(file: &Path, key: &str, r: [f64; 2], lo: f64, hi: f64) -> Result<(), LabError> {
    if r.iter().all(|v| v.is_finite() && *v >= lo && *v <= hi) && r[0] <= r[1] {
        Ok(())
    } else {
        Err(invalid(
            file,
            format!(
                "{key} should be [lo, hi] with {} ≤ lo ≤ hi ≤ {}, but is [{}, {}]",
                short(lo),
                short(hi),
                short(r[0]),
                short(r[1])
            ),
        ))
    }
}

/// A parsed and validated campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    file: CampaignFile,
    path: PathBuf,
    /// SHA-256 of the campaign (or base scenario) file's bytes, hex.
    sha256: String,
    /// The base scenario and its file (relative paths inside it resolve
    /// against that file's folder, not the campaign's).
    base: Option<BaseScenario>,
}

impl Campaign {
    /// Parse and validate (every draw's ranges, the base scenario if any).
    pub fn load(path: &Path) -> Result<Self, LabError> {
        let text = read_capped(path, MAX_CONFIG_BYTES)?;
        let sha256 = sha256_hex(text.as_bytes());
        let f: CampaignFile = toml::from_str(&text).map_err(|e| {
            let what = if ScenarioFile::parse_str(&text, path).is_ok() {
                format!(
                    "this is a scenario file, not a campaign: use `hexafly run {0}`, or `hexafly campaign run --scenario {0}` for seeded runs of it",
                    path.display()
                )
            } else {
                e.to_string()
            };
            LabError::File { file: path.to_path_buf(), what }
        })?;
        if f.scenario.is_some() {
            // The draws (and the duration) come from the base scenario then:
            // any of them written beside it would be silently ignored.
            let keys: toml::Table =
                toml::from_str(&text).map_err(|e| LabError::File { file: path.to_path_buf(), what: e.to_string() })?;
            let ignored: Vec<&str> = keys
                .keys()
                .map(String::as_str)
                .filter(|k| !matches!(*k, "runs" | "seed" | "scenario" | "controllers"))
                .collect();
            if !ignored.is_empty() {
                return Err(invalid(
                    path,
                    format!(
                        "`scenario` flies a fixed scenario; {} would be ignored beside it (remove them, or remove `scenario` to draw)",
                        ignored.join(", ")
                    ),
                ));
            }
        }
        if f.runs == 0 || f.runs > MAX_RUNS {
            return Err(invalid(path, format!("runs should be in [1, {MAX_RUNS}], but is {}", f.runs)));
        }
        if !(f.duration > 0.0 && f.duration <= 3600.0) {
            return Err(invalid(path, format!("duration should be in (0, 3600], but is {}", short(f.duration))));
        }
        let lists = [("references", f.references.len()), ("wind", f.wind.len())];
        for (key, n) in lists.into_iter().chain(f.controllers.as_ref().map(|c| ("controllers", c.len()))) {
            if !(1..=MAX_CHOICES).contains(&n) {
                return Err(invalid(path, format!("{key} should hold 1 to {MAX_CHOICES} entries, but holds {n}")));
            }
        }
        if let Some(cs) = &f.controllers {
            for (i, c) in cs.iter().enumerate() {
                if cs[..i].contains(c) {
                    return Err(invalid(path, format!("controllers[{i}] names `{c}` a second time")));
                }
            }
        }
        for (i, r) in f.references.iter().enumerate() {
            if !PAPER_REFERENCES.contains(&r.as_str()) {
                return Err(invalid(
                    path,
                    format!("references[{i}] should be one of {}, but is `{r}`", PAPER_REFERENCES.join(", ")),
                ));
            }
        }
        if f.references.is_empty() || f.wind.is_empty() {
            return Err(invalid(path, "references and wind should each name at least one choice".into()));
        }
        for (key, p) in [
            ("gust_probability", f.gust_probability),
            ("payload_probability", f.payload_probability),
            ("fault_probability", f.fault_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(invalid(path, format!("{key} should be in [0, 1], but is {}", short(p))));
            }
        }
        check_pair(path, "mean_wind", f.mean_wind, 0.0, 30.0)?;
        check_pair(path, "gust_amplitude", f.gust_amplitude, 0.0, 20.0)?;
        check_pair(path, "payload_mass", f.payload_mass, 0.0, 10.0)?;
        check_pair(path, "fault_efficiency", f.fault_efficiency, 0.0, 1.0)?;
        check_pair(path, "event_time", f.event_time, 0.0, f.duration)?;
        check_pair(path, "sensor_noise", f.sensor_noise, 0.0, 1.0)?;
        check_pair(path, "mass_factor", f.mass_factor, 0.5, 2.0)?;
        let base = match &f.scenario {
            Some(s) => {
                let full = if s.is_absolute() { s.clone() } else { path.parent().unwrap_or(Path::new(".")).join(s) };
                Some(BaseScenario::load(&full)?)
            }
            None => None,
        };
        if let Some(cs) = &f.controllers {
            for (i, c) in cs.iter().enumerate() {
                if let Err(allowed) = c.parse::<ControllerKind>() {
                    return Err(invalid(path, format!("controllers[{i}] {allowed}, but is `{c}`")));
                }
            }
        }
        let sha256 = match &base {
            Some(b) => {
                let mut files = vec![b.file.source.clone()];
                files.extend(b.file.inputs());
                inputs_sha256(&text, &files)?
            }
            None => sha256,
        };
        Ok(Self { file: f, path: path.to_path_buf(), sha256, base })
    }

    /// A campaign that flies scenario file `scenario` `runs` times with fresh
    /// turbulence and sensor seeds.
    pub fn from_scenario(scenario: &Path, runs: usize, seed: u64) -> Result<Self, LabError> {
        let base = BaseScenario::load(scenario)?;
        if runs > 1 && !Scenario::try_from(base.file.clone())?.is_random() {
            eprintln!(
                "note: {} has no turbulence and no sensor noise or dropouts, so its {runs} runs fly the same flight; the seeds vary only those",
                scenario.display()
            );
        }
        let sha256 = inputs_sha256(&read_capped(scenario, MAX_CONFIG_BYTES)?, &base.file.inputs())?;
        let mut file: CampaignFile = toml::from_str("").expect("empty campaign parses");
        file.runs = runs.max(1);
        file.seed = seed;
        file.scenario = Some(scenario.to_path_buf());
        Ok(Self { file, path: scenario.to_path_buf(), sha256, base: Some(base) })
    }

    /// SHA-256 of the campaign file (or, with `--scenario`, the scenario
    /// file) as read, hex.
    pub fn sha256(&self) -> &str {
        &self.sha256
    }

    /// The identity of the results `opts` gives: this file, the seed, the
    /// runs, the shard and the tool version.
    pub fn identity(&self, opts: &Options) -> ShardId {
        let (shard, shards) = opts.shard.unwrap_or((0, 1));
        ShardId {
            campaign_sha256: self.sha256.clone(),
            seed: opts.seed.unwrap_or(self.file.seed),
            runs: opts.runs.unwrap_or(self.file.runs),
            shard,
            shards,
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    /// The scenario of run `i` (drawn from the run's own stream) and its
    /// `runs.csv` row with the draw filled in (controller and results empty).
    pub fn draw(&self, seed: u64, run: usize) -> Result<(Scenario, RunRecord), LabError> {
        let mut rng = ChaCha8Rng::seed_from_u64(run_seed(seed, run));
        let f = &self.file;
        if let Some(base) = &self.base {
            let mut file = base.file.clone();
            file.wind.seed = rng.gen();
            file.sensors.seed = rng.gen();
            if let Some(c) = &f.controllers {
                let base =
                    file.controllers.clone().unwrap_or(crate::experiment::scenario::ControllersSpec::List(Vec::new()));
                file.controllers = Some(base.select(c));
            }
            let words = format!("{} seed {}", base.name, file.wind.seed);
            let draw = RunRecord { run, scenario: words, wind_seed: file.wind.seed, ..RunRecord::default() };
            let mut scn = Scenario::try_from(file)?;
            scn.name = base.name.clone();
            return Ok((scn, draw));
        }
        fn pick<T: Clone>(rng: &mut ChaCha8Rng, v: &[T]) -> T {
            v[rng.gen_range(0..v.len())].clone()
        }
        let uni = |rng: &mut ChaCha8Rng, r: [f64; 2]| if r[1] > r[0] { rng.gen_range(r[0]..=r[1]) } else { r[0] };
        let reference = pick(&mut rng, &f.references);
        let wind = pick(&mut rng, &f.wind);
        let mean = uni(&mut rng, f.mean_wind);
        let heading: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let mut words = vec![reference.clone(), format!("wind {wind}")];
        let mut d = RunRecord {
            run,
            reference: Some(reference.clone()),
            turbulence: Some(wind.to_string()),
            mean_wind_mps: Some(mean),
            ..RunRecord::default()
        };
        let mut gusts = Vec::new();
        if rng.gen::<f64>() < f.gust_probability {
            let amp = uni(&mut rng, f.gust_amplitude);
            let axis = if rng.gen::<bool>() { "up" } else { "down" };
            let t0 = uni(&mut rng, f.event_time);
            words.push(format!("gust {axis} {amp:.2} m/s at {t0:.1} s"));
            (d.gust_mps, d.gust_t_s) = (Some(if axis == "up" { amp } else { -amp }), Some(t0));
            gusts.push(GustSpec {
                t0,
                length: 1.0,
                amplitude: amp,
                axis: if axis == "up" { GustAxis::Up } else { GustAxis::Down },
            });
        }
        let mut payload = None;
        if rng.gen::<f64>() < f.payload_probability {
            let (m, t) = (uni(&mut rng, f.payload_mass), uni(&mut rng, f.event_time));
            words.push(format!("payload {m:.2} kg at {t:.1} s"));
            (d.payload_kg, d.payload_t_s) = (Some(m), Some(t));
            payload = Some(PayloadSpec { time: t, mass: m, offset: [0.0; 3] });
        }
        let mut faults = Vec::new();
        if rng.gen::<f64>() < f.fault_probability {
            let (rotor, eff, t) = (rng.gen_range(0..6), uni(&mut rng, f.fault_efficiency), uni(&mut rng, f.event_time));
            words.push(format!("rotor {rotor} at {:.0} % from {t:.1} s", eff * 100.0));
            (d.fault_rotor, d.fault_efficiency, d.fault_t_s) = (Some(rotor), Some(eff), Some(t));
            faults.push(FaultSpec { time: t, rotor, efficiency: Some(eff), stuck: None });
        }
        let noise = uni(&mut rng, f.sensor_noise);
        let mass = uni(&mut rng, f.mass_factor);
        if noise > 0.0 {
            words.push(format!("noise {noise:.3} m"));
            d.noise_m = Some(noise);
        }
        if mass != 1.0 {
            words.push(format!("mass ×{mass:.3}"));
            d.mass_factor = Some(mass);
        }
        let reference = match reference.as_str() {
            "constant" => ReferenceSpec::Constant { level: 1.0 },
            "step" => ReferenceSpec::Steps { steps: vec![[0.0, 1.0], [5.0, 2.0]] },
            "sine" => ReferenceSpec::Sine(Wave { amplitude: 2.0, freq: 0.1 }),
            _ => ReferenceSpec::Triangle(Wave { amplitude: 2.0, freq: 0.1 }),
        };
        let mut file: ScenarioFile =
            toml::from_str("[reference]\nkind = \"constant\"\nlevel = 1.0\n").expect("minimal scenario parses");
        file.name = Some(format!("run-{run}"));
        file.duration = f.duration;
        file.controllers = f.controllers.clone().map(crate::experiment::scenario::ControllersSpec::List);
        file.reference = reference;
        file.wind.turbulence = wind;
        file.wind.mean = [mean * heading.cos(), mean * heading.sin(), 0.0];
        file.wind.seed = rng.gen();
        file.gust = gusts;
        file.payload = payload.map(crate::experiment::scenario::PayloadEvents::One);
        file.fault = faults;
        file.sensors.altitude.noise = noise;
        file.sensors.seed = rng.gen();
        file.uncertainty.mass = mass;
        d.wind_seed = file.wind.seed;
        d.scenario = words.join("; ");
        file.source = self.path.clone();
        let scn = Scenario::try_from(file)?;
        Ok((scn, d))
    }

    /// Fly the campaign (or one shard) and return the records in run order.
    pub fn fly(&self, opts: &Options) -> Result<Vec<RunRecord>, LabError> {
        let runs = opts.runs.unwrap_or(self.file.runs);
        if !(1..=MAX_RUNS).contains(&runs) {
            return Err(LabError::Invalid(format!("--runs should be in [1, {MAX_RUNS}], but is {runs}")));
        }
        if let Some(j) = opts.jobs {
            if !(1..=MAX_JOBS).contains(&j) {
                return Err(LabError::Invalid(format!("--jobs should be in [1, {MAX_JOBS}], but is {j}")));
            }
        }
        let seed = opts.seed.unwrap_or(self.file.seed);
        let (k, n) = opts.shard.unwrap_or((0, 1));
        if k >= runs {
            return Err(LabError::Invalid(format!(
                "--shard {k}/{n}: shard {k} holds no runs (runs {runs}); K should be below the number of runs"
            )));
        }
        if n > runs {
            // Some shard would hold no runs and the campaign could never be merged.
            return Err(LabError::Invalid(format!(
                "--shard {k}/{n}: N should be at most the number of runs ({runs}), or some shards hold no runs"
            )));
        }
        let mine: Vec<usize> = (0..runs).filter(|i| i % n == k).collect();
        let bar = if opts.progress {
            indicatif::ProgressBar::new(mine.len() as u64)
        } else {
            indicatif::ProgressBar::hidden()
        };
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} (eta {eta})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        let work = || -> Result<Vec<Vec<RunRecord>>, LabError> {
            mine.par_iter()
                .map(|&i| {
                    let (scn, draw) = self.draw(seed, i)?;
                    let rows = fly_scenario(&scn)?;
                    bar.inc(1);
                    Ok(rows
                        .into_iter()
                        .map(|(r, _)| RunRecord {
                            controller: r.controller,
                            status: r.status,
                            rmse_m: r.rmse_m,
                            max_abs_error_m: r.max_abs_error_m,
                            ..draw.clone()
                        })
                        .collect())
                })
                .collect()
        };
        let result = match opts.jobs {
            Some(j) => rayon::ThreadPoolBuilder::new()
                .num_threads(j)
                .build()
                .map_err(|e| LabError::Invalid(format!("cannot start {j} threads: {e}")))?
                .install(work),
            None => work(),
        };
        bar.finish_and_clear();
        Ok(result?.into_iter().flatten().collect())
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// Summarise records per controller (in order of first appearance).
pub fn summarise(records: &[RunRecord]) -> Summary {
    let mut names: Vec<String> = Vec::new();
    for r in records {
        if !names.contains(&r.controller) {
            names.push(r.controller.clone());
        }
    }
    let mut runs: Vec<usize> = records.iter().map(|r| r.run).collect();
    runs.sort_unstable();
    runs.dedup();
    let controllers = names
        .iter()
        .map(|name| {
            let mine: Vec<&RunRecord> = records.iter().filter(|r| &r.controller == name).collect();
            let crashes = mine.iter().filter(|r| r.status != crate::common::FlightStatus::Ok).count();
            let mut rmse: Vec<f64> =
                mine.iter().filter(|r| r.status == crate::common::FlightStatus::Ok).map(|r| r.rmse_m).collect();
            rmse.sort_by(f64::total_cmp);
            let mean = if rmse.is_empty() { f64::NAN } else { rmse.iter().sum::<f64>() / rmse.len() as f64 };
            ControllerSummary {
                controller: name.clone(),
                runs: mine.len(),
                crashes,
                rmse_mean_m: mean,
                rmse_median_m: percentile(&rmse, 0.5),
                rmse_p95_m: percentile(&rmse, 0.95),
                rmse_worst_m: rmse.last().copied().unwrap_or(f64::NAN),
                max_abs_error_worst_m: mine.iter().map(|r| r.max_abs_error_m).fold(0.0, f64::max),
            }
        })
        .collect();
    Summary { version: 2, runs: runs.len(), controllers }
}

/// The summary as a Markdown table (`summary.md`, and what the command
/// prints).
pub fn format_summary(s: &Summary) -> String {
    let mut out = String::from(
        "| controller | runs | crashes | RMSE mean (m) | RMSE median (m) | RMSE p95 (m) | RMSE worst (m) | worst \\|e\\| (m) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for c in &s.controllers {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3} |",
            c.controller,
            c.runs,
            c.crashes,
            c.rmse_mean_m,
            c.rmse_median_m,
            c.rmse_p95_m,
            c.rmse_worst_m,
            c.max_abs_error_worst_m
        );
    }
    out
}

/// Write `runs.csv`, `summary.json`, `summary.md` and the identity
/// `shard.json` into `out` (all or nothing).
pub fn write(out: &Path, records: &[RunRecord], id: &ShardId) -> Result<Summary, LabError> {
    let werr = |p: &Path, e: std::io::Error| LabError::Write { path: p.to_path_buf(), source: e };
    let stage = crate::output::Staged::begin(out)?;
    let out = stage.dir();
    let path = out.join("runs.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| werr(&path, e.into()))?;
    for r in records {
        w.serialize(r).map_err(|e| werr(&path, e.into()))?;
    }
    w.flush().map_err(|e| werr(&path, e))?;
    let s = summarise(records);
    let json = serde_json::to_string_pretty(&s).expect("summary serialises");
    let ident = serde_json::to_string_pretty(id).expect("identity serialises");
    for (name, text) in [("summary.json", json), ("summary.md", format_summary(&s)), (SHARD_FILE, ident)] {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|e| werr(&path, e))?;
    }
    stage.commit()?;
    Ok(s)
}

/// The rows of one shard must be its runs (`run % shards == shard`, below
/// `runs`), each of them, with the same controllers in the same order.
fn check_shard_rows(path: &Path, id: &ShardId, rows: &[RunRecord]) -> Result<(), LabError> {
    let bad = |line: usize, what: String| LabError::Data {
        file: path.to_path_buf(),
        line: line as u64 + 2,
        column: "1 (run)".into(),
        what,
    };
    let mut by_run: std::collections::BTreeMap<usize, Vec<&str>> = std::collections::BTreeMap::new();
    for (i, r) in rows.iter().enumerate() {
        if r.run >= id.runs || r.run % id.shards != id.shard {
            return Err(bad(
                i,
                format!("run {} is not one of shard {} of {} (runs {})", r.run, id.shard, id.shards, id.runs),
            ));
        }
        by_run.entry(r.run).or_default().push(&r.controller);
    }
    let expected: Vec<usize> = (0..id.runs).filter(|i| i % id.shards == id.shard).collect();
    if let Some(m) = expected.iter().find(|k| !by_run.contains_key(k)) {
        return Err(LabError::File {
            file: path.to_path_buf(),
            what: format!("run {m} of shard {} is missing", id.shard),
        });
    }
    let first = by_run.values().next().cloned().unwrap_or_default();
    if let Some((run, c)) = by_run.iter().find(|(_, c)| **c != first) {
        return Err(LabError::File {
            file: path.to_path_buf(),
            what: format!("run {run} has the controllers {} where the others have {}", c.join(", "), first.join(", ")),
        });
    }
    Ok(())
}

/// Read `runs.csv` of each shard folder and merge them in run order, with
/// the identity of the whole campaign. Refused, naming the folder and the
/// reason: an incomplete folder, shards of different campaigns (file,
/// seed, runs, shard count or version), a shard given twice, missing shards
/// (named).
pub fn merge(dirs: &[PathBuf]) -> Result<(Vec<RunRecord>, ShardId), LabError> {
    let ids: Vec<ShardId> = dirs.iter().map(|d| read_shard(d)).collect::<Result<_, _>>()?;
    let first =
        ids.first().ok_or_else(|| LabError::Invalid("campaign merge needs at least one shard folder".into()))?;
    let mut seen: Vec<Option<&Path>> = vec![None; first.shards];
    for (d, id) in dirs.iter().zip(&ids) {
        let same = |a: &ShardId| (a.campaign_sha256.clone(), a.seed, a.runs, a.shards, a.version.clone());
        if same(id) != same(first) {
            return Err(LabError::Invalid(format!(
                "{} is from another campaign than {}: {} seed {} runs {} shards {} version {} against {} seed {} runs {} shards {} version {}",
                d.display(),
                dirs[0].display(),
                &id.campaign_sha256[..12.min(id.campaign_sha256.len())],
                id.seed,
                id.runs,
                id.shards,
                id.version,
                &first.campaign_sha256[..12.min(first.campaign_sha256.len())],
                first.seed,
                first.runs,
                first.shards,
                first.version
            )));
        }
        if id.shard >= id.shards {
            return Err(LabError::File {
                file: d.join(SHARD_FILE),
                what: format!("shard {} of {}", id.shard, id.shards),
            });
        }
        if let Some(other) = seen[id.shard] {
            return Err(LabError::Invalid(format!(
                "{} and {} are both shard {} of {}",
                other.display(),
                d.display(),
                id.shard,
                id.shards
            )));
        }
        seen[id.shard] = Some(d);
    }
    let missing: Vec<String> = (0..first.shards).filter(|&k| seen[k].is_none()).map(|k| k.to_string()).collect();
    if !missing.is_empty() {
        return Err(LabError::Invalid(format!(
            "missing shard{} {} of {} (campaign {})",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            first.shards,
            &first.campaign_sha256[..12.min(first.campaign_sha256.len())]
        )));
    }
    let whole = ShardId { shard: 0, shards: 1, ..first.clone() };
    let mut all = Vec::new();
    for (d, id) in dirs.iter().zip(&ids) {
        let from = all.len();
        let path = d.join("runs.csv");
        let mut r = csv::Reader::from_path(&path)
            .map_err(|e| LabError::File { file: path.clone(), what: format!("cannot read: {e}") })?;
        let header = r.headers().cloned().unwrap_or_default();
        for (i, rec) in r.deserialize::<RunRecord>().enumerate() {
            all.push(rec.map_err(|e| {
                let line = e.position().map_or(i as u64 + 2, |p| p.line());
                let column = match e.kind() {
                    csv::ErrorKind::Deserialize { err, .. } => err
                        .field()
                        .map_or("—".into(), |f| format!("{} ({})", f + 1, header.get(f as usize).unwrap_or("?"))),
                    _ => "—".into(),
                };
                LabError::Data { file: path.clone(), line, column, what: e.to_string() }
            })?);
        }
        check_shard_rows(&path, id, &all[from..])?;
        // Rows that pass every check may still have been edited (a result,
        // a status, a controller's name): the folder's manifest holds the
        // SHA-256 of each file as the shard wrote it.
        for name in ["runs.csv", SHARD_FILE] {
            if !crate::output::written_by_hexafly(d, name) {
                return Err(LabError::File {
                    file: d.join(name),
                    what: format!(
                        "is not as `campaign run` wrote it: {} does not list it with this SHA-256 (edited, damaged, or copied without {}); fly the shard again",
                        crate::output::MANIFEST,
                        crate::output::MANIFEST
                    ),
                });
            }
        }
    }
    // Stable: within a run the controllers keep their order.
    all.sort_by_key(|r| r.run);
    Ok((all, whole))
}
