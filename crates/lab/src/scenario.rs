//! Scenario files (`hexafly run`): one TOML file with the reference, plant
//! overrides and uncertainty, wind, gusts, payload, rotor faults, sensors,
//! controllers, duration and rates. Parsed and validated once: an unknown
//! key, a wrong type, an out-of-range value or a missing file is an error
//! that names the key and the allowed range.

use crate::error::{read_capped, short, LabError, MAX_CONFIG_BYTES, MAX_TABLE_BYTES};
use crate::flight::{Environment, FlightConfig};
use crate::reference::Reference;
use hexafly_control::Measurement;
use hexafly_sim::{
    AttitudeParams, ChannelModel, Dryden, Gust, PlantParams, RotorFault, Sensors, Turbulence, Vehicle, VehicleParams,
};
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The file as written (unchecked).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name used for output files (default: the file stem).
    pub name: Option<String>,
    /// Flight duration, s (default 20).
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Controllers to fly (default: the four of the paper's table): a list
    /// of names, or a `[controllers.<name>]` table per controller holding
    /// its settings over its defaults (an empty table: the defaults).
    pub controllers: Option<ControllersSpec>,
    /// The hover collective every controller is told, in [0, 1] (default:
    /// the designed vehicle's exact hover collective). A wrong value makes
    /// the flight model-free: each controller has to find the trim itself.
    pub feed_forward: Option<f64>,
    /// Rates and start.
    #[serde(default)]
    pub rates: Rates,
    /// The altitude reference.
    pub reference: ReferenceSpec,
    /// Plant parameters the controllers are designed for (the defaults of `docs/plant.md`).
    #[serde(default)]
    pub plant: PlantParams,
    /// Attitude-loop gains.
    #[serde(default)]
    pub attitude: AttitudeParams,
    /// Factors by which the flown plant differs from `plant`.
    #[serde(default)]
    pub uncertainty: Uncertainty,
    /// Mean wind and turbulence.
    #[serde(default)]
    pub wind: WindSpec,
    /// Discrete gusts.
    #[serde(default)]
    pub gust: Vec<GustSpec>,
    /// Payload changes: one `[payload]` table, or `[[payload]]` entries in
    /// time order (each sets the payload carried from then on; mass 0 drops it).
    pub payload: Option<PayloadEvents>,
    /// Rotor faults.
    #[serde(default)]
    pub fault: Vec<FaultSpec>,
    /// Sensor models.
    #[serde(default)]
    pub sensors: SensorSpec,
    /// Settings of the `constant` controller.
    #[serde(default)]
    pub constant: ConstantSpec,
}

/// `controllers = [...]` or `[controllers.<name>]` tables.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum ControllersSpec {
    /// Names, each with its defaults.
    List(Vec<String>),
    /// Name → settings, in file order.
    Tables(toml::Table),
}

impl ControllersSpec {
    /// The controllers `names`, in that order, each keeping the settings
    /// table it has here (a campaign's `controllers` over a base scenario).
    pub fn select(&self, names: &[String]) -> ControllersSpec {
        match self {
            ControllersSpec::List(_) => ControllersSpec::List(names.to_vec()),
            ControllersSpec::Tables(t) => ControllersSpec::Tables(
                names
                    .iter()
                    .map(|n| (n.clone(), t.get(n).cloned().unwrap_or_else(|| toml::Value::Table(toml::Table::new()))))
                    .collect(),
            ),
        }
    }
}

fn default_duration() -> f64 {
    20.0
}

/// `[rates]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rates {
    /// Plant RK4 rate, Hz (default 1000).
    pub plant_hz: f64,
    /// Controller rate, Hz (default 100).
    pub control_hz: f64,
    /// Start altitude above the ground, m (default 10).
    pub start_altitude: f64,
}

impl Default for Rates {
    fn default() -> Self {
        Self { plant_hz: 1000.0, control_hz: 100.0, start_altitude: 10.0 }
    }
}

/// `[reference]`, selected by `kind`.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// `kind = "constant"`, `level`.
    Constant {
        /// Level, m.
        level: f64,
    },
    /// `kind = "steps"`, `steps = [[t, level], ...]`.
    Steps {
        /// `(time, level)` pairs.
        steps: Vec<[f64; 2]>,
    },
    /// `kind = "sine"`.
    Sine {
        /// Amplitude, m.
        amplitude: f64,
        /// Frequency, Hz.
        freq: f64,
    },
    /// `kind = "triangle"`.
    Triangle {
        /// Amplitude, m.
        amplitude: f64,
        /// Frequency, Hz.
        freq: f64,
    },
    /// `kind = "square"`.
    Square {
        /// Amplitude, m.
        amplitude: f64,
        /// Frequency, Hz.
        freq: f64,
    },
    /// `kind = "chirp"`.
    Chirp {
        /// Amplitude, m.
        amplitude: f64,
        /// Start frequency, Hz.
        f0: f64,
        /// End frequency, Hz.
        f1: f64,
        /// Sweep length, s.
        sweep: f64,
    },
    /// `kind = "csv"`, `file` of `t,h` rows (relative to the scenario file).
    Csv {
        /// The file.
        file: PathBuf,
    },
    /// `kind = "mission"`, `[[reference.segment]]` entries: each a straight
    /// line from the previous level to its `level` by `until`, with an
    /// optional sine on top.
    Mission {
        /// The segments, in time order.
        segment: Vec<SegmentSpec>,
    },
}

