//! Controller settings in scenario files: a `[controllers.<name>]` table
//! per controller, laid over that controller's defaults. Every key must be
//! one of the controller's parameters (nested tables such as `rules` or
//! `smc` for the G-controller, dotted keys allowed), of the right type and
//! inside its range; `hexafly tune` prints its result as such a table.

use super::error::LabError;
use super::kind::ControllerKind;
use super::range::{in_range, Interval};
use hexafly_control::{
    ArduPilotAltitude, ArduPilotParams, ConstantCollective, Controller, GController, GControllerParams, Pid, PidGains,
    Px4Altitude, Px4Params,
};
use std::path::Path;

/// One controller's settings, checked.
#[derive(Debug, Clone, PartialEq)]
pub enum Settings {
    /// The G-controller's parameters.
    G(Box<GControllerParams>),
    /// A PID's gains (`pid-paper`, `pid-tuned`).
    Pid(PidGains),
    /// The PX4 cascade's parameters.
    Px4(Px4Params),
    /// The ArduCopter controller's parameters.
    ArduPilot(ArduPilotParams),
    /// The `constant` controller's collective (`None`: the hover feed-forward).
    Constant(Option<f64>),
}

impl Settings {
    /// The defaults of controller `kind`.
    pub fn defaults(kind: ControllerKind) -> Self {
        use ControllerKind as K;
        match kind {
            K::GController => Settings::G(Box::default()),
            K::PidPaper => Settings::Pid(PidGains::PAPER),
            K::PidTuned => Settings::Pid(PidGains::TUNED),
            K::Px4 => Settings::Px4(Px4Params::default()),
            K::Ardupilot => Settings::ArduPilot(ArduPilotParams::default()),
            K::Constant => Settings::Constant(None),
        }
    }

    /// The controller, with hover feed-forward `u_ff` (`kind` names a PID);
    /// a `u_ff` outside [0, 1] is refused.
    pub fn build(&self, kind: ControllerKind, u_ff: f64) -> Result<Box<dyn Controller + Send>, LabError> {
        let err = |e: hexafly_control::ControlError| LabError::Invalid(format!("{kind}: {e}"));
        Ok(match self {
            Settings::G(p) => Box::new(GController::<f64>::new(**p, u_ff).map_err(err)?),
            Settings::Pid(g) => Box::new(Pid::new(kind.as_str(), *g, u_ff).map_err(err)?),
            Settings::Px4(p) => Box::new(Px4Altitude::new(*p, u_ff).map_err(err)?),
            Settings::ArduPilot(p) => Box::new(ArduPilotAltitude::new(*p, u_ff).map_err(err)?),
            Settings::Constant(u) => {
                in_range(None, &format!("{kind}: u_ff"), u_ff, 0.0, 1.0, Interval::Closed)?;
                Box::new(ConstantCollective { u: u.unwrap_or(u_ff) })
            }
        })
    }

    /// These settings as a scenario file's `[controllers.<name>]` table
    /// (every parameter, so that pasting it flies exactly this controller).
    pub fn to_toml(&self, kind: ControllerKind) -> String {
        let value = match self {
            Settings::G(p) => toml::Value::try_from(**p),
            Settings::Pid(g) => toml::Value::try_from(g),
            Settings::Px4(p) => toml::Value::try_from(p),
            Settings::ArduPilot(p) => toml::Value::try_from(p),
            Settings::Constant(u) => {
                let mut t = toml::Table::new();
                if let Some(u) = u {
                    t.insert("u".into(), toml::Value::Float(*u));
                }
                Ok(toml::Value::Table(t))
            }
        }
        .expect("settings serialise");
        let mut inner = toml::Table::new();
        inner.insert(kind.to_string(), value);
        let mut outer = toml::Table::new();
        outer.insert("controllers".into(), toml::Value::Table(inner));
        toml::to_string(&outer).expect("a table serialises")
    }

