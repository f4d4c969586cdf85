//! The G-controller (`docs/controller.md`) in the feedback-error-learning
//! structure of the family:
//!
//! `u = u_ff + u_ARC + u_rob − u_G`, with
//! - the conventional sliding term `u_ARC = sat(σ, U_ARC)`,
//!   `σ = α1 e + α2 ė + α3 ∫e` with self-organising α;
//! - a separate robust term `u_rob = k_rob sat(s_H / φ)` on
//!   `s_H = σ / α1 = e + λ1 ė + λ2 ∫e` (boundary-layer switching);
//! - the GENEFIS rule base `u_G = Σ λ_i x_eᵀ ω_i` on premise inputs that
//!   localise what feedback cannot (the reference's climb rate and
//!   acceleration, by default), whose consequents learn by the
//!   sliding-mode law `ω̇ = −G ψ σ` with the conventional term as the
//!   learning error, so the rule base takes the corrective effort over
//!   from the feedback as it learns (an inverse-model feed-forward and the
//!   trim), beside a global trim that every sample teaches with the same
//!   law (a trim change is global; each rule's constant term learns only
//!   where its rule fires).
//!
//! Sign convention: `u_G` enters with a minus (the paper's); the telemetry's
//! `u_fuzzy` is the signed contribution `−u_G`, so that
//! `u = u_ff + u_arc + u_robust + u_fuzzy` before clipping.
//!
//! Generic over the float type: `GController<f64>` on a PC,
//! `GController<f32>` on a single-precision FPU.

use crate::guard::SampleGuard;
use crate::{check_feed_forward, ControlError};
use crate::{lowpass_alpha, Controller, Measurement, Telemetry};
use genefis::{Consequent, Genefis, GenefisParams, Real, Smc, SmcParams};
use hexafly_param::ParamError;

/// Which signals the rule base's premises (and linear consequents) see.
/// Each is divided by its declared scale and clipped to [−1, 1].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Premise {
    /// `[ḣ_d / v_scale, ḧ_d / a_scale, ḣ / v_scale]`: the reference's
    /// motion and the measured climb rate. Measured defect: the measured
    /// state makes the learned output a state feedback; during climbs σ
    /// and ḣ have the same sign, so it learns positive velocity feedback
    /// (49 % overshoot on a 1.5 → −1 m step, where [`Premise::Reference`]
    /// gives 12 %).
    Motion,
    /// [ours, default] `[ḣ_d / v_scale, ḧ_d / a_scale]`: the reference's
    /// climb rate and acceleration, what the vehicle is asked to do (the
    /// inverse-model inputs of feedback-error learning). Neither is the
    /// tracking error nor a measured state, so the rules can be neither a
    /// second PD on σ's signals nor a learned state feedback; they learn
    /// the feed-forward the reference motion needs and, through the
    /// consequents' constant terms, the trim. On a constant reference
    /// they see one operating point and keep one rule.
    Reference,

    /// `[e / e_scale, ė / ė_scale]`: the first reading of the paper (the
    /// measured defect: one rule over `[1, e, ė]` is a second PD).
    Error,
}

impl Premise {
    /// Number of premise inputs k.
    pub fn inputs(self) -> usize {
        match self {
            Premise::Motion => 3,
            Premise::Reference | Premise::Error => 2,
        }
    }
}

