//! The G-controller (ALGORITHM.md §2): sliding surface
//! `σ = α1 e + α2 ė + α3 ∫e` with self-organising α, robust term
//! `u_ARC = sat(σ, U_ARC)`, and a GENEFIS rule base on `Z = [e, ė]` whose
//! consequents learn by the sliding-mode law; `u = u_ff + u_ARC − u_G`.
//!
//! Generic over the float type: `GController<f64>` on a PC,
//! `GController<f32>` on a single-precision FPU.

use crate::guard::SampleGuard;
use crate::{Controller, Measurement, Telemetry};
use genefis::{Consequent, Genefis, GenefisError, GenefisParams, Real, Smc, SmcParams};

/// The one default parameter set of the G-controller, used unchanged for
/// every reference and scenario. `alpha_max[0..2]` and `smc.g0` come from
/// `hexafly tune g-controller` (minimum ITAE on the constant and step
/// references with at most 5 % overshoot, the same search, grid and
/// criterion as `pid-tuned`); the rest are hand-set (ALGORITHM.md).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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
    /// Sliding-mode consequent law (its `dt` is used when a step's dt is invalid).
    pub smc: SmcParams<f64>,
}

impl Default for GControllerParams {
    fn default() -> Self {
        Self {
            e_scale: 2.0,
            e_dot_scale: 2.0,
            alpha0: [1e-6, 1e-6, 1e-9],
            alpha_max: [3.108223490287788, 1.279055177588761, 0.003],
            gamma: [30.0, 60.0, 1.0],
            nu: 0.002,
            u_arc_max: 0.45,
            i_limit: 5.0,
            d_cutoff_hz: 5.0,
            rules: GenefisParams { r_max: 16, ..GenefisParams::new(2) },
            smc: SmcParams { g0: 2.5, ..SmcParams::default() },
        }
    }
}

impl GControllerParams {
    /// Refuse non-finite or out-of-range values (the rule base's own
    /// parameters are checked by GENEFIS).
    pub fn check(&self) -> Result<(), GenefisError> {
        let bad = |name: &'static str, range: &str, v: f64| GenefisError::Param {
            name,
            range: alloc::string::String::from(range),
            value: alloc::format!("{v}"),
        };
        let pos = |name, v: f64| if v.is_finite() && v > 0.0 { Ok(()) } else { Err(bad(name, "(0, inf)", v)) };
        pos("e_scale", self.e_scale)?;
        pos("e_dot_scale", self.e_dot_scale)?;
        pos("u_arc_max", self.u_arc_max)?;
        pos("i_limit", self.i_limit)?;
        pos("d_cutoff_hz", self.d_cutoff_hz)?;
        pos("smc.dt", self.smc.dt)?;
        pos("smc.g0", self.smc.g0)?;
        pos("smc.weight_limit", self.smc.weight_limit)?;
        for i in 0..3 {
            pos("alpha0", self.alpha0[i])?;
            if !(self.alpha_max[i].is_finite() && self.alpha_max[i] >= self.alpha0[i]) {
                return Err(bad("alpha_max", "[alpha0, inf)", self.alpha_max[i]));
            }
            if !(self.gamma[i].is_finite() && self.gamma[i] >= 0.0) {
                return Err(bad("gamma", "[0, inf)", self.gamma[i]));
            }
        }
        if !(self.nu.is_finite() && self.nu >= 0.0) {
            return Err(bad("nu", "[0, inf)", self.nu));
        }
        Ok(())
    }
}

/// The G-controller, in float type `F`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(serialize = "F: serde::Serialize", deserialize = "F: serde::Deserialize<'de>"))
)]
pub struct GController<F = f64> {
    params: GControllerParams,
    rb: Genefis<F, Smc<F>>,
    alpha: [F; 3],
    integ: F,
    prev_e: Option<F>,
    e_dot_f: F,
    u_ff: F,
    guard: SampleGuard,
    last_u: F,
}

impl<F: Real> GController<F> {
    /// A G-controller with an empty rule base; every parameter is validated here.
    pub fn new(params: GControllerParams, u_ff: f64) -> Result<Self, GenefisError> {
        params.check()?;
        if !(u_ff.is_finite() && (0.0..=1.0).contains(&u_ff)) {
            return Err(GenefisError::Param {
                name: "u_ff",
                range: alloc::string::String::from("[0, 1]"),
                value: alloc::format!("{u_ff}"),
            });
        }
        let valid = GenefisParams { inputs: 2, ..params.rules.cast::<F>() }.check()?;
        let smc = SmcParams {
            dt: F::from_f64(params.smc.dt),
            g0: F::from_f64(params.smc.g0),
            weight_limit: F::from_f64(params.smc.weight_limit),
        };
        let u = F::from_f64(u_ff);
        Ok(Self {
            rb: Genefis::smc(valid, smc),
            alpha: params.alpha0.map(F::from_f64),
            integ: F::ZERO,
            prev_e: None,
            e_dot_f: F::ZERO,
            u_ff: u,
            guard: SampleGuard::new(u_ff),
            last_u: u,
            params,
        })
    }

    /// The rule base.
    pub fn rule_base(&self) -> &Genefis<F, Smc<F>> {
        &self.rb
    }