/// `[[reference.segment]]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// End of the segment, s.
    pub until: f64,
    /// Level at its end, m.
    pub level: f64,
    /// Amplitude of a sine over the segment, m (default 0).
    #[serde(default)]
    pub sine_amplitude: f64,
    /// Frequency of that sine, Hz (default 0).
    #[serde(default)]
    pub sine_freq: f64,
}

/// `[payload]` or `[[payload]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum PayloadEvents {
    /// One payload step.
    One(PayloadSpec),
    /// Payload changes in time order.
    Many(Vec<PayloadSpec>),
}

impl PayloadEvents {
    /// The changes in file order.
    pub fn list(&self) -> &[PayloadSpec] {
        match self {
            PayloadEvents::One(p) => std::slice::from_ref(p),
            PayloadEvents::Many(v) => v,
        }
    }
}

/// `[uncertainty]`: the flown plant's mass, inertia and rotor lift slope and
/// profile drag are the designed ones times these factors.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Uncertainty {
    /// Mass factor.
    pub mass: f64,
    /// Inertia factor.
    pub inertia: f64,
    /// Rotor coefficient factor (lift slope and C_D0).
    pub rotor: f64,
}

impl Default for Uncertainty {
    fn default() -> Self {
        Self { mass: 1.0, inertia: 1.0, rotor: 1.0 }
    }
}

/// `[wind]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindSpec {
    /// `none`, `light`, `moderate` or `severe`.
    pub turbulence: String,
    /// Explicit W20 (wind at 20 ft), m/s; overrides `turbulence`.
    pub w20: Option<f64>,
    /// Mean wind in earth axes (north, east, down), m/s.
    pub mean: [f64; 3],
    /// Seed of the turbulence.
    pub seed: u64,
}

impl Default for WindSpec {
    fn default() -> Self {
        Self { turbulence: "none".into(), w20: None, mean: [0.0; 3], seed: 1 }
    }
}

/// `[[gust]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GustSpec {
    /// Start, s.
    pub t0: f64,
    /// Length, s (default 1).
    #[serde(default = "one")]
    pub length: f64,
    /// Peak, m/s.
    pub amplitude: f64,
    /// `up`, `down`, `north`, `south`, `east` or `west` (default `up`).
    #[serde(default = "up")]
    pub axis: String,
}

fn one() -> f64 {
    1.0
}
fn up() -> String {
    "up".into()
}

/// `[payload]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// When it is attached, s.
    pub time: f64,
    /// Its mass, kg.
    pub mass: f64,
    /// Its position from the reference point (body axes), m.
    #[serde(default)]
    pub offset: [f64; 3],
}

/// `[[fault]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// When it happens, s.
    pub time: f64,
    /// Rotor index 0..=5 (0 front-right, clockwise seen from above).
    pub rotor: usize,
    /// Thrust efficiency left, 0..1 (0: rotor lost).
    pub efficiency: Option<f64>,
    /// Stuck speed, rad/s.
    pub stuck: Option<f64>,
}

/// `[sensors]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Altitude channel.
    pub altitude: ChannelModel,
    /// Vertical-speed channel.
    pub climb_rate: ChannelModel,
    /// Seed of the noise and dropouts.
    pub seed: u64,
}

impl Default for SensorSpec {
    fn default() -> Self {
        Self { altitude: ChannelModel::default(), climb_rate: ChannelModel::default(), seed: 2 }
    }
}

/// `[constant]`.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstantSpec {
    /// Collective of the `constant` controller (default: the hover collective).
    pub u: Option<f64>,
}

/// A validated scenario, ready to fly.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Name for output files.
    pub name: String,
    /// The file it came from.
    pub file: ScenarioFile,
    /// The reference.
    pub reference: Reference,
    /// Flight configuration.
    pub config: FlightConfig,
    /// The controllers to fly.
    pub controllers: Vec<String>,
    /// Their settings (same order).
    pub settings: Vec<crate::settings::Settings>,
    /// The vehicle the controllers are designed for.
    pub nominal: VehicleParams,
    /// The vehicle that flies (nominal × uncertainty).
    pub flown: VehicleParams,
    /// Turbulence level.
    pub turbulence: Turbulence,
}

struct Checker<'a> {
    file: &'a Path,
}