/// The one default parameter set of the G-controller, used unchanged for
/// every reference and scenario. `alpha_max[0..2]` and `smc.g0` come from
/// `hexafly tune g-controller` (the documented search, the same grid and
/// criterion as `pid-tuned`); the rest are hand-set and each is measured by
/// the ablation of `hexafly reproduce`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GControllerParams {
    /// Premise inputs of the rule base (default [`Premise::Reference`]).
    pub premise: Premise,
    /// Scale of the climb-rate premises `ḣ_d` (and `ḣ`), m/s (default 2).
    pub v_scale: f64,
    /// Scale of the reference-acceleration premise `ḧ_d`, m/s² (default 2).
    pub a_scale: f64,
    /// Cut-off of the filter on the differenced reference rate that gives
    /// `ḧ_d`, Hz (default 2).
    pub accel_cutoff_hz: f64,
    /// Error scale of [`Premise::Error`], m.
    pub e_scale: f64,
    /// Error-rate scale of [`Premise::Error`], m/s.
    pub e_dot_scale: f64,
    /// Initial sliding parameters α(0) (paper: 1e-6, 1e-6, ≈ 0); with
    /// `warm_start`, α starts at the larger of this and its working floor.
    pub alpha0: [f64; 3],
    /// [ours, default true] Start α at its working floor `ρ α_max` (when
    /// that is above α(0)) rather than at the paper's α(0): the paper's
    /// soft start costs the first tenths of a second of every flight (the
    /// ablation's `alpha-paper` row keeps it).
    #[cfg_attr(feature = "serde", serde(default = "warm_start_default"))]
    pub warm_start: bool,
    /// Upper bounds of α. `alpha_max[2] = 0` removes the integral path.
    pub alpha_max: [f64; 3],
    /// Growth rates γ of `α̇ = γ α min(|s_H| / φ_α, 1) − ν α`, 1/s.
    pub gamma: [f64; 3],
    /// Leak ν of the α law, 1/s: with the surface at zero, α decays at this
    /// rate, down to its working floor.
    pub nu: f64,
    /// Surface size φ_α at which α grows at its full rate, m.
    pub alpha_band: f64,
    /// Working floor of α as a fraction ρ of `alpha_max`: α starts at α(0)
    /// (the paper's soft start) and, once it has risen past `ρ α_max`,
    /// never decays below that again, so a settled controller keeps the
    /// gains to meet a sudden disturbance (0: α may decay to α(0)).
    /// Default 1 \[ours\]: from a warm start α is held at `alpha_max`. The
    /// self-organising law between 0.5 α_max and α_max (the ablation's
    /// `alpha-self-organising` row) did no measurable work: the search
    /// finds the same bounds with it (ITAE 12.6911 against 12.6917 held)
    /// and it equals α held on every ablation and adaptation flight.
    pub alpha_floor: f64,
    /// Saturation U_ARC of the conventional term, collective units.
    pub u_arc_max: f64,
    /// Gain k_rob of the robust term, collective units (0 turns it off).
    pub robust_gain: f64,
    /// Boundary layer φ of the robust term, m.
    pub boundary_layer: f64,
    /// Anti-windup limit of ∫e, m·s.
    pub i_limit: f64,
    /// Cut-off of the filtered error derivative (when no rate sensor), Hz.
    pub d_cutoff_hz: f64,
    /// Whether the rule base acts (false: `u_G = 0`, the ablation).
    pub fuzzy: bool,
    /// [ours, default true] Learn the consequents from the conventional
    /// term as applied, `u_ARC = sat(σ, U_ARC)`, rather than from the raw
    /// σ: in feedback-error learning the learning error is the feedback
    /// controller's output. A large step's σ is a transient, not a trim
    /// error (a 3 m step's α1 e is some 20 times U_ARC); learnt raw, it
    /// winds the consequents (and the global trim) up: the 3 m step
    /// overshoots by 58.8 % instead of 10.5 % (the ablation's
    /// `learn-raw-sigma` row).
    #[cfg_attr(feature = "serde", serde(default = "learn_saturated_default"))]
    pub learn_saturated: bool,
    /// [ours, default true] A global trim beside the rules: one constant
    /// output that every sample teaches, with the rules' sliding-mode law
    /// and gains (a rule that always fires, on the regressor `[1]`). A
    /// change of trim (a payload, a weaker battery, a wrong hover
    /// collective) is global, but each rule's constant term learns only
    /// while its rule fires, so sixteen rules relearn a new trim region by
    /// region. With the trim the rules keep what is local. Measured as
    /// shipped: with a 1 kg payload on a sine (long-payload) the second
    /// half's RMSE is 1.4 mm against 2.8 mm without it and the recoveries
    /// inside ±1 cm 0.45 / 0.42 s against 0.90 / 2.26 s; the search's
    /// ITAE is 12.50 against 12.69 re-searched without it (the ablation's
    /// `no-global-trim` row).
    #[cfg_attr(feature = "serde", serde(default = "global_trim_default"))]
    pub global_trim: bool,
    /// Whether consequent learning stops while the collective is
    /// saturated in the direction σ asks for (no wind-up of ω).
    pub freeze_saturated: bool,
    /// Rule-base hyper-parameters; `rules.inputs` must equal
    /// `premise.inputs()`.
    pub rules: GenefisParams<f64>,
    /// Sliding-mode consequent law. Its `dt` is used only when a step's dt
    /// is invalid; `leak` is the floor that keeps G from decaying to zero.
    pub smc: SmcParams<f64>,
}