    /// The rule base, mutably (seeding expert rules, benchmarks).
    pub fn rule_base_mut(&mut self) -> &mut Genefis<F, Smc<F>> {
        &mut self.rb
    }

    /// The controller's whole state in bytes: the struct plus the rule
    /// base's heap storage (all of it allocated at construction).
    pub fn state_bytes(&self) -> usize {
        core::mem::size_of::<Self>() + self.rb.heap_bytes()
    }

    /// The parameters.
    pub fn params(&self) -> &GControllerParams {
        &self.params
    }

    /// Current α.
    pub fn alpha(&self) -> [f64; 3] {
        self.alpha.map(|a| a.to_f64())
    }

    /// Whether the consequent gain matrix G is symmetric with a positive
    /// diagonal and every consequent finite (the tests also check positive
    /// definiteness with a Cholesky factor).
    pub fn invariants_hold(&self) -> bool {
        let s = self.rb.learner();
        let n = s.dim();
        (0..n).all(|r| s.g(r, r) > F::ZERO && (0..n).all(|c| s.g(r, c) == s.g(c, r)))
            && s.omega().iter().all(|w| w.is_finite())
            && s.rules() == self.rb.len()
    }

    /// One step in the controller's own float type (the [`Controller`]
    /// impl converts at the boundary).
    pub fn step_native(&mut self, h_ref: F, h_ref_dot: F, h: F, h_dot: F, dt: F) -> (F, Telemetry) {
        if let Some(t) = self.guard.intercept(h.to_f64(), self.u_ff.to_f64()) {
            return (F::from_f64(t.u), Telemetry { rules: self.rb.len(), alpha: self.alpha(), ..t });
        }
        let p = &self.params;
        let c = F::from_f64;
        let dt = if dt.is_finite() && dt > F::ZERO { dt } else { c(p.smc.dt) };
        let h_ref = if h_ref.is_finite() { h_ref } else { h };
        let e = h_ref - h;
        let e_dot = if h_dot.is_finite() && h_ref_dot.is_finite() {
            h_ref_dot - h_dot
        } else {
            let raw = match self.prev_e {
                Some(prev) => (e - prev) / dt,
                None => F::ZERO,
            };
            let rc = c(1.0 / (2.0 * core::f64::consts::PI * p.d_cutoff_hz));
            self.e_dot_f += (raw - self.e_dot_f) * (dt / (rc + dt));
            self.e_dot_f
        };
        let e_dot = if e_dot.is_finite() { e_dot } else { F::ZERO };
        self.prev_e = Some(e);
        // Anti-windup: freeze ∫e while the last command was saturated in
        // the direction the error pushes.
        let saturated = (self.last_u >= F::ONE && e > F::ZERO) || (self.last_u <= F::ZERO && e < F::ZERO);
        if !saturated {
            let lim = c(p.i_limit);
            self.integ = (self.integ + e * dt).clamp(-lim, lim);
        }
        let [a1, a2, a3] = self.alpha;
        let sigma = a1 * e + a2 * e_dot + a3 * self.integ;
        let sigma = if sigma.is_finite() { sigma } else { F::ZERO };
        // Self-organising sliding parameters: α̇ = γ|σ| − ν γ α, clipped.
        for i in 0..3 {
            let g = c(p.gamma[i]);
            let da = g * sigma.abs() - c(p.nu) * g * self.alpha[i];
            self.alpha[i] = (self.alpha[i] + dt * da).clamp(c(p.alpha0[i]), c(p.alpha_max[i]));
        }
        let umax = c(p.u_arc_max);
        let u_arc = sigma.clamp(-umax, umax);
        let one = F::ONE;
        let z = [(e / c(p.e_scale)).clamp(-one, one), (e_dot / c(p.e_dot_scale)).clamp(-one, one)];
        let u_g = self.rb.predict(&z).unwrap_or(F::ZERO);
        let u_g = if u_g.is_finite() { u_g } else { F::ZERO };
        let u = (self.u_ff + u_arc - u_g).clamp(F::ZERO, one);
        let u = if u.is_finite() { u } else { self.u_ff };
        // Learn for the next sample: structure on the tracking error,
        // consequents on σ.
        let _ = self.rb.learn(&z, sigma, e);
        self.last_u = u;
        self.guard.commanded(u.to_f64());
        let tel = Telemetry {
            u: u.to_f64(),
            e: e.to_f64(),
            e_dot: e_dot.to_f64(),
            sigma: sigma.to_f64(),
            u_fuzzy: u_g.to_f64(),
            u_feedback: u_arc.to_f64(),
            rules: self.rb.len(),
            alpha: self.alpha(),
            held: false,
            failsafe: false,
        };
        (u, tel)
    }
}

impl<F: Real> Controller for GController<F> {
    fn name(&self) -> &str {
        "g-controller"
    }

    fn reset(&mut self) {
        let fresh = Self::new(self.params, self.u_ff.to_f64()).expect("validated at construction");
        *self = fresh;
    }

    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, dt: f64) -> Telemetry {
        let c = F::from_f64;
        self.step_native(c(h_ref), c(h_ref_dot), c(m.h), c(m.h_dot), c(dt)).1
    }
}