    /// `table` laid over the defaults of controller `kind`; `file` names the
    /// scenario in messages.
    pub fn parse(file: &Path, kind: ControllerKind, table: &toml::Table) -> Result<Self, LabError> {
        let key = format!("controllers.{kind}");
        let err = |what: String| LabError::Invalid(format!("{}: {key}{what}", file.display()));
        let settings = match Self::defaults(kind) {
            Settings::G(d) => {
                let p: GControllerParams = overlay(&*d, table).map_err(&err)?;
                GController::<f64>::new(p, 0.5).map_err(|e| err(format!(": {e}")))?;
                Settings::G(Box::new(p))
            }
            Settings::Pid(d) => {
                let g: PidGains = overlay(&d, table).map_err(&err)?;
                g.check().map_err(|e| err(format!(": {e}")))?;
                Settings::Pid(g)
            }
            Settings::Px4(d) => {
                let p: Px4Params = overlay(&d, table).map_err(&err)?;
                p.check().map_err(|e| err(format!(": {e}")))?;
                Settings::Px4(p)
            }
            Settings::ArduPilot(d) => {
                let p: ArduPilotParams = overlay(&d, table).map_err(&err)?;
                p.check().map_err(|e| err(format!(": {e}")))?;
                Settings::ArduPilot(p)
            }
            Settings::Constant(_) => {
                #[derive(serde::Deserialize)]
                #[serde(deny_unknown_fields)]
                struct C {
                    u: Option<f64>,
                }
                let c: C = toml::Value::Table(table.clone()).try_into().map_err(|e| err(format!(": {e}")))?;
                if let Some(u) = c.u {
                    in_range(Some(file), &format!("{key}.u"), u, 0.0, 1.0, Interval::Closed)?;
                }
                Settings::Constant(c.u)
            }
        };
        Ok(settings)
    }
}

/// `user` laid over `base` (tables merged key by key), read back as `T`.
/// A key that is not one of `T`'s fields is refused with its dotted path
/// and the keys allowed there.
fn overlay<T: serde::Serialize + serde::de::DeserializeOwned>(base: &T, user: &toml::Table) -> Result<T, String> {
    let mut merged = toml::Value::try_from(base).map_err(|e| format!(": {e}"))?;
    if let toml::Value::Table(t) = &mut merged {
        merge(t, user, "")?;
    }
    // The path of a value of the wrong type (`rules.r_max = 1.5`, a count)
    // goes into the message: serde's own error names no key.
    let out: T = serde_path_to_error::deserialize(merged.clone()).map_err(
        |e: serde_path_to_error::Error<toml::de::Error>| {
            let what = ["usize", "u64", "u32", "u16", "u8"].iter().fold(e.inner().message().to_string(), |m, t| {
                m.replace(&format!("expected {t}"), "expected a whole number ≥ 0")
            });
            match e.path().to_string().as_str() {
                "." | "" => format!(": {what}"),
                path => format!(".{path}: {what}"),
            }
        },
    )?;
    // A key T did not take (an unknown optional field) would be dropped
    // silently: read the result back and check every key the user gave.
    let back = toml::Value::try_from(&out).map_err(|e| format!(": {e}"))?;
    if let toml::Value::Table(b) = back {
        present(&b, user, "")?;
    }
    Ok(out)
}