impl Checker<'_> {
    /// `v` in `[lo, hi]`.
    fn range(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), LabError> {
        self.within(key, v, lo, hi, false)
    }
    /// `v` in `(lo, hi]`.
    fn open(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), LabError> {
        self.within(key, v, lo, hi, true)
    }
    fn within(&self, key: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), LabError> {
        let above = if lo_open { v > lo } else { v >= lo };
        if v.is_finite() && above && v <= hi {
            return Ok(());
        }
        Err(LabError::Invalid(format!(
            "{}: {key} should be in {}{}, {}], but is {}",
            self.file.display(),
            if lo_open { '(' } else { '[' },
            short(lo),
            short(hi),
            short(v)
        )))
    }
    fn one_of(&self, key: &str, v: &str, allowed: &[&str]) -> Result<(), LabError> {
        if allowed.contains(&v) {
            Ok(())
        } else {
            Err(LabError::Invalid(format!(
                "{}: {key} should be one of {}, but is `{v}`",
                self.file.display(),
                allowed.join(", ")
            )))
        }
    }
}

/// Read `t,h` rows (header optional) from a CSV reference file.
pub fn load_table(path: &Path) -> Result<Vec<(f64, f64)>, LabError> {
    parse_table(&read_capped(path, MAX_TABLE_BYTES)?, path)
}

/// [`load_table`] on text already read; `path` names it in messages.
pub fn parse_table(text: &str, path: &Path) -> Result<Vec<(f64, f64)>, LabError> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i as u64 + 1;
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if line.trim().is_empty() {
            continue;
        }
        if cells.len() != 2 {
            return Err(LabError::Data {
                file: path.to_path_buf(),
                line: line_no,
                column: "1".into(),
                what: format!("expected two fields `t,h`, found {}", cells.len()),
            });
        }
        let numbers: Vec<Option<f64>> = cells.iter().map(|c| c.parse::<f64>().ok()).collect();
        // A header is a first row with a field that is no number at all;
        // `nan` or `inf` is a number, and refused below.
        if i == 0 && numbers.iter().any(Option::is_none) {
            continue;
        }
        let parsed: Vec<Option<f64>> = numbers.iter().map(|v| v.filter(|v| v.is_finite())).collect();
        match (parsed[0], parsed[1]) {
            (Some(t), Some(h)) => {
                for (col, v, lo, hi) in [("1 (t)", t, 0.0, MAX_TABLE_TIME), ("2 (h)", h, -MAX_ALTITUDE, MAX_ALTITUDE)] {
                    if !(lo..=hi).contains(&v) {
                        return Err(LabError::Data {
                            file: path.to_path_buf(),
                            line: line_no,
                            column: col.into(),
                            what: format!("should be in [{}, {}], but is {}", short(lo), short(hi), short(v)),
                        });
                    }
                }
                if let Some(&(tp, _)) = out.last() {
                    if t <= tp {
                        return Err(LabError::Data {
                            file: path.to_path_buf(),
                            line: line_no,
                            column: "1 (t)".into(),
                            what: format!("times must increase, but {t} follows {tp}"),
                        });
                    }
                }
                out.push((t, h));
            }
            (a, _) => {
                return Err(LabError::Data {
                    file: path.to_path_buf(),
                    line: line_no,
                    column: if a.is_none() { "1 (t)".into() } else { "2 (h)".into() },
                    what: "not a finite number".into(),
                })
            }
        }
    }
    if out.is_empty() {
        return Err(LabError::File { file: path.to_path_buf(), what: "holds no `t,h` rows".into() });
    }
    Ok(out)
}

/// Largest |altitude| of any reference, m (relative to the start).
pub const MAX_ALTITUDE: f64 = 1000.0;
/// Largest time in a reference table, s.
pub const MAX_TABLE_TIME: f64 = 1e6;
/// Most samples a scenario may record, summed over its controllers (each
/// sample is about 140 bytes, so about 280 MB).
pub const MAX_RECORDED_SAMPLES: f64 = 2e6;
/// Most rows of each list in a scenario file (`reference.steps`, `[[gust]]`,
/// `[[fault]]`).
pub const MAX_LIST: usize = 10_000;
/// Longest scenario name, bytes.
pub const MAX_NAME: usize = 64;

/// Check that `name` can be used as the start of a file name inside the
/// output folder: 1 to [`MAX_NAME`] characters from `A–Z a–z 0–9 . _ -`,
/// not starting with a dot (so no `..`, no separator, no absolute path).
pub fn check_name(file: &Path, key: &str, name: &str) -> Result<(), LabError> {
    let ok = !name.is_empty()
        && name.len() <= MAX_NAME
        && !name.starts_with('.')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok {
        Ok(())
    } else {
        Err(LabError::Invalid(format!(
            "{}: {key} should be 1 to {MAX_NAME} characters from A-Z a-z 0-9 . _ - (not starting with a dot), but is {:?}",
            file.display(),
            name.chars().take(80).collect::<String>()
        )))
    }
}

