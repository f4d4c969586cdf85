//! The searches behind the `pid-paper` and `pid-tuned` gains and the
//! G-controller's defaults, as code that anyone can rerun
//! (`hexafly tune pid-paper|pid-tuned|g-controller`).
//!
//! All three are grid searches on the nominal plant: a coarse logarithmic
//! grid over three parameters, then a finer one around the best point.
//! - `pid-paper` minimises `(rise − 3.2 s)² + (settling − 7.5 s)²` on the
//!   constant reference (the paper's PID response; its gains are not
//!   published), with a penalty for never settling; grid over `(Kp, Kd, Ki)`.
//! - `pid-tuned` (the fair PID), the G-controller's defaults and the
//!   G-controller with its rule base off (the ablation) share one criterion
//!   and one grid: minimum ITAE summed over the [`SEARCH_FLIGHTS`] (the
//!   constant and step references with the exact hover feed-forward, two
//!   model-free flights told a wrong one, so that every controller needs
//!   its own trim action, small steps, a load flight and steps on the
//!   realistic plant), no step segment overshooting by more than
//!   [`MAX_OVERSHOOT_PCT`], and the error on a fast sine not growing; Kp
//!   and α1_max (both collective per metre) over the same values, Kd and
//!   α2_max (both collective per m/s) over the same values; the third axis is Ki / Kp for the PID, the initial gain block
//!   G0 for the G-controller, and α3_max (the integral path) for the
//!   G-controller without its rule base. The sine and triangle are in no
//!   search: the table's sine and triangle rows are out of sample for all.
//!
//! Points are flown in parallel and the best is picked in grid order, so the
//! result does not depend on the thread count.

use crate::common::{table_text, Reference};
use crate::experiment::scenario::Scenario;
use crate::flight::{fly, nominal_hover, FlightConfig, Nominal};
use crate::flight::{row, window_rmse};
use hexafly_control::{
    ArduPilotAltitude, ArduPilotParams, Controller, GController, GControllerParams, Pid, PidGains, Px4Altitude,
    Px4Params,
};
use hexafly_sim::VehicleParams;
use rayon::prelude::*;
use std::path::Path;
use std::sync::LazyLock;

/// Which search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Match the paper's PID response.
    PaperPid,
    /// Minimum ITAE on constant + step.
    MinItae,
}

/// The largest overshoot the minimum-ITAE searches accept on any segment, %.
pub const MAX_OVERSHOOT_PCT: f64 = 5.0;

/// The coarse grid of the minimum-ITAE searches: the proportional axis (Kp,
/// α1_max, collective per metre) and the derivative axis (Kd, α2_max,
/// collective per m/s).
fn itae_axes() -> (Vec<f64>, Vec<f64>) {
    (logspace(0.01, 4.0, 14), logspace(0.01, 2.0, 12))
}

/// The coarse grid of the `pid-paper` calibration (its target is slow gains).
fn paper_axes() -> (Vec<f64>, Vec<f64>) {
    (logspace(0.01, 1.0, 9), logspace(0.01, 1.0, 9))
}

fn logspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect()
}

/// The flights of the minimum-ITAE searches: a paper reference (or
/// `small-up` / `small-down`, a 0.25 m step up or down; `fast-sine`, a
/// 0.5 m sine at 0.4 Hz for 60 s; `load`, a constant 1 m with a
/// 0.6 kg payload, a fifth of the mass, picked up at 8 s and dropped at
/// 14 s; `realistic-steps`, 1 m steps on the realistic plant; the last two
/// are embedded scenario files) and the hover
/// feed-forward the controller is told (`None`: the exact one). The small
/// steps hold the overshoot limit where a learning controller's overshoot
/// grows as the step shrinks (its learning rate does not scale with the
/// error, as a linear controller's gain does); they add little ITAE. The
/// load flight is the classic load-disturbance test of controller tuning
/// (a trim that changes in flight, where the other flights' trim is wrong
/// from the start or exact); the fast sine is a guard, not a target: a
/// point whose error on it grows is refused, and its ITAE is not counted.
pub const SEARCH_FLIGHTS: [(&str, Option<f64>); 9] = [
    ("constant", None),
    ("step", None),
    ("step", Some(0.35)),
    ("constant", Some(0.6)),
    ("small-up", None),
    ("small-down", None),
    ("fast-sine", None),
    ("load", None),
    ("realistic-steps", None),
];

