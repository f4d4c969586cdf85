//! The G-controller's ablation (`hexafly reproduce`, `table.json`'s
//! `ablation`): the shipped controller against variants with one
//! mechanism removed, on the paper's references and on the scenario
//! flights where a controller has to learn (payload, wind, model-free).
//! "Rule base off" has its own α bounds and integral path, found by the
//! same search as the defaults (`hexafly tune g-controller-no-rules`).

use super::scenario::{Scenario, ScenarioFile};
use crate::common::{controller, ControllerKind, LabError, Reference, PAPER_REFERENCES};
use crate::flight::{
    fly, nominal_hover, row, share_of, share_sums, window_rmse, Flight, FlightConfig, Nominal, Sample,
};
use crate::output::{Ablation, AblationRow, LearningCurve, CRITERION};
use hexafly_control::{Controller, GController, GControllerParams, Premise};
use hexafly_sim::VehicleParams;
use rayon::prelude::*;
use std::path::Path;

/// Scenario flights of the ablation, embedded from `scenarios/`.
pub const SCENARIOS: [(&str, &str); 5] = [
    ("payload", include_str!("../../../../scenarios/payload.toml")),
    ("wind-moderate", include_str!("../../../../scenarios/wind-moderate.toml")),
    ("model-free-steps", include_str!("../../../../scenarios/model-free-steps.toml")),
    ("model-free-sine", include_str!("../../../../scenarios/model-free-sine.toml")),
    ("model-free-payload", include_str!("../../../../scenarios/model-free-payload.toml")),
];

/// One variant: a name, what it removes, its parameters.
#[derive(Debug, Clone)]
pub struct Variant {
    /// Name in tables.
    pub name: &'static str,
    /// What differs from the shipped controller.
    pub what: &'static str,
    /// Its parameters.
    pub params: GControllerParams,
    /// Told the true hover collective at every instant (the trim oracle).
    pub oracle_trim: bool,
}

/// The variants, the shipped controller first.
pub fn variants() -> Vec<Variant> {
    let d = GControllerParams::default();
    let mut one = d;
    one.rules.r_max = 1;
    let mut no_leak = d;
    no_leak.smc.leak = 0.0;
    let mut no_freeze = d;
    no_freeze.freeze_saturated = false;
    let mut raw_sigma = d;
    raw_sigma.learn_saturated = false;
    let mut no_robust = d;
    no_robust.robust_gain = 0.0;
    let mut alpha_law = d;
    alpha_law.alpha_floor = 0.5;
    let mut no_trim = d;
    no_trim.global_trim = false;
    let mut alpha_paper = d;
    alpha_paper.warm_start = false;
    let v = |name, what, params| Variant { name, what, params, oracle_trim: false };
    vec![
        v(ControllerKind::GController.as_str(), "as shipped", d),
        v(
            "rule-base-off",
            "u_G = 0; its own α bounds and integral path, re-searched by `tune g-controller-no-rules`",
            GControllerParams::rule_base_off(),
        ),
        v("one-rule", "R_max = 1", one),
        v("premise-with-climb", "premises [ḣ_d, ḧ_d, ḣ] (the measured climb rate too)", GControllerParams::with_premise(Premise::Motion)),
        v("premise-e-edot", "premises [e, ė] (the paper's first reading)", GControllerParams::with_premise(Premise::Error)),
        v("no-global-trim", "no global trim: each rule's constant term learns the trim where its rule fires", no_trim),
        v("no-g-leak", "the paper's G law (decays like 1/t)", no_leak),
        v("no-freeze", "consequents learn while the collective saturates", no_freeze),
        v("learn-raw-sigma", "consequents learn from the raw σ, not the conventional term as applied", raw_sigma),
        v("no-robust", "robust term off", no_robust),
        v("alpha-self-organising", "α by the self-organising law between 0.5 α_max and α_max", alpha_law),
        v("alpha-paper", "α starts at the paper's α(0) = 1e-6 (no warm start)", alpha_paper),
        Variant {
            name: "oracle-trim",
            what: "rule-base-off told the true hover collective at every instant (payload and wrong feed-forward included): a bound on what learning the trim can give, not a controller",
            params: GControllerParams::rule_base_off(),
            oracle_trim: true,
        },
    ]
}

/// The trim oracle: a G-controller whose feed-forward is switched to the
/// true hover collective of the flown vehicle when a payload is attached
/// (it knows the plant; only the ablation uses it).
struct OracleTrim {
    inner: GController<f64>,
    t: f64,
    /// The true hover collective before the payload.
    u0: f64,
    /// Attach time and the hover collective after it.
    payload: Option<(f64, f64)>,
}