impl ScenarioFile {
    fn steps_len(&self) -> usize {
        match &self.reference {
            ReferenceSpec::Steps { steps } => steps.len(),
            ReferenceSpec::Mission { segment } => segment.len(),
            _ => 0,
        }
    }

    /// Parse a scenario file (unknown keys and wrong types are refused here).
    pub fn parse(path: &Path) -> Result<Self, LabError> {
        let text = read_capped(path, MAX_CONFIG_BYTES)?;
        Self::parse_str(&text, path)
    }

    /// Parse scenario text; `path` names it in messages.
    pub fn parse_str(text: &str, path: &Path) -> Result<Self, LabError> {
        toml::from_str(text).map_err(|e| {
            let campaign = toml::from_str::<crate::campaign::CampaignFile>(text).is_ok()
                && toml::from_str::<toml::Table>(text).is_ok_and(|t| !t.contains_key("reference"));
            let what = if campaign {
                format!("this is a campaign file, not a scenario: use `hexafly campaign {}`", path.display())
            } else {
                e.to_string()
            };
            LabError::File { file: path.to_path_buf(), what }
        })
    }

    /// Validate every value; `path` names the file in messages and is the
    /// base of relative file names.
    pub fn check(self, path: &Path) -> Result<Scenario, LabError> {
        let c = Checker { file: path };
        c.open("duration", self.duration, 0.0, 3600.0)?;
        if let Some(u) = self.feed_forward {
            c.range("feed_forward", u, 0.0, 1.0)?;
        }
        c.range("rates.plant_hz", self.rates.plant_hz, 100.0, 100_000.0)?;
        c.range("rates.control_hz", self.rates.control_hz, 1.0, self.rates.plant_hz)?;
        if self.plant.contact_on() {
            c.range("rates.start_altitude (0: on the landing gear)", self.rates.start_altitude, 0.0, 10_000.0)?;
            let gear = self.plant.ground.gear_height;
            let a = self.rates.start_altitude;
            if a > 0.0 && a < gear {
                return Err(LabError::Invalid(format!(
                    "{}: rates.start_altitude should be 0 (resting on the landing gear) or at least plant.ground.gear_height = {} m (the feet clear of the ground), but is {}",
                    path.display(),
                    short(gear),
                    short(a)
                )));
            }
        } else {
            c.open("rates.start_altitude (0 needs plant.ground.contact)", self.rates.start_altitude, 0.0, 10_000.0)?;
        }
        let per = self.rates.plant_hz / self.rates.control_hz;
        if (per - per.round()).abs() > 1e-9 * per {
            return Err(LabError::Invalid(format!(
                "{}: rates.control_hz should divide rates.plant_hz (a control period is a whole number of plant steps), but {} / {} = {}",
                path.display(),
                short(self.rates.plant_hz),
                short(self.rates.control_hz),
                short(per)
            )));
        }
        let samples = (self.duration * self.rates.control_hz).round();
        if samples < 2.0 {
            return Err(LabError::Invalid(format!(
                "{}: duration should hold at least two control periods (2 / rates.control_hz = {} s), but is {}",
                path.display(),
                short(2.0 / self.rates.control_hz),
                short(self.duration)
            )));
        }
        let payloads = self.payload.as_ref().map_or(0, |p| p.list().len());
        for (key, n) in [
            ("reference.steps", self.steps_len()),
            ("gust", self.gust.len()),
            ("fault", self.fault.len()),
            ("payload", payloads),
        ] {
            if n > MAX_LIST {
                return Err(LabError::Invalid(format!(
                    "{}: {key} should hold at most {MAX_LIST} entries, but holds {n}",
                    path.display()
                )));
            }
        }
        let reference = match &self.reference {
            ReferenceSpec::Constant { level } => {
                c.range("reference.level", *level, -1000.0, 1000.0)?;
                Reference::Constant { level: *level }
            }
            ReferenceSpec::Steps { steps } => {
                if steps.is_empty() {
                    return Err(LabError::Invalid(format!(
                        "{}: reference.steps should hold at least one [t, level] pair",
                        path.display()
                    )));
                }
                let mut prev: f64 = -1.0;
                for (i, s) in steps.iter().enumerate() {
                    c.range(&format!("reference.steps[{i}] time"), s[0], prev.max(0.0), self.duration)?;
                    c.range(&format!("reference.steps[{i}] level"), s[1], -1000.0, 1000.0)?;
                    prev = s[0];
                }
                Reference::Steps(steps.iter().map(|s| (s[0], s[1])).collect())
            }
            ReferenceSpec::Sine { amplitude, freq }
            | ReferenceSpec::Triangle { amplitude, freq }
            | ReferenceSpec::Square { amplitude, freq } => {
                c.range("reference.amplitude", *amplitude, -1000.0, 1000.0)?;
                c.open("reference.freq", *freq, 0.0, 10.0)?;
                let (amplitude, freq) = (*amplitude, *freq);
                match &self.reference {
                    ReferenceSpec::Sine { .. } => Reference::Sine { amplitude, freq },
                    ReferenceSpec::Triangle { .. } => Reference::Triangle { amplitude, freq },
                    _ => Reference::Square { amplitude, freq },
                }
            }
            ReferenceSpec::Chirp { amplitude, f0, f1, sweep } => {
                c.range("reference.amplitude", *amplitude, -1000.0, 1000.0)?;
                c.range("reference.f0", *f0, 0.0, 10.0)?;
                c.range("reference.f1", *f1, 0.0, 10.0)?;
                c.open("reference.sweep", *sweep, 0.0, 3600.0)?;
                Reference::Chirp { amplitude: *amplitude, f0: *f0, f1: *f1, duration: *sweep }
            }
            ReferenceSpec::Mission { segment } => {
                if segment.is_empty() {
                    return Err(LabError::Invalid(format!(
                        "{}: reference.segment should hold at least one segment",
                        path.display()
                    )));
                }
                let mut prev: f64 = 0.0;
                for (i, g) in segment.iter().enumerate() {
                    let lo = if i == 0 { 0.0 } else { prev };
                    c.open(&format!("reference.segment[{i}].until"), g.until, lo, 1e6)?;
                    c.range(&format!("reference.segment[{i}].level"), g.level, -1000.0, 1000.0)?;
                    c.range(&format!("reference.segment[{i}].sine_amplitude"), g.sine_amplitude, -1000.0, 1000.0)?;
                    c.range(&format!("reference.segment[{i}].sine_freq"), g.sine_freq, 0.0, 10.0)?;
                    prev = g.until;
                }
                Reference::Mission(
                    segment
                        .iter()
                        .map(|g| crate::reference::MissionSegment {
                            until: g.until,
                            level: g.level,
                            sine_amplitude: g.sine_amplitude,
                            sine_freq: g.sine_freq,
                        })
                        .collect(),
                )
            }
            ReferenceSpec::Csv { file } => {
                let full =
                    if file.is_absolute() { file.clone() } else { path.parent().unwrap_or(Path::new(".")).join(file) };
                Reference::Table(load_table(&full)?)
            }
        };
        let nominal_plant = self.plant.clone();
        let designed =
            nominal_plant.clone().check().map_err(|e| LabError::Invalid(format!("{}: plant.{e}", path.display())))?;
        // The feed-forward every controller is told must be a collective the designed vehicle has.
        let u_hover = designed.hover_collective(designed.params().mass);
        if self.feed_forward.is_none() && !(u_hover.is_finite() && u_hover < 1.0) {
            return Err(LabError::Invalid(format!(
                "{}: plant: the designed vehicle cannot hover: its weight m g = {:.2} N needs a hover collective of {:.3}, but its rotors give at most 6 T_max = {:.2} N at collective 1; lighten it (plant.mass) or give it stronger rotors",
                path.display(),
                designed.params().mass * designed.params().gravity,
                u_hover,
                6.0 * designed.t_max
            )));
        }
        self.attitude.check().map_err(|e| LabError::Invalid(format!("{}: attitude.{e}", path.display())))?;
        let u = &self.uncertainty;
        c.open("uncertainty.mass", u.mass, 0.0, 10.0)?;
        c.open("uncertainty.inertia", u.inertia, 0.0, 10.0)?;
        c.open("uncertainty.rotor", u.rotor, 0.0, 10.0)?;
        let mut flown = nominal_plant.clone();
        flown.mass *= u.mass;
        flown.slide_mass = flown.slide_mass.min(flown.mass * 0.99);
        flown.ix *= u.inertia;
        flown.iy *= u.inertia;
        flown.iz *= u.inertia;
        flown.ixz *= u.inertia;
        flown.lift_slope *= u.rotor;
        flown.cd0 *= u.rotor;
        flown
            .clone()
            .check()
            .map_err(|e| LabError::Invalid(format!("{}: uncertainty gives plant.{e}", path.display())))?;
        let w = &self.wind;
        c.one_of("wind.turbulence", &w.turbulence, &["none", "light", "moderate", "severe"])?;
        let turbulence = match w.w20 {
            Some(v) => {
                c.range("wind.w20", v, 0.0, 50.0)?;
                Turbulence::W20(v)
            }
            None => Turbulence::from_name(&w.turbulence).unwrap_or(Turbulence::None),
        };
        for (j, m) in w.mean.iter().enumerate() {
            c.range(&format!("wind.mean[{j}]"), *m, -50.0, 50.0)?;
        }
        for (i, g) in self.gust.iter().enumerate() {
            c.range(&format!("gust[{i}].t0"), g.t0, 0.0, self.duration)?;
            c.open(&format!("gust[{i}].length"), g.length, 0.0, 60.0)?;
            c.range(&format!("gust[{i}].amplitude"), g.amplitude, -30.0, 30.0)?;
            c.one_of(&format!("gust[{i}].axis"), &g.axis, &["up", "down", "north", "south", "east", "west"])?;
        }
        if let Some(events) = &self.payload {
            let many = matches!(events, PayloadEvents::Many(_));
            let mut prev = 0.0;
            for (i, p) in events.list().iter().enumerate() {
                let key = if many { format!("payload[{i}]") } else { "payload".to_string() };
                c.range(&format!("{key}.time"), p.time, prev, self.duration)?;
                c.range(&format!("{key}.mass"), p.mass, 0.0, 10.0 * self.plant.mass)?;
                for (j, o) in p.offset.iter().enumerate() {
                    c.range(&format!("{key}.offset[{j}]"), *o, -0.5, 0.5)?;
                }
                prev = p.time;
            }
        }
        for (i, f) in self.fault.iter().enumerate() {
            c.range(&format!("fault[{i}].time"), f.time, 0.0, self.duration)?;
            c.range(&format!("fault[{i}].rotor"), f.rotor as f64, 0.0, 5.0)?;
            if let Some(e) = f.efficiency {
                c.range(&format!("fault[{i}].efficiency"), e, 0.0, 1.0)?;
            }
            if let Some(s) = f.stuck {
                c.range(&format!("fault[{i}].stuck"), s, 0.0, self.plant.omega_max)?;
            }
            if f.efficiency.is_some() == f.stuck.is_some() {
                return Err(LabError::Invalid(format!(
                    "{}: fault[{i}] needs exactly one of `efficiency` (0..1) and `stuck` (rad/s)",
                    path.display()
                )));
            }
        }
        for (name, ch) in
            [("sensors.altitude", &self.sensors.altitude), ("sensors.climb_rate", &self.sensors.climb_rate)]
        {
            c.range(&format!("{name}.bias"), ch.bias, -100.0, 100.0)?;
            c.range(&format!("{name}.noise"), ch.noise, 0.0, 10.0)?;
            c.range(&format!("{name}.quantum"), ch.quantum, 0.0, 1.0)?;
            c.range(&format!("{name}.latency"), ch.latency as f64, 0.0, 100.0)?;
            c.range(&format!("{name}.dropout"), ch.dropout, 0.0, 1.0)?;
        }
        if let Some(u) = self.constant.u {
            c.range("constant.u", u, 0.0, 1.0)?;
        }
        let empty = toml::Table::new();
        let named: Vec<(String, &toml::Table)> = match &self.controllers {
            None => crate::reproduce::CONTROLLERS.iter().map(|s| (s.to_string(), &empty)).collect(),
            Some(ControllersSpec::List(list)) => list.iter().map(|n| (n.clone(), &empty)).collect(),
            Some(ControllersSpec::Tables(t)) => {
                let mut v = Vec::new();
                for (n, table) in t {
                    match table {
                        toml::Value::Table(tt) => v.push((n.clone(), tt)),
                        other => {
                            return Err(LabError::Invalid(format!(
                                "{}: controllers.{n} should be a table of settings, but is a {}",
                                path.display(),
                                other.type_str()
                            )))
                        }
                    }
                }
                v
            }
        };
        if named.is_empty() {
            return Err(LabError::Invalid(format!(
                "{}: controllers should name at least one controller",
                path.display()
            )));
        }
        let mut controllers = Vec::new();
        let mut settings = Vec::new();
        for (i, (name, table)) in named.iter().enumerate() {
            if let Err(allowed) = name.parse::<crate::kind::ControllerKind>() {
                return Err(LabError::Invalid(format!(
                    "{}: controllers[{i}] {allowed}, but is `{name}`",
                    path.display()
                )));
            }
            if controllers.contains(name) {
                return Err(LabError::Invalid(format!(
                    "{}: controllers[{i}] names `{name}` a second time",
                    path.display()
                )));
            }
            let mut s = crate::settings::Settings::parse(path, name, table)?;
            if let crate::settings::Settings::Constant(None) = s {
                s = crate::settings::Settings::Constant(self.constant.u);
            }
            controllers.push(name.clone());
            settings.push(s);
        }
        let total = samples * controllers.len() as f64;
        if total > MAX_RECORDED_SAMPLES {
            return Err(LabError::Invalid(format!(
                "{}: duration × rates.control_hz × controllers should be at most {} recorded samples (about 140 bytes each), but is {} × {} × {} = {}",
                path.display(),
                short(MAX_RECORDED_SAMPLES),
                short(self.duration),
                short(self.rates.control_hz),
                controllers.len(),
                short(total)
            )));
        }
        let (name, key) = match &self.name {
            Some(n) => (n.clone(), "name"),
            None => (
                path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scenario".into()),
                "name (from the file name; set `name` to override)",
            ),
        };
        check_name(path, key, &name)?;
        let config = FlightConfig {
            duration: self.duration,
            plant_dt: 1.0 / self.rates.plant_hz,
            control_dt: 1.0 / self.rates.control_hz,
            start_altitude: self.rates.start_altitude,
        };
        let nominal = VehicleParams { plant: nominal_plant, attitude: self.attitude.clone(), ..Default::default() };
        let flown = VehicleParams { plant: flown, attitude: self.attitude.clone(), ..Default::default() };
        Ok(Scenario { name, reference, config, controllers, settings, nominal, flown, turbulence, file: self })
    }
}