/// Duration of the `fast-sine` search flight, s: with several rules a
/// learning rate that is too high rings only after 20–30 s, once the rule
/// base has filled (measured at G0 = 100 on a 1 m, 0.25 Hz sine: the error
/// was 0.9 mm from 10 s to 20 s and grew to 38 mm by 60 s; one rule at the
/// same G0 stayed at 0.6 mm).
const FAST_SINE_S: f64 = 60.0;

/// The reference of a search flight.
fn search_reference(name: &str) -> Reference {
    match name {
        "small-up" => Reference::Steps(vec![(0.0, 0.25)]),
        "small-down" => Reference::Steps(vec![(0.0, -0.25)]),
        "fast-sine" => Reference::Sine { amplitude: 0.5, freq: 0.4 },
        _ => Reference::paper(name).expect("paper reference"),
    }
}

/// ITAE summed over the [`SEARCH_FLIGHTS`]; infinite on a crash, an
/// overshoot above [`MAX_OVERSHOOT_PCT`] in any step segment, or an error
/// that grows on the fast sine. `make` builds the controller for a
/// feed-forward.
/// A controller the search cannot build (parameters out of range) costs ∞.
type Make<'a> = &'a dyn Fn(f64) -> Result<Box<dyn Controller>, hexafly_control::ControlError>;

/// The search flights with events or another plant, as scenario files
/// (name, text), flown with the scenario's own environment and told the
/// designed vehicle's hover collective:
/// - `load`: the constant 1 m with a 0.6 kg payload at the centre of
///   gravity from 8 s to 14 s;
/// - `realistic-steps`: 1 m steps up and down 3 m above the ground on the
///   realistic plant (motors, battery, thrust curve), told the designed
///   hover collective as the missions are. Its downward steps are where
///   gains found on the paper plant alone overshoot (the motors spin down
///   slower than they spin up).
const SCENARIO_FLIGHTS: [(&str, &str); 2] = [
    (
        "load",
        "duration = 20.0
[reference]
kind = \"constant\"
level = 1.0
[[payload]]
time = 8.0
mass = 0.6
[[payload]]
time = 14.0
mass = 0.0
",
    ),
    (
        "realistic-steps",
        "duration = 20.0
[rates]
start_altitude = 3.0
[plant]
preset = \"realistic\"
[reference]
kind = \"steps\"
steps = [[0.0, 1.0], [7.0, 0.0], [14.0, -1.0]]
",
    ),
];

/// [`SCENARIO_FLIGHTS`], checked once for every search point.
static SCENARIOS: LazyLock<Vec<(&str, Scenario)>> = LazyLock::new(|| {
    SCENARIO_FLIGHTS
        .iter()
        .map(|(name, text)| {
            let path = Path::new(name).with_extension("toml");
            (*name, Scenario::parse_str(text, &path).expect("the search's scenario flights are valid"))
        })
        .collect()
});

/// Whether a flight's error grows: the RMSE of its last 10 s above that
/// of its second 10 s by more than 1 mm. A learning controller whose error
/// grows on a periodic reference is not learning; it is ringing.
fn grows(samples: &[crate::flight::Sample]) -> bool {
    let end = samples.last().map_or(0.0, |s| s.t);
    window_rmse(samples, end - 10.0, end + 1.0) > window_rmse(samples, 10.0, 20.0) + 1e-3
}

fn itae_search(make: Make<'_>, vp: &VehicleParams, u_hover: f64) -> f64 {
    let mut total = 0.0;
    for (name, ff) in SEARCH_FLIGHTS {
        let flown = match SCENARIOS.iter().find(|(n, _)| *n == name) {
            Some((_, scn)) => make(scn.feed_forward()).map(|mut c| {
                let f = fly(&scn.flown, &scn.config, &scn.reference, c.as_mut(), &mut scn.environment(), &mut []);
                (f, scn.reference.clone(), scn.config)
            }),
            None => make(ff.unwrap_or(u_hover)).map(|mut c| {
                let r = search_reference(name);
                // The fast sine flies long enough for the rule base to fill.
                let duration = if name == "fast-sine" { FAST_SINE_S } else { FlightConfig::default().duration };
                let cfg = FlightConfig { duration, ..FlightConfig::default() };
                (fly(vp, &cfg, &r, c.as_mut(), &mut Nominal, &mut []), r, cfg)
            }),
        };
        let (f, r, cfg) = match flown {
            Ok((Ok(f), r, cfg)) if !f.crashed && f.diverged.is_none() => (f, r, cfg),
            _ => return f64::INFINITY,
        };
        // The fast sine is a guard, not a target: its error must not grow.
        if name == "fast-sine" {
            if grows(&f.samples) {
                return f64::INFINITY;
            }
            continue;
        }
        let m = row(name, "search", &r, &f, &cfg);
        // The load flight is the constant flight until its first payload
        // (checked there); after it, a sag and a pop-up are its ITAE's.
        if name != "load" && m.segments.iter().any(|s| s.overshoot_pct > MAX_OVERSHOOT_PCT) {
            return f64::INFINITY;
        }
        total += m.itae;
    }
    total
}

