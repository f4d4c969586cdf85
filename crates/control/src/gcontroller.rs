//! The G-controller (ALGORITHM.md §2): sliding surface
//! `σ = α1 e + α2 ė + α3 ∫e` with self-organising α, robust term
//! `u_ARC = sat(σ, U_ARC)`, and a GENEFIS rule base on `Z = [e, ė]` whose
//! consequents learn by the sliding-mode law; `u = u_ff + u_ARC − u_G`.

use crate::guard::SampleGuard;
use crate::{lowpass_alpha, Controller, Measurement, Telemetry};
use genefis::{Consequent, Genefis, GenefisError, GenefisParams, Smc, SmcParams};

/// The one default parameter set of the G-controller, used unchanged for
/// every reference and scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GControllerParams {
    /// Error scale of the premise input `e / e_scale`, m.
    pub e_scale: f64,
    /// Error-rate scale of the premise input `ė / ė_scale`, m/s.
    pub e_dot_scale: f64,
    /// Initial sliding parameters α(0) (paper: 1e-6, 1e-6, ≈ 0).
    pub alpha0: [f64; 3],
    /// Upper bounds of α.
    pub alpha_max: [f64; 3],
    /// Adaptation rates γ of `α̇ = γ|σ| − ν γ α`.
    pub gamma: [f64; 3],
    /// Leakage ν of the α law.
    pub nu: f64,
    /// Saturation U_ARC of the robust term, collective units.
    pub u_arc_max: f64,
    /// Anti-windup limit of ∫e, m·s.
    pub i_limit: f64,
    /// Cut-off of the filtered error derivative (when no rate sensor), Hz.
    pub d_cutoff_hz: f64,
    /// Rule-base hyper-parameters (k = 2 inputs).
    pub rules: GenefisParams<f64>,
    /// Sliding-mode consequent law (dt is set from the first step's dt).
    pub smc: SmcParams<f64>,
}

impl Default for GControllerParams {
    fn default() -> Self {
        Self {
            e_scale: 2.0,
            e_dot_scale: 2.0,
            alpha0: [1e-6, 1e-6, 1e-9],
            alpha_max: [0.25, 0.2, 0.003],
            gamma: [30.0, 60.0, 1.0],
            nu: 0.002,
            u_arc_max: 0.45,
            i_limit: 5.0,
            d_cutoff_hz: 5.0,
            rules: GenefisParams::new(2),
            smc: SmcParams { g0: 10.0, ..SmcParams::default() },
        }
    }
}

/// The G-controller.
#[derive(Debug, Clone)]
pub struct GController {
    params: GControllerParams,
    rb: Genefis<f64, Smc<f64>>,
    alpha: [f64; 3],
    integ: f64,
    prev_e: Option<f64>,
    e_dot_f: f64,
    u_ff: f64,
    guard: SampleGuard,
    last_u: f64,
}

impl GController {
    /// A G-controller with an empty rule base; the rule-base parameters are
    /// validated here.
    pub fn new(params: GControllerParams, u_ff: f64) -> Result<Self, GenefisError> {
        let valid = GenefisParams { inputs: 2, ..params.rules }.check()?;
        let rb = Genefis::smc(valid, params.smc);
        Ok(Self {
            params,
            rb,
            alpha: params.alpha0,
            integ: 0.0,
            prev_e: None,
            e_dot_f: 0.0,
            u_ff,
            guard: SampleGuard::new(u_ff),
            last_u: u_ff,
        })
    }

    /// The rule base.
    pub fn rule_base(&self) -> &Genefis<f64, Smc<f64>> {
        &self.rb
    }

    /// The rule base, mutably (seeding expert rules, benchmarks).
    pub fn rule_base_mut(&mut self) -> &mut Genefis<f64, Smc<f64>> {
        &mut self.rb
    }

    /// The parameters.
    pub fn params(&self) -> &GControllerParams {
        &self.params
    }

    /// Current α.
    pub fn alpha(&self) -> [f64; 3] {
        self.alpha
    }
}

impl Controller for GController {
    fn name(&self) -> &str {
        "g-controller"
    }

    fn reset(&mut self) {
        let valid = GenefisParams { inputs: 2, ..self.params.rules }.check().expect("validated at construction");
        self.rb = Genefis::smc(valid, self.params.smc);
        self.alpha = self.params.alpha0;
        self.integ = 0.0;
        self.prev_e = None;
        self.e_dot_f = 0.0;
        self.guard.reset(self.u_ff);
        self.last_u = self.u_ff;
    }

    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
        if let Some(t) = self.guard.intercept(m.h, self.u_ff) {
            return Telemetry { rules: self.rb.len(), alpha: self.alpha, ..t };
        }
        let p = &self.params;
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { p.smc.dt };
        let h_ref = if h_ref.is_finite() { h_ref } else { m.h };
        let e = h_ref - m.h;
        let e_dot = if m.h_dot.is_finite() && h_ref_dot.is_finite() {
            h_ref_dot - m.h_dot
        } else {
            let raw = match self.prev_e {
                Some(prev) => (e - prev) / dt,
                None => 0.0,
            };
            self.e_dot_f += (raw - self.e_dot_f) * lowpass_alpha(p.d_cutoff_hz, dt);
            self.e_dot_f
        };
        self.prev_e = Some(e);
        // Anti-windup: freeze ∫e while the last command was saturated in
        // the direction the error pushes.
        let saturated = (self.last_u >= 1.0 && e > 0.0) || (self.last_u <= 0.0 && e < 0.0);
        if !saturated {
            self.integ = (self.integ + e * dt).clamp(-p.i_limit, p.i_limit);
        }
        let [a1, a2, a3] = self.alpha;
        let sigma = a1 * e + a2 * e_dot + a3 * self.integ;
        // Self-organising sliding parameters: α̇ = γ|σ| − ν γ α, clipped.
        for i in 0..3 {
            let da = p.gamma[i] * sigma.abs() - p.nu * p.gamma[i] * self.alpha[i];
            self.alpha[i] = (self.alpha[i] + dt * da).clamp(p.alpha0[i], p.alpha_max[i]);
        }
        let u_arc = sigma.clamp(-p.u_arc_max, p.u_arc_max);
        let z = [(e / p.e_scale).clamp(-1.0, 1.0), (e_dot / p.e_dot_scale).clamp(-1.0, 1.0)];
        let u_g = self.rb.predict(&z).unwrap_or(0.0);
        let u_g = if u_g.is_finite() { u_g } else { 0.0 };
        let u = (self.u_ff + u_arc - u_g).clamp(0.0, 1.0);
        let u = if u.is_finite() { u } else { self.u_ff };
        // Learn for the next sample: structure on the tracking error,
        // consequents on σ.
        let _ = self.rb.learn(&z, sigma, e);
        self.last_u = u;
        self.guard.commanded(u);
        Telemetry {
            u,
            e,
            e_dot,
            sigma,
            u_fuzzy: u_g,
            u_feedback: u_arc,
            rules: self.rb.len(),
            alpha: self.alpha,
            held: false,
            failsafe: false,
        }
    }
}

impl GController {
    /// Whether the consequent gain matrix G is symmetric and every diagonal
    /// entry positive, and every consequent finite (a cheap invariant check;
    /// the tests check positive definiteness with a Cholesky factor).
    pub fn invariants_hold(&self) -> bool {
        let s = self.rb.learner();
        let n = s.dim();
        (0..n).all(|r| s.g(r, r) > 0.0 && (0..n).all(|c| s.g(r, c) == s.g(c, r)))
            && s.omega().iter().all(|w| w.is_finite())
            && s.rules() == self.rb.len()
    }
}