impl Scenario {
    /// Parse and validate a scenario file.
    pub fn load(path: &Path) -> Result<Self, LabError> {
        ScenarioFile::parse(path)?.check(path)
    }

    /// The hover feed-forward every controller gets: the file's
    /// `feed_forward`, or that of the designed (nominal) vehicle, not of the
    /// flown one.
    pub fn feed_forward(&self) -> f64 {
        if let Some(u) = self.file.feed_forward {
            return u;
        }
        Vehicle::new(self.nominal.clone(), self.config.start_altitude)
            .map(|v| v.nominal_hover_collective())
            .unwrap_or(0.5)
    }

    /// Whether `hexafly run` reports mission metrics: a `mission` reference,
    /// or a flown plant with a pack.
    pub fn is_mission(&self) -> bool {
        matches!(self.reference, Reference::Mission(_)) || self.flown.plant.battery_on()
    }

    /// What the scenario does to the vehicle, in time order: payload
    /// changes, rotor faults and gusts.
    pub fn events(&self) -> Vec<crate::mission::Event> {
        let f = &self.file;
        let mut ev = Vec::new();
        for p in f.payload.as_ref().map_or(&[][..], |p| p.list()) {
            let label = if p.mass > 0.0 { format!("payload {} kg", p.mass) } else { "payload dropped".to_string() };
            ev.push(crate::mission::Event { time_s: p.time, label });
        }
        for x in &f.fault {
            let label = match (x.efficiency, x.stuck) {
                (Some(e), _) => format!("rotor {} at {} %", x.rotor, 100.0 * e),
                (_, Some(w)) => format!("rotor {} stuck at {w} rad/s", x.rotor),
                _ => format!("rotor {} fault", x.rotor),
            };
            ev.push(crate::mission::Event { time_s: x.time, label });
        }
        for g in &f.gust {
            ev.push(crate::mission::Event { time_s: g.t0, label: format!("gust {} m/s {}", g.amplitude, g.axis) });
        }
        ev.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        ev
    }