impl Controller for OracleTrim {
    fn name(&self) -> &str {
        "oracle-trim"
    }
    fn reset(&mut self) {
        self.inner.reset();
        self.t = 0.0;
    }
    fn step(
        &mut self,
        h_ref: f64,
        h_ref_dot: f64,
        m: &hexafly_control::Measurement,
        dt: f64,
    ) -> hexafly_control::Telemetry {
        // The true trim at this instant (derived from the time, so a reset
        // needs no bookkeeping).
        let u = match self.payload {
            Some((ts, u)) if self.t >= ts => u,
            _ => self.u0,
        };
        let _ = self.inner.set_feed_forward(u);
        self.t += dt;
        self.inner.step(h_ref, h_ref_dot, m, dt)
    }
}

/// The true hover collective of case `case`'s vehicle, and after its
/// payload (attach time and value).
fn true_trim(case: &Case) -> Result<(f64, Option<(f64, f64)>), LabError> {
    let vp = case.scenario.as_ref().map_or_else(VehicleParams::default, |s| s.flown.clone());
    let v = hexafly_sim::Vehicle::new(vp, case.config.start_altitude).map_err(|e| LabError::Invalid(e.to_string()))?;
    let model = v.plant().model();
    let mass = model.params().mass;
    // The oracle knows the first payload change (the ablation cases have one).
    let payload = case.scenario.as_ref().and_then(|s| s.payload.first());
    Ok((model.hover_collective(mass), payload.map(|p| (p.time, model.hover_collective(mass + p.mass)))))
}

/// A flight of the ablation: its reference, configuration, flown vehicle,
/// told feed-forward and (for scenarios) the scenario.
pub struct Case {
    /// Name.
    pub name: String,
    /// Reference.
    pub reference: Reference,
    /// Configuration.
    pub config: FlightConfig,
    /// The scenario, for the environment and vehicle (None: nominal plant).
    pub scenario: Option<Scenario>,
    /// Told hover feed-forward.
    pub u_ff: f64,
}

/// The paper's references and the embedded scenarios.
pub fn cases() -> Result<Vec<Case>, LabError> {
    let hover = nominal_hover()?;
    let mut out: Vec<Case> = PAPER_REFERENCES
        .iter()
        .map(|r| Case {
            name: r.to_string(),
            reference: Reference::paper(r).expect("paper reference"),
            config: FlightConfig::default(),
            scenario: None,
            u_ff: hover,
        })
        .collect();
    for (name, text) in SCENARIOS {
        let label = Path::new("scenarios").join(format!("{name}.toml"));
        let scn = Scenario::parse_str(text, &label)?;
        out.push(Case {
            name: name.to_string(),
            reference: scn.reference.clone(),
            config: scn.config,
            u_ff: scn.feed_forward(),
            scenario: Some(scn),
        });
    }
    Ok(out)
}

/// Fly `c` on case `case`.
pub fn fly_case(case: &Case, c: &mut dyn Controller) -> Result<Flight, LabError> {
    let r = match &case.scenario {
        Some(s) => fly(&s.flown, &case.config, &case.reference, c, &mut s.environment(), &mut []),
        None => fly(&VehicleParams::default(), &case.config, &case.reference, c, &mut Nominal, &mut []),
    };
    r.map_err(|e| LabError::Invalid(format!("{}: the flight failed: {e}", case.name)))
}