/// `(rise − 3.2)² + (settling − 7.5)²` on the constant reference.
fn paper_pid_cost(g: PidGains, u_ff: f64, vp: &VehicleParams) -> f64 {
    let cfg = FlightConfig::default();
    let r = Reference::paper("constant").expect("paper reference");
    let Ok(mut c) = Pid::new("search", g, u_ff) else { return f64::INFINITY };
    match fly(vp, &cfg, &r, &mut c, &mut Nominal, &mut []) {
        Ok(f) if !f.crashed => {
            let m = row("constant", "search", &r, &f, &cfg);
            let rise = m.rise_time_s.unwrap_or(20.0);
            let settle = m.settling_time_s.unwrap_or(40.0);
            (rise - 3.2).powi(2) + (settle - 7.5).powi(2)
        }
        _ => f64::INFINITY,
    }
}

/// Coarse grid `p × d × third`, then twice a finer one around the best
/// point (`p`, `d` times 7 factors in [0.7, 1.4], then in [0.88, 1.14];
/// `refine(third)`); returns the best point and its cost.
fn grid_search(
    (p_axis, d_axis): (Vec<f64>, Vec<f64>),
    third: &[f64],
    refine_third: &dyn Fn(f64) -> Vec<f64>,
    cost: &(dyn Fn([f64; 3]) -> f64 + Sync),
) -> ([f64; 3], f64) {
    // A progress bar in a terminal (the whole search is some 800 points).
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(0)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} points, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let run = |pts: &[[f64; 3]], best: &mut ([f64; 3], f64)| {
        bar.inc_length(pts.len() as u64);
        let costs: Vec<f64> = pts
            .par_iter()
            .map(|&p| {
                let c = cost(p);
                bar.inc(1);
                c
            })
            .collect();
        for (p, &c) in pts.iter().zip(&costs) {
            if c < best.1 {
                *best = (*p, c);
            }
        }
    };
    let mut coarse = Vec::new();
    for &p in &p_axis {
        for &d in &d_axis {
            for &x in third {
                coarse.push([p, d, x]);
            }
        }
    }
    let mut best = ([0.0; 3], f64::INFINITY);
    run(&coarse, &mut best);
    for (lo, hi) in [(0.7, 1.4), (0.88, 1.14)] {
        let c = best.0;
        let mut fine = Vec::new();
        for &fp in &logspace(lo, hi, 7) {
            for &fd in &logspace(lo, hi, 7) {
                for x in refine_third(c[2]) {
                    fine.push([c[0] * fp, c[1] * fd, x]);
                }
            }
        }
        run(&fine, &mut best);
    }
    bar.finish_and_clear();
    best
}

fn nominal() -> (VehicleParams, f64) {
    let vp = VehicleParams::default();
    (vp, nominal_hover().expect("default vehicle"))
}

/// Run a PID search; returns the best gains and their cost.
pub fn search(target: Target) -> (PidGains, f64) {
    let (vp, u_ff) = nominal();
    // pid-paper is the paper's PID form; pid-tuned the tracking form (the
    // search flights have a still reference, so its feed-forward does not
    // change what the search finds).
    let base =
        PidGains { kp: 0.1, ki: 0.0, kd: 0.1, d_cutoff_hz: 5.0, i_limit: 0.2, feed_forward: target == Target::MinItae };
    let gains = |[kp, kd, ki_ratio]: [f64; 3]| PidGains { kp, kd, ki: kp * ki_ratio, ..base };
    let cost = |p: [f64; 3]| match target {
        Target::PaperPid => paper_pid_cost(gains(p), u_ff, &vp),
        Target::MinItae => {
            itae_search(&|ff| Ok(Box::new(Pid::new("search", gains(p), ff)?) as Box<dyn Controller>), &vp, u_ff)
        }
    };
    let refine = |r: f64| if r > 0.0 { vec![0.5 * r, r, 1.5 * r] } else { vec![0.0, 0.025, 0.05] };
    let axes = if target == Target::PaperPid { paper_axes() } else { itae_axes() };
    let (p, c) = grid_search(axes, &[0.0, 0.1, 0.3], &refine, &cost);
    (gains(p), c)
}