    /// A fresh environment (the same random streams for every controller).
    pub fn environment(&self) -> ScenarioEnv {
        let f = &self.file;
        let dir = |axis: &str| match axis {
            "up" => Vector3::new(0.0, 0.0, -1.0),
            "down" => Vector3::new(0.0, 0.0, 1.0),
            "north" => Vector3::new(1.0, 0.0, 0.0),
            "south" => Vector3::new(-1.0, 0.0, 0.0),
            "east" => Vector3::new(0.0, 1.0, 0.0),
            _ => Vector3::new(0.0, -1.0, 0.0),
        };
        let mut faults: Vec<(f64, usize, RotorFault)> = f
            .fault
            .iter()
            .map(|x| (x.time, x.rotor, RotorFault { efficiency: x.efficiency.unwrap_or(1.0), stuck: x.stuck }))
            .collect();
        faults.sort_by(|a, b| a.0.total_cmp(&b.0));
        ScenarioEnv {
            dryden: Dryden::new(self.turbulence, f.wind.seed),
            mean: Vector3::from(f.wind.mean),
            gusts: f
                .gust
                .iter()
                .map(|g| Gust { t0: g.t0, length: g.length, amplitude: g.amplitude, direction: dir(&g.axis) })
                .collect(),
            payload: f
                .payload
                .as_ref()
                .map(|p| p.list().iter().map(|p| (p.time, p.mass, Vector3::from(p.offset))).collect())
                .unwrap_or_default(),
            next_payload: 0,
            faults,
            next_fault: 0,
            sensors: Sensors::new(f.sensors.altitude, f.sensors.climb_rate, f.sensors.seed),
            plant_dt: self.config.plant_dt,
            wind: Vector3::zeros(),
        }
    }
}