impl Default for GControllerParams {
    fn default() -> Self {
        let premise = Premise::Reference;
        Self {
            premise,
            v_scale: 2.0,
            a_scale: 2.0,
            accel_cutoff_hz: 2.0,
            e_scale: 2.0,
            e_dot_scale: 2.0,
            alpha0: [1e-6, 1e-6, 0.0],
            warm_start: warm_start_default(),
            alpha_max: [3.9597979746446663, 0.9707673396371592, 0.0],
            gamma: [200.0, 200.0, 0.0],
            nu: 0.1,
            alpha_band: 0.05,
            alpha_floor: 1.0,
            u_arc_max: 0.45,
            robust_gain: 0.05,
            boundary_layer: 0.2,
            i_limit: 5.0,
            d_cutoff_hz: 5.0,
            fuzzy: true,
            learn_saturated: learn_saturated_default(),
            global_trim: global_trim_default(),
            freeze_saturated: true,
            rules: GControllerParams::default_rules(premise),
            smc: SmcParams { g0: 9.999999999999998, leak: 0.5, ..SmcParams::default() },
        }
    }
}

fn learn_saturated_default() -> bool {
    true
}

fn warm_start_default() -> bool {
    true
}

fn global_trim_default() -> bool {
    true
}

impl GControllerParams {
    /// α at the start of a flight: α(0), or with `warm_start` the larger of
    /// it and the working floor `ρ α_max`.
    pub fn alpha_start(&self) -> [f64; 3] {
        core::array::from_fn(|i| {
            if self.warm_start {
                self.alpha0[i].max(self.alpha_floor * self.alpha_max[i])
            } else {
                self.alpha0[i]
            }
        })
    }

    /// The rule-base hyper-parameters used with `premise`: the shared
    /// GENEFIS defaults for its k, at most 16 rules, and a growth statistic
    /// that forgets (an exponential window of 200 samples, 2 s at 100 Hz),
    /// so that a change late in a flight can still add a rule. GENEFIS's
    /// premise input weighting is off here: in the controller it changed
    /// the ablation's criterion mean by 0.0001 m (0.1078 → 0.1077) and cost
    /// 0.24 µs per step (1.25 → 1.49 µs at 16 rules, against the 1.5 µs
    /// budget).
    pub fn default_rules(premise: Premise) -> GenefisParams<f64> {
        GenefisParams { r_max: 16, error_window: 200, input_weighting: false, ..GenefisParams::new(premise.inputs()) }
    }

    /// The ablation "rule base off": `u_G = 0`, with its own α bounds and an
    /// integral path in σ as the trim action, found by the same search as
    /// the defaults (`hexafly tune g-controller-no-rules`).
    pub fn rule_base_off() -> Self {
        Self::rule_base_off_with(NO_RULES_ALPHA_MAX)
    }

    /// The rule base off with α bounds `alpha_max` (the search's points):
    /// α3 starts at `min(α3_max, 1e-6)` and grows at γ1's rate. Nothing
    /// caps its output below the collective's own range: `U_ARC = 1` and
    /// an integral limit of [`NO_RULES_I_LIMIT`] (anti-windup is the
    /// freeze while the collective saturates), so that it can hold any trim
    /// the vehicle can fly, as the rule base can.
    pub fn rule_base_off_with(alpha_max: [f64; 3]) -> Self {
        let mut p = Self { fuzzy: false, alpha_max, u_arc_max: 1.0, i_limit: NO_RULES_I_LIMIT, ..Self::default() };
        p.alpha0[2] = alpha_max[2].min(1e-6);
        p.gamma[2] = p.gamma[0];
        p
    }

    /// The defaults with another premise (and its rule-base parameters).
    pub fn with_premise(premise: Premise) -> Self {
        Self { premise, rules: Self::default_rules(premise), ..Self::default() }
    }