/// Which G-controller a search tunes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GVariant {
    /// The G-controller as shipped: `(α1_max, α2_max, G0)`.
    Full,
    /// The rule base off (the ablation): `(α1_max, α2_max, α3_max)`, the
    /// integral path in σ taking the rule base's place as the trim action.
    NoRules,
}

/// The G-controller parameters of a search point.
pub fn g_params(variant: GVariant, [a1, a2, x]: [f64; 3]) -> GControllerParams {
    match variant {
        GVariant::Full => {
            let mut p = GControllerParams::default();
            p.alpha_max[0] = a1;
            p.alpha_max[1] = a2;
            p.smc.g0 = x;
            p
        }
        GVariant::NoRules => GControllerParams::rule_base_off_with([a1, a2, x]),
    }
}

/// The `[controllers.g-controller]` table of a search point: the keys it
/// changes from the defaults.
pub fn g_table(variant: GVariant, x: [f64; 3]) -> String {
    let p = g_params(variant, x);
    let arr = |a: [f64; 3]| format!("[{:?}, {:?}, {:?}]", a[0], a[1], a[2]);
    let mut keys = vec![("alpha_max", arr(p.alpha_max))];
    match variant {
        GVariant::Full => keys.push(("smc.g0", format!("{:?}", p.smc.g0))),
        GVariant::NoRules => {
            keys.push(("fuzzy", "false".into()));
            keys.push(("alpha0", arr(p.alpha0)));
            keys.push(("gamma", arr(p.gamma)));
            keys.push(("u_arc_max", format!("{:?}", p.u_arc_max)));
            keys.push(("i_limit", format!("{:?}", p.i_limit)));
        }
    }
    table_text(crate::common::ControllerKind::GController.as_str(), &keys)
}

/// The search behind a G-controller variant; returns the best point and
/// its cost.
pub fn search_g(variant: GVariant) -> ([f64; 3], f64) {
    let (vp, u_ff) = nominal();
    let cost = |x: [f64; 3]| {
        let p = g_params(variant, x);
        itae_search(&|ff| Ok(Box::new(GController::<f64>::new(p, ff)?) as Box<dyn Controller>), &vp, u_ff)
    };
    let refine = |x: f64| match variant {
        GVariant::Full => vec![0.5 * x, x, 2.0 * x],
        GVariant::NoRules if x > 0.0 => vec![0.5 * x, x, 2.0 * x],
        GVariant::NoRules => vec![0.0, 0.03, 0.06],
    };
    let third = match variant {
        GVariant::Full => logspace(0.1, 100.0, 4),
        GVariant::NoRules => vec![0.0, 0.1, 0.3, 1.0],
    };
    grid_search(itae_axes(), &third, &refine, &cost)
}

/// How a search refines its third axis around the best value.
type Refine = fn(f64) -> Vec<f64>;

/// Which autopilot a search tunes on the shared grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autopilot {
    /// PX4's altitude cascade: `MPC_Z_P`, `MPC_Z_VEL_P_ACC`, `MPC_Z_VEL_I_ACC`.
    Px4,
    /// ArduCopter's `AC_PosControl` z axis: `PSC_POSZ_P`, `PSC_VELZ_P`, `PSC_ACCZ_I`.
    ArduPilot,
}

/// PX4's parameters at a point `(Kp, Kd, x)` of the shared grid: the
/// cascade's collective per metre and per m/s near hover are
/// `T_h MPC_Z_VEL_P_ACC MPC_Z_P / g` and `T_h MPC_Z_VEL_P_ACC / g`, so
/// `MPC_Z_VEL_P_ACC = Kd g / T_h`, `MPC_Z_P = Kp / Kd`, and the third axis is
/// `MPC_Z_VEL_I_ACC / MPC_Z_VEL_P_ACC` (1/s; 0.5 by default). `None` outside
/// the ranges PX4 publishes for them (`multicopter_position_control_gain_params.yaml`:
/// `MPC_Z_P` [0.1, 1.5], `MPC_Z_VEL_P_ACC` [2, 15], `MPC_Z_VEL_I_ACC` [0.2, 3]).
pub fn px4_point([kp, kd, x]: [f64; 3], hover: f64) -> Option<Px4Params> {
    let d = Px4Params::default();
    let vel_p = kd * d.g / hover;
    let p = Px4Params { z_p: kp / kd, vel_p, vel_i: vel_p * x, ..d };
    ((0.1..=1.5).contains(&p.z_p) && (2.0..=15.0).contains(&p.vel_p) && (0.2..=3.0).contains(&p.vel_i)).then_some(p)
}

