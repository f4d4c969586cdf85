//! The validated scenario: every value checked and typed, the raw file
//! consumed (`Scenario::try_from(file)`).

use super::file::{ControllersSpec, GustSpec, PayloadEvents, PayloadSpec, ReferenceSpec, ScenarioFile, SensorSpec};
use super::table::load_table;
use crate::common::{in_range, short, ControllerKind, Interval, LabError, Reference, Settings, Wave};
use crate::flight::{Event, FlightConfig};
use hexafly_sim::{RotorFault, Turbulence, Vehicle, VehicleParams};
use std::path::{Path, PathBuf};

/// A validated scenario, ready to fly.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Name for output files.
    pub name: String,
    /// The file it came from.
    pub source: PathBuf,
    /// The reference.
    pub reference: Reference,
    /// Flight configuration.
    pub config: FlightConfig,
    /// The controllers to fly, each with its settings, in file order.
    pub controllers: Vec<(ControllerKind, Settings)>,
    /// The vehicle the controllers are designed for.
    pub nominal: VehicleParams,
    /// The vehicle that flies (nominal × uncertainty).
    pub flown: VehicleParams,
    /// The hover collective every controller is told, when the file sets one.
    pub told_feed_forward: Option<f64>,
    /// Turbulence.
    pub turbulence: Turbulence,
    /// Mean wind in earth axes (north, east, down), m/s.
    pub wind_mean: [f64; 3],
    /// Seed of the turbulence.
    pub wind_seed: u64,
    /// Discrete gusts, in file order.
    pub gusts: Vec<GustSpec>,
    /// Payload changes, in time order.
    pub payload: Vec<PayloadSpec>,
    /// Rotor faults, in time order.
    pub faults: Vec<FaultEvent>,
    /// Sensor models and their seed.
    pub sensors: SensorSpec,
}

impl Scenario {
    /// Whether flights of it differ with their seeds: turbulence, or a
    /// sensor channel with noise or dropouts (the only random parts).
    pub fn is_random(&self) -> bool {
        let noisy = |c: &hexafly_sim::ChannelModel| c.enabled && (c.noise > 0.0 || c.dropout > 0.0);
        self.turbulence != hexafly_sim::Turbulence::None
            || noisy(&self.sensors.altitude)
            || noisy(&self.sensors.climb_rate)
            || noisy(&self.sensors.accelerometer)
    }
}

/// A rotor fault at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultEvent {
    /// When it happens, s.
    pub time: f64,
    /// Rotor index 0..=5.
    pub rotor: usize,
    /// What happens to it.
    pub fault: RotorFault,
}

struct Checker<'a> {
    file: &'a Path,
}

impl Checker<'_> {
    /// `v` in `[lo, hi]`.
    fn range(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), LabError> {
        in_range(Some(self.file), key, v, lo, hi, Interval::Closed)
    }
    /// `v` in `(lo, hi]`.
    fn open(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), LabError> {
        in_range(Some(self.file), key, v, lo, hi, Interval::OpenBelow)
    }
}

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

impl TryFrom<ScenarioFile> for Scenario {
    type Error = LabError;