/// Wind, events and sensors of a scenario during one flight.
#[derive(Debug, Clone)]
pub struct ScenarioEnv {
    dryden: Dryden,
    mean: Vector3<f64>,
    gusts: Vec<Gust>,
    payload: Vec<(f64, f64, Vector3<f64>)>,
    next_payload: usize,
    faults: Vec<(f64, usize, RotorFault)>,
    next_fault: usize,
    sensors: Sensors,
    plant_dt: f64,
    wind: Vector3<f64>,
}

impl Environment for ScenarioEnv {
    fn before_step(&mut self, t: f64, vehicle: &mut Vehicle) -> Vector3<f64> {
        while self.next_payload < self.payload.len() && t >= self.payload[self.next_payload].0 {
            let (_, m, off) = self.payload[self.next_payload];
            let _ = vehicle.plant_mut().set_payload(m, off);
            self.next_payload += 1;
        }
        while self.next_fault < self.faults.len() && t >= self.faults[self.next_fault].0 {
            let (_, i, fault) = self.faults[self.next_fault];
            let _ = vehicle.plant_mut().set_fault(i, fault);
            self.next_fault += 1;
        }
        let s = vehicle.plant().state();
        let v_earth = hexafly_sim::quat::dcm_earth_to_body(&s.quat).transpose() * s.vel;
        // The forming filters use the airspeed relative to the mean wind
        // (the turbulence itself must not set its own time scale).
        let airspeed = (v_earth - self.mean).norm();
        let gust: Vector3<f64> = self.gusts.iter().map(|g| g.velocity(t)).sum();
        self.wind = self.mean + self.dryden.step(self.plant_dt, s.altitude(), airspeed) + gust;
        self.wind
    }