/// ArduPilot's parameters at a point `(Kp, Kd, x)` of the shared grid: with
/// `PSC_ACCZ_P` at its default, the throttle per m/s² is `PSC_ACCZ_P / 10`,
/// so `PSC_VELZ_P = Kd / (PSC_ACCZ_P / 10)`, `PSC_POSZ_P = Kp / Kd`, and the
/// third axis is `PSC_ACCZ_I / PSC_ACCZ_P` (1/s; 2 by default). `None`
/// outside ArduPilot's ranges (`PSC_POSZ_P` (0, 3], `PSC_VELZ_P` (0, 8],
/// `PSC_ACCZ_I` [0, 3]).
pub fn ardupilot_point([kp, kd, x]: [f64; 3]) -> Option<ArduPilotParams> {
    let d = ArduPilotParams::default();
    let p = ArduPilotParams { pos_z_p: kp / kd, vel_z_p: kd / (d.acc_z_p / 10.0), acc_z_i: d.acc_z_p * x, ..d };
    p.check().ok().map(|_| p)
}

/// The search behind an autopilot's searched gains, on the same flights,
/// criterion and (p, d) grid as `pid-tuned` and the G-controller; returns
/// the best point and its cost. Its defaults stay what `px4` and
/// `ardupilot` fly; the searched gains are the `px4-configured` and
/// `ardupilot-configured` rows of the adaptation benchmark.
pub fn search_autopilot(which: Autopilot) -> ([f64; 3], f64) {
    let (vp, u_ff) = nominal();
    let cost = |x: [f64; 3]| -> f64 {
        match which {
            Autopilot::Px4 => match px4_point(x, u_ff) {
                Some(p) => itae_search(&|ff| Ok(Box::new(Px4Altitude::new(p, ff)?) as Box<dyn Controller>), &vp, u_ff),
                None => f64::INFINITY,
            },
            Autopilot::ArduPilot => match ardupilot_point(x) {
                Some(p) => {
                    itae_search(&|ff| Ok(Box::new(ArduPilotAltitude::new(p, ff)?) as Box<dyn Controller>), &vp, u_ff)
                }
                None => f64::INFINITY,
            },
        }
    };
    let (third, refine): (Vec<f64>, Refine) = match which {
        Autopilot::Px4 => (vec![0.05, 0.15, 0.5], |x| vec![0.7 * x, x, 1.4 * x]),
        Autopilot::ArduPilot => {
            (vec![0.0, 0.5, 2.0, 6.0], |x| if x > 0.0 { vec![0.7 * x, x, 1.4 * x] } else { vec![0.0, 0.25] })
        }
    };
    grid_search(itae_axes(), &third, &refine, &cost)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::Settings;

    /// What `tune` prints, pasted into a scenario, gives the shipped parameters.
    #[test]
    fn printed_tables_read_back_as_the_shipped_parameters() {
        let d = GControllerParams::default();
        let read = |text: String| {
            let t: toml::Table = toml::from_str(&text).unwrap();
            let inner = t["controllers"]["g-controller"].as_table().unwrap().clone();
            Settings::parse(std::path::Path::new("t.toml"), crate::common::ControllerKind::GController, &inner).unwrap()
        };
        let full = read(g_table(GVariant::Full, [d.alpha_max[0], d.alpha_max[1], d.smc.g0]));
        assert_eq!(full, Settings::G(Box::new(d)));
        let n = hexafly_control::NO_RULES_ALPHA_MAX;
        assert_eq!(read(g_table(GVariant::NoRules, n)), Settings::G(Box::new(GControllerParams::rule_base_off())));
    }

    /// The fast sine's guard: an error that grows after the first 20 s is
    /// refused, a steady one (however large) and a shrinking one are not.
    #[test]
    fn the_guard_refuses_a_growing_error_only() {
        let flight = |e: &dyn Fn(f64) -> f64| -> Vec<crate::flight::Sample> {
            (0..=6000)
                .map(|i| {
                    let t = i as f64 * 0.01;
                    crate::flight::Sample { t, h_ref: e(t), h: 0.0, ..crate::flight::Sample::default() }
                })
                .collect()
        };
        let wave = |a: f64, t: f64| a * (2.0 * std::f64::consts::PI * 0.4 * t).sin();
        assert!(grows(&flight(&|t| wave(0.001 + 0.0005 * t, t))), "1 mm growing to 31 mm");
        assert!(!grows(&flight(&|t| wave(0.02, t))), "a steady 2 cm error");
        assert!(!grows(&flight(&|t| wave(0.02 / (1.0 + t), t))), "a shrinking error");
    }
}