    /// Refuse non-finite or out-of-range values (the rule base's own
    /// parameters are checked by GENEFIS).
    pub fn check(&self) -> Result<(), ControlError> {
        let bad = |name: &'static str, range: &str, v: f64| ControlError::Param(ParamError::new(name, range, v));
        let pos = |name, v: f64| if v.is_finite() && v > 0.0 { Ok(()) } else { Err(bad(name, "(0, inf)", v)) };
        let nonneg = |name, v: f64| if v.is_finite() && v >= 0.0 { Ok(()) } else { Err(bad(name, "[0, inf)", v)) };
        pos("v_scale", self.v_scale)?;
        pos("alpha_band", self.alpha_band)?;
        pos("a_scale", self.a_scale)?;
        pos("accel_cutoff_hz", self.accel_cutoff_hz)?;
        pos("e_scale", self.e_scale)?;
        pos("e_dot_scale", self.e_dot_scale)?;
        pos("u_arc_max", self.u_arc_max)?;
        nonneg("robust_gain", self.robust_gain)?;
        pos("boundary_layer", self.boundary_layer)?;
        pos("i_limit", self.i_limit)?;
        pos("d_cutoff_hz", self.d_cutoff_hz)?;
        pos("smc.dt", self.smc.dt)?;
        pos("smc.g0", self.smc.g0)?;
        pos("smc.weight_limit", self.smc.weight_limit)?;
        nonneg("smc.leak", self.smc.leak)?;
        for i in 0..3 {
            if i < 2 {
                pos("alpha0", self.alpha0[i])?;
            } else {
                nonneg("alpha0", self.alpha0[i])?;
            }
            if !self.alpha_max[i].is_finite() {
                return Err(bad("alpha_max", "(0, inf)", self.alpha_max[i]));
            }
            // α starts at alpha0 and the law keeps it within its bound: the
            // start is what is out of range, not the bound.
            if self.alpha0[i] > self.alpha_max[i] {
                let open = if i < 2 { "(" } else { "[" };
                let range = alloc::format!("{open}0, alpha_max[{i}] = {}]", self.alpha_max[i]);
                return Err(ControlError::Param(ParamError::new(alloc::format!("alpha0[{i}]"), range, self.alpha0[i])));
            }
            nonneg("gamma", self.gamma[i])?;
        }
        nonneg("nu", self.nu)?;
        if !(self.alpha_floor.is_finite() && (0.0..=1.0).contains(&self.alpha_floor)) {
            return Err(bad("alpha_floor", "[0, 1]", self.alpha_floor));
        }
        if self.rules.inputs != self.premise.inputs() {
            let premise = match self.premise {
                Premise::Motion => "motion",
                Premise::Reference => "reference",
                Premise::Error => "error",
            };
            let range = alloc::format!("{{{}}} (the inputs of premise = \"{premise}\")", self.premise.inputs());
            return Err(ControlError::Param(ParamError::new("rules.inputs", range, self.rules.inputs)));
        }
        Ok(())
    }
}

/// The integral limit of [`GControllerParams::rule_base_off`], m·s: large
/// enough that the integral path alone can command the whole collective
/// range at any searched α3 ≥ 0.05.
pub const NO_RULES_I_LIMIT: f64 = 20.0;

/// α bounds of [`GControllerParams::rule_base_off`], from
/// `hexafly tune g-controller-no-rules`.
pub const NO_RULES_ALPHA_MAX: [f64; 3] = [3.851848388978706, 0.9443028753480989, 0.6];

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
    alpha_lo: [F; 3],
    integ: F,
    prev_e: Option<F>,
    e_dot_f: F,
    prev_ref_dot: Option<F>,
    accel_f: F,
    u_ff: F,
    guard: SampleGuard,
    last_u: F,
    /// The global trim `t` and its gain `g` (see
    /// [`GControllerParams::global_trim`]).
    trim: Trim<F>,
}

/// The global trim: one constant output with its own scalar sliding-mode
/// gain.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Trim<F> {
    value: F,
    gain: F,
}

impl<F: Real> GController<F> {
    /// A G-controller with an empty rule base; every parameter is validated here.
    pub fn new(params: GControllerParams, u_ff: f64) -> Result<Self, ControlError> {
        params.check()?;
        check_feed_forward(u_ff)?;
        let valid = params.rules.cast::<F>().check()?;
        let smc = SmcParams {
            dt: F::from_f64(params.smc.dt),
            g0: F::from_f64(params.smc.g0),
            weight_limit: F::from_f64(params.smc.weight_limit),
            leak: F::from_f64(params.smc.leak),
        };
        let u = F::from_f64(u_ff);
        Ok(Self {
            trim: Trim { value: F::ZERO, gain: F::from_f64(params.smc.g0) },
            rb: Genefis::smc(valid, smc),
            alpha: params.alpha_start().map(F::from_f64),
            alpha_lo: params.alpha_start().map(F::from_f64),
            integ: F::ZERO,
            prev_e: None,
            e_dot_f: F::ZERO,
            prev_ref_dot: None,
            accel_f: F::ZERO,
            u_ff: u,
            guard: SampleGuard::new(u_ff),
            last_u: u,
            params,
        })
    }