    /// Validate every value of `self` and type it; `source` names the
    /// file in messages and is the base of relative file names.
    fn try_from(self_: ScenarioFile) -> Result<Self, LabError> {
        let source = self_.source.clone();
        let path = source.as_path();
        let this = self_;
        let c = Checker { file: path };
        c.open("duration", this.duration, 0.0, 3600.0)?;
        if let Some(u) = this.feed_forward {
            c.range("feed_forward", u, 0.0, 1.0)?;
        }
        c.range("rates.plant_hz", this.rates.plant_hz, 100.0, 100_000.0)?;
        c.range("rates.control_hz", this.rates.control_hz, 1.0, this.rates.plant_hz)?;
        if this.plant.contact_on() {
            c.range("rates.start_altitude (0: on the landing gear)", this.rates.start_altitude, 0.0, 10_000.0)?;
            let gear = this.plant.ground.gear_height;
            let a = this.rates.start_altitude;
            if a > 0.0 && a < gear {
                return Err(LabError::Invalid(format!(
                    "{}: rates.start_altitude should be 0 (resting on the landing gear) or at least plant.ground.gear_height = {} m (the feet clear of the ground), but is {}",
                    path.display(),
                    short(gear),
                    short(a)
                )));
            }
        } else {
            c.open("rates.start_altitude (0 needs plant.ground.contact)", this.rates.start_altitude, 0.0, 10_000.0)?;
        }
        let per = this.rates.plant_hz / this.rates.control_hz;
        if (per - per.round()).abs() > 1e-9 * per {
            return Err(LabError::Invalid(format!(
                "{}: rates.control_hz should divide rates.plant_hz (a control period is a whole number of plant steps), but {} / {} = {}",
                path.display(),
                short(this.rates.plant_hz),
                short(this.rates.control_hz),
                short(per)
            )));
        }
        // Unrounded, so that the minimum is the one the message states (a
        // longer flight is flown to the nearest whole control period).
        let samples = (this.duration * this.rates.control_hz).round();
        if this.duration * this.rates.control_hz < 2.0 * (1.0 - 1e-12) {
            return Err(LabError::Invalid(format!(
                "{}: duration should hold at least two control periods (2 / rates.control_hz = {} s), but is {}",
                path.display(),
                short(2.0 / this.rates.control_hz),
                short(this.duration)
            )));
        }
        let payloads = this.payload.as_ref().map_or(0, |p| p.list().len());
        for (key, n) in [
            ("reference.steps", this.steps_len()),
            ("gust", this.gust.len()),
            ("fault", this.fault.len()),
            ("payload", payloads),
        ] {
            if n > MAX_LIST {
                return Err(LabError::Invalid(format!(
                    "{}: {key} should hold at most {MAX_LIST} entries, but holds {n}",
                    path.display()
                )));
            }
        }
        let reference = match &this.reference {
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
                    c.range(&format!("reference.steps[{i}] time"), s[0], prev.max(0.0), this.duration)?;
                    c.range(&format!("reference.steps[{i}] level"), s[1], -1000.0, 1000.0)?;
                    prev = s[0];
                }
                Reference::Steps(steps.iter().map(|s| (s[0], s[1])).collect())
            }
            ReferenceSpec::Sine(w) | ReferenceSpec::Triangle(w) | ReferenceSpec::Square(w) => {
                c.range("reference.amplitude", w.amplitude, -1000.0, 1000.0)?;
                c.open("reference.freq", w.freq, 0.0, 10.0)?;
                let Wave { amplitude, freq } = *w;
                match &this.reference {
                    ReferenceSpec::Sine(_) => Reference::Sine { amplitude, freq },
                    ReferenceSpec::Triangle(_) => Reference::Triangle { amplitude, freq },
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
                Reference::Mission(segment.clone())
            }
            ReferenceSpec::Csv { file } => {
                let full =
                    if file.is_absolute() { file.clone() } else { path.parent().unwrap_or(Path::new(".")).join(file) };
                Reference::Table(load_table(&full)?)
            }
        };
        let nominal_plant = this.plant.clone();
        let designed =
            nominal_plant.clone().check().map_err(|e| LabError::Invalid(format!("{}: plant.{e}", path.display())))?;
        // The feed-forward every controller is told must be a collective the designed vehicle has.
        let u_hover = designed.hover_collective(designed.params().mass);
        if this.feed_forward.is_none() && !(u_hover.is_finite() && u_hover < 1.0) {
            return Err(LabError::Invalid(format!(
                "{}: plant: the designed vehicle cannot hover: its weight m g = {:.2} N needs a hover collective of {:.3}, but its rotors give at most 6 T_max = {:.2} N at collective 1; lighten it (plant.mass) or give it stronger rotors",
                path.display(),
                designed.params().mass * designed.params().gravity,
                u_hover,
                6.0 * designed.t_max
            )));
        }
        this.attitude.check().map_err(|e| LabError::Invalid(format!("{}: attitude.{e}", path.display())))?;
        let u = &this.uncertainty;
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
        let w = &this.wind;
        let turbulence = match w.w20 {
            Some(v) => {
                c.range("wind.w20", v, 0.0, 50.0)?;
                Turbulence::W20(v)
            }
            None => w.turbulence.turbulence(),
        };
        for (j, m) in w.mean.iter().enumerate() {
            c.range(&format!("wind.mean[{j}]"), *m, -50.0, 50.0)?;
        }
        for (i, g) in this.gust.iter().enumerate() {
            c.range(&format!("gust[{i}].t0"), g.t0, 0.0, this.duration)?;
            c.open(&format!("gust[{i}].length"), g.length, 0.0, 60.0)?;
            c.range(&format!("gust[{i}].amplitude"), g.amplitude, -30.0, 30.0)?;
        }
        if let Some(events) = &this.payload {
            let many = matches!(events, PayloadEvents::Many(_));
            let mut prev = 0.0;
            for (i, p) in events.list().iter().enumerate() {
                let key = if many { format!("payload[{i}]") } else { "payload".to_string() };
                c.range(&format!("{key}.time"), p.time, prev, this.duration)?;
                c.range(&format!("{key}.mass"), p.mass, 0.0, 10.0 * this.plant.mass)?;
                for (j, o) in p.offset.iter().enumerate() {
                    c.range(&format!("{key}.offset[{j}]"), *o, -0.5, 0.5)?;
                }
                prev = p.time;
            }
        }
        for (i, f) in this.fault.iter().enumerate() {
            c.range(&format!("fault[{i}].time"), f.time, 0.0, this.duration)?;
            c.range(&format!("fault[{i}].rotor"), f.rotor as f64, 0.0, 5.0)?;
            if let Some(e) = f.efficiency {
                c.range(&format!("fault[{i}].efficiency"), e, 0.0, 1.0)?;
            }
            if let Some(s) = f.stuck {
                c.range(&format!("fault[{i}].stuck"), s, 0.0, this.plant.omega_max)?;
            }
            if f.efficiency.is_some() == f.stuck.is_some() {
                return Err(LabError::Invalid(format!(
                    "{}: fault[{i}] needs exactly one of `efficiency` (0..1) and `stuck` (rad/s)",
                    path.display()
                )));
            }
        }
        for (name, ch) in [
            ("sensors.altitude", &this.sensors.altitude),
            ("sensors.climb_rate", &this.sensors.climb_rate),
            ("sensors.accelerometer", &this.sensors.accelerometer),
        ] {
            c.range(&format!("{name}.bias"), ch.bias, -100.0, 100.0)?;
            c.range(&format!("{name}.noise"), ch.noise, 0.0, 10.0)?;
            c.range(&format!("{name}.quantum"), ch.quantum, 0.0, 1.0)?;
            c.range(&format!("{name}.latency"), ch.latency as f64, 0.0, 100.0)?;
            c.range(&format!("{name}.dropout"), ch.dropout, 0.0, 1.0)?;
        }
        if let Some(e) = &this.sensors.estimator {
            // The discrete filter diverges below about 2 control periods;
            // 10 keep it well damped.
            let lo = 10.0 / this.rates.control_hz;
            c.range("sensors.estimator.time_constant", e.time_constant, lo, hexafly_control::MAX_TIME_CONSTANT)?;
        }
        if let Some(u) = this.constant.u {
            c.range("constant.u", u, 0.0, 1.0)?;
        }
        let empty = toml::Table::new();
        let named: Vec<(String, &toml::Table)> = match &this.controllers {
            None => ControllerKind::PAPER_TABLE.iter().map(|k| (k.to_string(), &empty)).collect(),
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
        let mut controllers: Vec<(ControllerKind, Settings)> = Vec::new();
        for (i, (name, table)) in named.iter().enumerate() {
            let kind = name.parse::<ControllerKind>().map_err(|allowed| {
                LabError::Invalid(format!("{}: controllers[{i}] {allowed}, but is `{name}`", path.display()))
            })?;
            if controllers.iter().any(|(k, _)| *k == kind) {
                return Err(LabError::Invalid(format!(
                    "{}: controllers[{i}] names `{name}` a second time",
                    path.display()
                )));
            }
            let mut s = Settings::parse(path, kind, table)?;
            if let Settings::Constant(None) = s {
                s = Settings::Constant(this.constant.u);
            }
            controllers.push((kind, s));
        }
        let total = samples * controllers.len() as f64;
        if total > MAX_RECORDED_SAMPLES {
            return Err(LabError::Invalid(format!(
                "{}: duration × rates.control_hz × controllers should be at most {} recorded samples (about 140 bytes each), but is {} × {} × {} = {}",
                path.display(),
                short(MAX_RECORDED_SAMPLES),
                short(this.duration),
                short(this.rates.control_hz),
                controllers.len(),
                short(total)
            )));
        }
        let (name, key) = match &this.name {
            Some(n) => (n.clone(), "name"),
            None => (
                path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scenario".into()),
                "name (from the file name; set `name` to override)",
            ),
        };
        check_name(path, key, &name)?;
        let config = FlightConfig {
            duration: this.duration,
            plant_dt: 1.0 / this.rates.plant_hz,
            control_dt: 1.0 / this.rates.control_hz,
            start_altitude: this.rates.start_altitude,
        };
        let nominal = VehicleParams { plant: nominal_plant, attitude: this.attitude.clone(), ..Default::default() };
        let flown = VehicleParams { plant: flown, attitude: this.attitude, ..Default::default() };
        let mut faults: Vec<FaultEvent> = this
            .fault
            .iter()
            .map(|x| FaultEvent {
                time: x.time,
                rotor: x.rotor,
                fault: RotorFault { efficiency: x.efficiency.unwrap_or(1.0), stuck: x.stuck },
            })
            .collect();
        faults.sort_by(|a, b| a.time.total_cmp(&b.time));
        Ok(Scenario {
            name,
            source,
            reference,
            config,
            controllers,
            nominal,
            flown,
            told_feed_forward: this.feed_forward,
            turbulence,
            wind_mean: this.wind.mean,
            wind_seed: this.wind.seed,
            gusts: this.gust,
            payload: this.payload.map(|p| p.list().to_vec()).unwrap_or_default(),
            faults,
            sensors: this.sensors,
        })
    }
}