    fn measure(&mut self, _t: f64, h: f64, h_dot: f64) -> Measurement {
        let (h, h_dot) = self.sensors.read(h, h_dot);
        Measurement { h, h_dot }
    }
}

/// Fly every controller of a scenario (each with a fresh environment, so
/// all see the same wind and sensor noise) and return the rows and flights.
pub fn fly_scenario(scn: &Scenario) -> Result<Vec<(crate::reproduce::Row, crate::flight::Flight)>, LabError> {
    let mut out = Vec::new();
    fly_each(scn, |_, row, f| {
        out.push((row, f));
        Ok(())
    })?;
    Ok(out)
}

/// Fly every controller of a scenario in turn and hand each flight to
/// `visit` (name, metrics row, flight), so that a caller can write it and
/// let it go before the next one flies.
pub fn fly_each(
    scn: &Scenario,
    mut visit: impl FnMut(&str, crate::reproduce::Row, crate::flight::Flight) -> Result<(), LabError>,
) -> Result<(), LabError> {
    let u_ff = scn.feed_forward();
    for (name, settings) in scn.controllers.iter().zip(&scn.settings) {
        let mut c = settings.build(name, u_ff);
        let mut env = scn.environment();
        let f = crate::flight::fly(&scn.flown, &scn.config, &scn.reference, c.as_mut(), &mut env, &mut [])
            .map_err(|e| LabError::Invalid(format!("{}: the flight failed: {e}", scn.name)))?;
        visit(name, crate::reproduce::row(&scn.name, name, &scn.reference, &f, &scn.config), f)?;
    }
    Ok(())
}

/// `hexafly run`: validate (nothing is written if the file is bad), fly,
/// write the same kinds of files as `reproduce` into `out`.
pub fn run(path: &Path, out: &Path) -> Result<crate::reproduce::Table, LabError> {
    let final_out = out;
    let scn = Scenario::load(path)?;
    let stage = crate::output::Staged::begin(out)?;
    let out = stage.dir();
    // One flight in memory at a time: its CSV is written, its figures'
    // traces (decimated) and metrics kept.
    let (mut rows, mut traces, mut missions) = (Vec::new(), Vec::new(), Vec::new());
    let events = scn.events();
    fly_each(&scn, |name, row, f| {
        crate::reproduce::write_flight_csv(&out.join(format!("{}-{name}.csv", scn.name)), &f)?;
        traces.push(crate::reproduce::Traces::of(name, &f));
        if scn.is_mission() {
            missions.push(crate::mission::mission_row(&scn.name, name, &f, &events, scn.config.duration));
        }
        rows.push(row);
        Ok(())
    })?;
    crate::reproduce::write_figures(out, &scn.name, &scn.reference, &scn.config, &traces, &events)?;
    let table = crate::reproduce::Table {
        version: 1,
        settling_band: crate::reproduce::SETTLING_BAND,
        rows,
        ablation: None,
        learning: None,
        missions: scn.is_mission().then_some(missions),
    };
    let mut parameters = Vec::new();
    if let Ok(text) = std::fs::read_to_string(path) {
        parameters.push((format!("scenario file {}", path.display()), text));
    }
    parameters.push(("flight".to_string(), crate::reproduce::config_toml(&scn.config)));
    for (name, settings) in scn.controllers.iter().zip(&scn.settings) {
        parameters.push((format!("{name}, as flown"), settings.to_toml(name)));
    }
    let prov = crate::report::Provenance {
        command: format!("hexafly run {} --out {}", path.display(), final_out.display()),
        parameters,
    };
    crate::reproduce::write_tables(
        out,
        &table,
        std::slice::from_ref(&scn.name),
        &format!("hexafly run: {}", scn.name),
        &format!("Scenario file {}.", path.display()),
        &prov,
    )?;
    stage.commit()?;
    Ok(table)
}