    /// Tell the controller another hover feed-forward `u_ff` in [0, 1]
    /// (gain scheduling by a caller that knows the mass; the ablation's
    /// trim oracle). Nothing else changes.
    pub fn set_feed_forward(&mut self, u_ff: f64) -> Result<(), ControlError> {
        check_feed_forward(u_ff)?;
        self.u_ff = F::from_f64(u_ff);
        Ok(())
    }

    /// Refuse a decoded controller (a snapshot) that this library could not
    /// have written: parameters out of range, a rule base whose buffers do
    /// not fit its size or its premise's inputs.
    pub fn check_restored(&self) -> Result<(), ControlError> {
        self.params.check()?;
        self.rb.check_shape()?;
        if self.rb.params().inputs() != self.params.premise.inputs() {
            return Err(ControlError::RuleBase(genefis::GenefisError::Snapshot(
                "the rule base's inputs do not fit the premise",
            )));
        }
        let Trim { value, gain } = self.trim;
        if !(value.is_finite() && (-F::ONE..=F::ONE).contains(&value) && gain.is_finite() && gain >= F::ZERO) {
            return Err(ControlError::RuleBase(genefis::GenefisError::Snapshot(
                "the global trim is not finite inside [-1, 1] or its gain is negative",
            )));
        }
        Ok(())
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

    /// The premise input vector; its first `premise.inputs()` entries are used.
    fn premise(&self, e: F, e_dot: F, ref_dot: F, accel: F, climb: F) -> [F; 3] {
        let p = &self.params;
        let c = F::from_f64;
        let one = F::ONE;
        let s = |x: F, scale: f64| (x / c(scale)).clamp(-one, one);
        match p.premise {
            Premise::Motion => [s(ref_dot, p.v_scale), s(accel, p.a_scale), s(climb, p.v_scale)],
            Premise::Reference => [s(ref_dot, p.v_scale), s(accel, p.a_scale), F::ZERO],
            Premise::Error => [s(e, p.e_scale), s(e_dot, p.e_dot_scale), F::ZERO],
        }
    }

    /// The global trim's step: the sliding-mode law of a rule that always
    /// fires on the regressor `[1]`, discretised as the rule base's is (the
    /// gain `g ← g − dt g² / (1 + dt g)`, then the trim with the new gain,
    /// then the leak towards G0), the trim kept inside the collective's
    /// range [−1, 1].
    fn learn_trim(&mut self, signal: F, dt: F) {
        let c = F::from_f64;
        let p = &self.params;
        let Trim { value, gain } = self.trim;
        let g = gain - dt * gain * gain / (F::ONE + dt * gain);
        let value = (value - dt * g * signal).clamp(-F::ONE, F::ONE);
        let g = g + dt * c(p.smc.leak) * (c(p.smc.g0) - g);
        if value.is_finite() && g.is_finite() && g > F::ZERO {
            self.trim = Trim { value, gain: g };
        }
    }

    /// The global trim now, collective units (subtracted from the command,
    /// as the rule base's output is).
    pub fn trim(&self) -> f64 {
        self.trim.value.to_f64()
    }

    /// One step in the controller's own float type (the [`Controller`]
    /// impl converts at the boundary).
    pub fn step_native(&mut self, h_ref: F, h_ref_dot: F, h: F, h_dot: F, dt: F) -> (F, Telemetry) {
        if let Some(t) = self.guard.intercept(h.to_f64(), self.u_ff.to_f64()) {
            return (F::from_f64(t.u), Telemetry { rules: self.rb.len(), alpha: self.alpha(), ..t });
        }
        let p = self.params;
        let c = F::from_f64;
        let dt = if dt.is_finite() && dt > F::ZERO { dt } else { c(p.smc.dt) };
        let h_ref = if h_ref.is_finite() { h_ref } else { h };
        let ref_dot = if h_ref_dot.is_finite() { h_ref_dot } else { F::ZERO };
        let e = h_ref - h;
        let rate_sensor = h_dot.is_finite();
        let e_dot = if rate_sensor {
            ref_dot - h_dot
        } else {
            let raw = match self.prev_e {
                Some(prev) => (e - prev) / dt,
                None => F::ZERO,
            };
            self.e_dot_f += (raw - self.e_dot_f) * lowpass_alpha(p.d_cutoff_hz, dt);
            self.e_dot_f
        };
        let e_dot = if e_dot.is_finite() { e_dot } else { F::ZERO };
        self.prev_e = Some(e);
        // The reference's acceleration: its rate differenced and filtered.
        let raw_acc = match self.prev_ref_dot {
            Some(prev) => (ref_dot - prev) / dt,
            None => F::ZERO,
        };
        self.prev_ref_dot = Some(ref_dot);
        self.accel_f += (raw_acc - self.accel_f) * lowpass_alpha(p.accel_cutoff_hz, dt);
        if !self.accel_f.is_finite() {
            self.accel_f = F::ZERO;
        }
        let climb = if rate_sensor { h_dot } else { ref_dot - e_dot };
        // Anti-windup: freeze ∫e while the last command was saturated in
        // the direction the error pushes.
        let saturated = (self.last_u >= F::ONE && e > F::ZERO) || (self.last_u <= F::ZERO && e < F::ZERO);
        if p.alpha_max[2] > 0.0 && !saturated {
            let lim = c(p.i_limit);
            self.integ = (self.integ + e * dt).clamp(-lim, lim);
        }
        let [a1, a2, a3] = self.alpha;
        let sigma = a1 * e + a2 * e_dot + a3 * self.integ;
        let sigma = if sigma.is_finite() { sigma } else { F::ZERO };
        // Self-organising sliding parameters (law ours): each α grows
        // exponentially at up to γ_i per second while the surface is off,
        // `α̇_i = γ_i α_i min(|s_H| / φ_α, 1) − ν α_i`, clipped to
        // [lo, α_max], where lo rises from α(0) to the working floor. The
        // growth rate does not depend on the error's size beyond φ_α, so a
        // 0.25 m step and a 3 m step wake the gains equally fast.
        let s_h = sigma / a1;
        let drive = if s_h.is_finite() { (s_h.abs() / c(p.alpha_band)).min(F::ONE) } else { F::ONE };
        for i in 0..3 {
            // From 1e-9 rather than 0, so that an α started at 0 can grow.
            let a = self.alpha[i].max(c(1e-9));
            let da = c(p.gamma[i]) * a * drive - c(p.nu) * self.alpha[i];
            let hi = c(p.alpha_max[i]);
            self.alpha[i] = (self.alpha[i] + dt * da).clamp(self.alpha_lo[i], hi);
            let floor = c(p.alpha_floor) * hi;
            if self.alpha[i] >= floor {
                self.alpha_lo[i] = self.alpha_lo[i].max(floor);
            }
        }
        let one = F::ONE;
        let umax = c(p.u_arc_max);
        let u_arc = sigma.clamp(-umax, umax);
        // The robust term: boundary-layer switching on s_H.
        let u_rob = if p.robust_gain > 0.0 && s_h.is_finite() {
            c(p.robust_gain) * (s_h / c(p.boundary_layer)).clamp(-one, one)
        } else {
            F::ZERO
        };
        let z = self.premise(e, e_dot, ref_dot, self.accel_f, climb);
        let k = p.premise.inputs();
        let u_g = if p.fuzzy { self.rb.predict(&z[..k]).unwrap_or(F::ZERO) } else { F::ZERO };
        let u_g = if u_g.is_finite() { u_g } else { F::ZERO };
        let u_g = if p.fuzzy && p.global_trim { u_g + self.trim.value } else { u_g };
        let raw = self.u_ff + u_arc + u_rob - u_g;
        let u = raw.clamp(F::ZERO, one);
        let u = if u.is_finite() { u } else { self.u_ff };
        if p.fuzzy {
            // Learn for the next sample: the consequents on the
            // conventional term as applied (the learning error), the
            // structure on σ, except while the collective is saturated in
            // the direction σ asks for: the rule base cannot make it act.
            let wound = p.freeze_saturated && ((raw > one && sigma > F::ZERO) || (raw < F::ZERO && sigma < F::ZERO));
            let error = if p.learn_saturated { u_arc } else { sigma };
            let signal = if wound { F::ZERO } else { error };
            self.rb.learner_mut().set_dt(dt);
            let _ = self.rb.learn(&z[..k], signal, sigma);
            if p.global_trim {
                self.learn_trim(signal, dt);
            }
        }
        self.last_u = u;
        self.guard.commanded(u.to_f64());
        let tel = Telemetry {
            u: u.to_f64(),
            e: e.to_f64(),
            e_dot: e_dot.to_f64(),
            sigma: sigma.to_f64(),
            u_ff: self.u_ff.to_f64(),
            u_fuzzy: -u_g.to_f64(),
            u_feedback: u_arc.to_f64(),
            u_robust: u_rob.to_f64(),
            rules: if p.fuzzy { self.rb.len() } else { 0 },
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