impl Scenario {
    /// Parse and validate a scenario file.
    pub fn load(path: &Path) -> Result<Self, LabError> {
        Self::try_from(ScenarioFile::parse(path)?)
    }

    /// Parse and validate scenario text; `path` names it in messages and is
    /// the base of relative file names.
    pub fn parse_str(text: &str, path: &Path) -> Result<Self, LabError> {
        Self::try_from(ScenarioFile::parse_str(text, path)?)
    }

    /// The hover feed-forward every controller gets: the file's
    /// `feed_forward`, or that of the designed (nominal) vehicle, not of the
    /// flown one.
    pub fn feed_forward(&self) -> f64 {
        if let Some(u) = self.told_feed_forward {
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
    pub fn events(&self) -> Vec<Event> {
        let mut ev = Vec::new();
        for p in &self.payload {
            let label = if p.mass > 0.0 { format!("payload {} kg", p.mass) } else { "payload dropped".to_string() };
            ev.push(Event { time_s: p.time, label });
        }
        for x in &self.faults {
            let label = match x.fault.stuck {
                Some(w) => format!("rotor {} stuck at {w} rad/s", x.rotor),
                None => format!("rotor {} at {} %", x.rotor, 100.0 * x.fault.efficiency),
            };
            ev.push(Event { time_s: x.time, label });
        }
        for g in &self.gusts {
            ev.push(Event { time_s: g.t0, label: format!("gust {} m/s {}", g.amplitude, g.axis) });
        }
        ev.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        ev
    }
}
