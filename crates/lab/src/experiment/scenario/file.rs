//! The scenario file as written: the serde schema of `hexafly run`'s TOML
//! (unknown keys and wrong types are refused when it is read).

use crate::common::{read_capped, LabError, MissionSegment, Wave, MAX_CONFIG_BYTES};
use hexafly_sim::{AttitudeParams, ChannelModel, PlantParams, Turbulence};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The file as written (unchecked).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// The file this was read from: names it in messages and is the base
    /// of relative file names (not a key of the file).
    #[serde(skip)]
    pub source: PathBuf,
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
    /// `kind = "sine"`, `amplitude`, `freq`.
    Sine(Wave),
    /// `kind = "triangle"`, `amplitude`, `freq`.
    Triangle(Wave),
    /// `kind = "square"`, `amplitude`, `freq`.
    Square(Wave),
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
        segment: Vec<MissionSegment>,
    },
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
    pub turbulence: TurbulenceLevel,
    /// Explicit W20 (wind at 20 ft), m/s; overrides `turbulence`.
    pub w20: Option<f64>,
    /// Mean wind in earth axes (north, east, down), m/s.
    pub mean: [f64; 3],
    /// Seed of the turbulence.
    pub seed: u64,
}

impl Default for WindSpec {
    fn default() -> Self {
        Self { turbulence: TurbulenceLevel::None, w20: None, mean: [0.0; 3], seed: 1 }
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
    #[serde(default)]
    pub axis: GustAxis,
}

/// `wind.turbulence`: the Dryden intensity of MIL-F-8785C by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TurbulenceLevel {
    /// No turbulence.
    #[default]
    None,
    /// W20 = 15 kt.
    Light,
    /// W20 = 30 kt.
    Moderate,
    /// W20 = 45 kt.
    Severe,
}

impl TurbulenceLevel {
    /// The plant's turbulence of this level.
    pub fn turbulence(self) -> Turbulence {
        match self {
            Self::None => Turbulence::None,
            Self::Light => Turbulence::Light,
            Self::Moderate => Turbulence::Moderate,
            Self::Severe => Turbulence::Severe,
        }
    }

    /// The spelling of the file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Light => "light",
            Self::Moderate => "moderate",
            Self::Severe => "severe",
        }
    }
}

impl core::fmt::Display for TurbulenceLevel {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `gust.axis`: the direction a gust blows towards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GustAxis {
    /// Upwards (−z in the earth frame, north-east-down).
    #[default]
    Up,
    /// Downwards.
    Down,
    /// North.
    North,
    /// South.
    South,
    /// East.
    East,
    /// West.
    West,
}

impl GustAxis {
    /// The unit vector in earth axes (north, east, down).
    pub fn direction(self) -> Vector3<f64> {
        match self {
            Self::Up => Vector3::new(0.0, 0.0, -1.0),
            Self::Down => Vector3::new(0.0, 0.0, 1.0),
            Self::North => Vector3::new(1.0, 0.0, 0.0),
            Self::South => Vector3::new(-1.0, 0.0, 0.0),
            Self::East => Vector3::new(0.0, 1.0, 0.0),
            Self::West => Vector3::new(0.0, -1.0, 0.0),
        }
    }

    /// The spelling of the file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Up => "up",
            Self::Down => "down",
            Self::North => "north",
            Self::South => "south",
            Self::East => "east",
            Self::West => "west",
        }
    }
}

impl core::fmt::Display for GustAxis {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

fn one() -> f64 {
    1.0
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
    /// Vertical accelerometer (absent unless its table is given).
    pub accelerometer: ChannelModel,
    /// The vertical navigation filter every controller flies on (none
    /// unless its table is given).
    pub estimator: Option<EstimatorSpec>,
    /// Seed of the noise and dropouts.
    pub seed: u64,
}

impl Default for SensorSpec {
    fn default() -> Self {
        Self {
            altitude: ChannelModel::default(),
            climb_rate: ChannelModel::default(),
            accelerometer: ChannelModel::absent(),
            estimator: None,
            seed: 2,
        }
    }
}

/// `[sensors.estimator]`: the altitude fused with the accelerometer by a
/// third-order complementary filter ([`hexafly_control::InertialNav`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSpec {
    /// Time constant τ, s, in (0, 30] (ArduCopter's `INAV_TC_Z`, default 5).
    pub time_constant: f64,
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        Self { time_constant: hexafly_control::INAV_TC_Z }
    }
}

/// `[constant]`.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstantSpec {
    /// Collective of the `constant` controller (default: the hover collective).
    pub u: Option<f64>,
}

impl ScenarioFile {
    pub(super) fn steps_len(&self) -> usize {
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

    /// The files this scenario reads besides itself (a CSV reference),
    /// resolved as [`Scenario::try_from`](super::Scenario) resolves them.
    pub fn inputs(&self) -> Vec<PathBuf> {
        match &self.reference {
            ReferenceSpec::Csv { file } if file.is_absolute() => vec![file.clone()],
            ReferenceSpec::Csv { file } => vec![self.source.parent().unwrap_or(Path::new(".")).join(file)],
            _ => Vec::new(),
        }
    }

    /// Parse scenario text; `path` names it in messages.
    pub fn parse_str(text: &str, path: &Path) -> Result<Self, LabError> {
        let mut file: Self = toml::from_str(text).map_err(|e| {
            // A campaign file has `runs` or `references` and no `[reference]`.
            let campaign = toml::from_str::<toml::Table>(text).is_ok_and(|t| {
                !t.contains_key("reference") && (t.contains_key("runs") || t.contains_key("references"))
            });
            let msg = e.to_string();
            let what = if campaign {
                format!("this is a campaign file, not a scenario: use `hexafly campaign run {}`", path.display())
            } else if msg.contains("dotted key `controllers` attempted to extend non-table type") {
                // TOML's own words name neither key nor remedy.
                let line = e.span().and_then(|r| text.get(..r.start)).map(|t| t.matches('\n').count() + 1);
                format!(
                    "{}the controllers are given twice: either as a list (`controllers = [\"px4\", ...]`) or as `[controllers.NAME]` tables (each names a controller that flies, with its settings), not both",
                    line.map_or(String::new(), |l| format!("line {l}: "))
                )
            } else {
                msg
            };
            LabError::File { file: path.to_path_buf(), what }
        })?;
        file.source = path.to_path_buf();
        Ok(file)
    }
}