fn merge(base: &mut toml::Table, user: &toml::Table, path: &str) -> Result<(), String> {
    for (k, v) in user {
        let here = format!("{path}.{k}");
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) => merge(b, u, &here)?,
            (Some(slot), _) => {
                let kind = |x: &toml::Value| match x {
                    toml::Value::Integer(_) | toml::Value::Float(_) => "a number",
                    other => other.type_str(),
                };
                if kind(slot) != kind(v) {
                    return Err(format!("{here} should be {}, but is {}", kind(slot), kind(v)));
                }
                // An integer where the default is a float is that float.
                *slot = match (&*slot, v) {
                    (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
                    _ => v.clone(),
                };
            }
            // An optional field absent from the defaults: `present` checks it.
            (None, _) => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
    Ok(())
}

fn present(back: &toml::Table, user: &toml::Table, path: &str) -> Result<(), String> {
    for (k, v) in user {
        let here = format!("{path}.{k}");
        match (back.get(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) => present(b, u, &here)?,
            (Some(_), _) => {}
            (None, _) => {
                let known: Vec<&str> = back.keys().map(String::as_str).collect();
                return Err(format!("{here} is not a setting here (settings: {})", known.join(", ")));
            }
        }
    }
    Ok(())
}

/// A `[controllers.<name>]` table for `values` (dotted keys), as `tune`
/// prints it.
pub fn table_text(name: &str, values: &[(&str, String)]) -> String {
    let mut s = format!("[controllers.{name}]\n");
    for (k, v) in values {
        s.push_str(&format!("{k} = {v}\n"));
    }
    s
}

/// Controller `kind` with its default settings and hover feed-forward
/// `u_ff` in [0, 1].
pub fn controller(kind: ControllerKind, u_ff: f64) -> Result<Box<dyn Controller + Send>, LabError> {
    Settings::defaults(kind).build(kind, u_ff)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(name: &str, text: &str) -> Result<Settings, LabError> {
        Settings::parse(Path::new("t.toml"), name.parse().unwrap(), &toml::from_str(text).unwrap())
    }

    #[test]
    fn tables_override_defaults_key_by_key() {
        let Settings::G(p) =
            parse("g-controller", "alpha_max = [1.0, 0.5, 0.0]\nsmc.g0 = 3.0\nrules.r_max = 4\n").unwrap()
        else {
            panic!()
        };
        assert_eq!(p.alpha_max, [1.0, 0.5, 0.0]);
        assert_eq!((p.smc.g0, p.smc.leak), (3.0, GControllerParams::default().smc.leak));
        assert_eq!((p.rules.r_max, p.rules.coverage), (4, GControllerParams::default().rules.coverage));
        let Settings::Pid(g) = parse("pid-tuned", "ki = 0.0").unwrap() else { panic!() };
        assert_eq!((g.kp, g.ki), (PidGains::TUNED.kp, 0.0));
    }

    #[test]
    fn unknown_wrong_and_out_of_range_settings_are_named() {
        let e = parse("pid-tuned", "kq = 1.0").unwrap_err().to_string();
        assert!(e.contains("controllers.pid-tuned.kq is not a setting here (settings: kp, ki, kd"), "{e}");
        let e = parse("g-controller", "smc.gee = 1.0").unwrap_err().to_string();
        assert!(e.contains("controllers.g-controller.smc.gee is not a setting here"), "{e}");
        let e = parse("px4", "vel_p = \"fast\"").unwrap_err().to_string();
        assert!(e.contains("controllers.px4") && e.contains("vel_p"), "{e}");
        let e = parse("pid-paper", "kp = -1.0").unwrap_err().to_string();
        assert!(e.contains("controllers.pid-paper: kp should be in [0, 1000], but is -1"), "{e}");
        let e = parse("g-controller", "rules.r_max = 0").unwrap_err().to_string();
        assert!(e.contains("controllers.g-controller: ") && e.contains("r_max"), "{e}");
        // Issue 25: a count of the wrong type or sign named no key.
        for (v, what) in [("1.5", "invalid type: floating point `1.5`"), ("-3", "invalid value: integer `-3`")] {
            let e = parse("g-controller", &format!("rules.r_max = {v}")).unwrap_err().to_string();
            let want = format!("controllers.g-controller.rules.r_max: {what}, expected a whole number ≥ 0");
            assert!(e.contains(&want), "{e}");
        }
        // Issue 25: alpha0 above its bound was blamed on the bound.
        let e = parse("g-controller", "alpha0 = [50.0, 1e-3, 0.0]").unwrap_err().to_string();
        assert!(e.contains("alpha0[0] should be in (0, alpha_max[0] = ") && e.contains("but is 50"), "{e}");
        let e = parse("g-controller", "alpha_max = [1.0, 1.0, inf]").unwrap_err().to_string();
        assert!(e.contains("alpha_max should be in (0, inf), but is inf"), "{e}");
        let e = parse("g-controller", "rules.inputs = 3").unwrap_err().to_string();
        assert!(e.contains("rules.inputs should be in {2} (the inputs of premise = \"reference\"), but is 3"), "{e}");
        let e = parse("constant", "u = 2.0").unwrap_err().to_string();
        assert!(e.contains("controllers.constant.u should be in [0, 1], but is 2"), "{e}");
    }
}