/// Fly every variant on every case (in parallel; the result does not
/// depend on the thread count).
pub fn run() -> Result<Ablation, LabError> {
    let cases = cases()?;
    let vars = variants();
    let jobs: Vec<(usize, usize)> = (0..vars.len()).flat_map(|v| (0..cases.len()).map(move |c| (v, c))).collect();
    let rows: Result<Vec<AblationRow>, LabError> = jobs
        .par_iter()
        .map(|&(v, ci)| {
            let case = &cases[ci];
            let bad = |e| LabError::Invalid(format!("variant {}: {e}", vars[v].name));
            let f = if vars[v].oracle_trim {
                let (u0, payload) = true_trim(case)?;
                let inner = GController::<f64>::new(vars[v].params, u0).map_err(bad)?;
                fly_case(case, &mut OracleTrim { inner, t: 0.0, u0, payload })?
            } else {
                let mut c = GController::<f64>::new(vars[v].params, case.u_ff).map_err(bad)?;
                fly_case(case, &mut c)?
            };
            let sums = share_sums(&f);
            let m = row(&case.name, vars[v].name, &case.reference, &f, &case.config);
            Ok(AblationRow {
                variant: vars[v].name.into(),
                flight: case.name.clone(),
                status: m.status,
                rmse_m: m.rmse_m,
                overshoot_pct: m.segments.iter().map(|s| s.overshoot_pct).fold(0.0, f64::max),
                fuzzy_share: share_of(sums),
                share_sums: (sums.0, sums.1),
                rules_final: m.rules_final,
                rules_peak: m.rules_peak,
            })
        })
        .collect();
    let rows = rows?;
    let mean = |v: &str| {
        let xs: Vec<f64> = rows
            .iter()
            .filter(|r| r.variant == v && CRITERION.contains(&r.flight.as_str()))
            .map(|r| if r.status == crate::common::FlightStatus::Ok { r.rmse_m } else { f64::INFINITY })
            .collect();
        xs.iter().sum::<f64>() / xs.len().max(1) as f64
    };
    let criterion_mean_rmse: Vec<(String, f64)> = vars.iter().map(|v| (v.name.to_string(), mean(v.name))).collect();
    let gain = 1.0 - mean(ControllerKind::GController.as_str()) / mean("rule-base-off");
    let oracle_trim_gain = 1.0 - mean("oracle-trim") / mean("rule-base-off");
    let (num, den) = rows
        .iter()
        .filter(|r| r.variant == ControllerKind::GController.as_str() && CRITERION.contains(&r.flight.as_str()))
        .fold((0.0, 0.0), |(a, b), r| (a + r.share_sums.0, b + r.share_sums.1));
    let pooled_share = 1.0 - num / den;
    Ok(Ablation { rows, criterion_mean_rmse, gain_over_rule_base_off: gain, oracle_trim_gain, pooled_share })
}

fn windows(f: &Flight, starts: &[f64], len: f64) -> Vec<f64> {
    starts.iter().map(|&t0| window_rmse(&f.samples, t0, t0 + len)).collect()
}

fn mean_over(f: &Flight, t0: f64, t1: f64, g: impl Fn(&Sample) -> f64) -> f64 {
    let xs: Vec<f64> = f.samples.iter().filter(|s| s.t >= t0 && s.t < t1).map(g).collect();
    xs.iter().sum::<f64>() / xs.len().max(1) as f64
}

/// The learning demonstration: the 60 s triangle (2 m, 0.1 Hz; windows
/// are its periods) and the payload step flown for 40 s with the nominal
/// feed-forward (windows of 5 s from the step at 10 s), for every
/// controller of the table.
pub fn learning() -> Result<Vec<LearningCurve>, LabError> {
    let hover = nominal_hover()?;
    let label = Path::new("scenarios/payload.toml");
    let mut payload = ScenarioFile::parse_str(SCENARIOS[0].1, label)?;
    payload.duration = 40.0;
    let payload = Scenario::try_from(payload)?;
    let tri = Case {
        name: "triangle-60s".into(),
        reference: Reference::Triangle { amplitude: 2.0, freq: 0.1 },
        config: FlightConfig { duration: 60.0, ..FlightConfig::default() },
        scenario: None,
        u_ff: hover,
    };
    let pay = Case {
        name: "payload-40s".into(),
        reference: payload.reference.clone(),
        config: payload.config,
        u_ff: payload.feed_forward(),
        scenario: Some(payload),
    };
    let mut out = Vec::new();
    for case in [&tri, &pay] {
        for kind in ControllerKind::PAPER_TABLE {
            let mut c = controller(kind, case.u_ff)?;
            let f = fly_case(case, c.as_mut())?;
            let (starts, len): (Vec<f64>, f64) = if case.scenario.is_none() {
                ((0..6).map(|k| 10.0 * k as f64).collect(), 10.0)
            } else {
                ((0..6).map(|k| 10.0 + 5.0 * k as f64).collect(), 5.0)
            };
            let rmse_m = windows(&f, &starts, len);
            let (before, last) = ((5.0, 10.0), (35.0, 40.0));
            let hold = |g: &dyn Fn(&Sample) -> f64| {
                if case.scenario.is_some() {
                    mean_over(&f, last.0, last.1, g) - mean_over(&f, before.0, before.1, g)
                } else {
                    0.0
                }
            };
            out.push(LearningCurve {
                flight: case.name.clone(),
                controller: kind.to_string(),
                last_over_second: rmse_m[rmse_m.len() - 1] / rmse_m[1],
                fuzzy_holds: hold(&|s| s.u_fuzzy),
                feedback_holds: hold(&|s| s.u_arc + s.u_robust),
                window_start_s: starts,
                rmse_m,
            });
        }
    }
    Ok(out)
}
