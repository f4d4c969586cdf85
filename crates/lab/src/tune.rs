//! The searches behind the `pid-paper` and `pid-tuned` gains, as code that
//! anyone can rerun (`hexafly tune pid-paper`, `hexafly tune pid-tuned`).
//!
//! Both are grid searches over `(Kp, Ki, Kd)` on the nominal plant, a coarse
//! logarithmic grid and then a finer one around the best point:
//! - `pid-paper` minimises `(rise − 3.2 s)² + (settling − 7.5 s)²` on the
//!   constant reference (the paper's PID response; its gains are not
//!   published), with a penalty for never settling;
//! - `pid-tuned` minimises the ITAE summed over the constant and step
//!   references (the fair PID).

use crate::flight::{fly, FlightConfig, Nominal};
use crate::metrics::segment_metrics;
use crate::reference::Reference;
use hexafly_control::{Pid, PidGains};
use hexafly_sim::VehicleParams;

/// Which search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Match the paper's PID response.
    PaperPid,
    /// Minimum ITAE on constant + step.
    MinItae,
}

fn cost(target: Target, g: PidGains, u_ff: f64, vp: &VehicleParams) -> f64 {
    let cfg = FlightConfig::default();
    let refs: &[&str] = match target {
        Target::PaperPid => &["constant"],
        Target::MinItae => &["constant", "step"],
    };
    let mut total = 0.0;
    for name in refs {
        let r = Reference::paper(name).expect("paper reference");
        let mut c = Pid::new("search", g, u_ff);
        let f = match fly(vp, &cfg, &r, &mut c, &mut Nominal, &mut []) {
            Ok(f) if !f.crashed => f,
            _ => return f64::INFINITY,
        };
        match target {
            Target::PaperPid => {
                let t: Vec<f64> = f.samples.iter().map(|s| s.t).collect();
                let rr: Vec<f64> = f.samples.iter().map(|s| s.h_ref).collect();
                let y: Vec<f64> = f.samples.iter().map(|s| s.h).collect();
                let m = segment_metrics(&t, &rr, &y, &r.segments(cfg.duration)[0], 0.02);
                let rise = m.rise_time_s.unwrap_or(20.0);
                let settle = m.settling_time_s.unwrap_or(40.0);
                total += (rise - 3.2).powi(2) + (settle - 7.5).powi(2);
            }
            Target::MinItae => {
                total += f.samples.iter().map(|s| s.t * (s.h_ref - s.h).abs() * cfg.control_dt).sum::<f64>();
            }
        }
    }
    total
}

fn logspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect()
}

/// Run the search; returns the best gains and their cost.
pub fn search(target: Target) -> (PidGains, f64) {
    let vp = VehicleParams::default();
    let u_ff = hexafly_sim::Vehicle::new(vp.clone(), 10.0).expect("default vehicle").nominal_hover_collective();
    let base = PidGains { kp: 0.1, ki: 0.0, kd: 0.1, d_cutoff_hz: 5.0, i_limit: 0.2 };
    let mut best = (base, f64::INFINITY);
    let consider = |g: PidGains, best: &mut (PidGains, f64)| {
        let c = cost(target, g, u_ff, &vp);
        if c < best.1 {
            *best = (g, c);
        }
    };
    for &kp in &logspace(0.01, 1.0, 9) {
        for &kd in &logspace(0.01, 1.0, 9) {
            for ki_ratio in [0.0, 0.1, 0.3] {
                consider(PidGains { kp, kd, ki: kp * ki_ratio, ..base }, &mut best);
            }
        }
    }
    let c = best.0;
    for &fp in &logspace(0.7, 1.4, 7) {
        for &fd in &logspace(0.7, 1.4, 7) {
            for fi in [0.0, 0.5, 1.0, 1.5] {
                let ki = if c.ki > 0.0 { c.ki * fi } else { c.kp * 0.05 * fi };
                consider(PidGains { kp: c.kp * fp, kd: c.kd * fd, ki, ..base }, &mut best);
            }
        }
    }
    best
}
