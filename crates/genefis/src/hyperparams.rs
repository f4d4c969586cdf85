//! Hyper-parameters: an unchecked [`GenefisParams`] that [`GenefisParams::check`]
//! turns into [`GenefisValidParams`] (the linfa pattern), so that an invalid
//! value is refused once, with its name and range.

use crate::error::{GenefisError, ParamError};
use crate::real::Real;
use alloc::format;

/// How the rule base decides to add a rule (`docs/learner.md`, "Each sample" 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Growth {
    /// [ours, default] The error trigger fired **and** the sample is novel:
    /// no rule is within `coverage` Mahalanobis distance of it. A new rule
    /// takes the winner's covariance shape (its volume kept inside
    /// [V_min, V_max]); at R_max the rule base makes room (merge or replace).
    Novelty,
    /// \[paper\] The error trigger fired and the datum significance
    /// `D = det(Σ*)^k / (Σ det(Σ_i)^k + det(Σ*)^k) ≥ g`, with the
    /// ε-completeness diagonal candidate; growth stops at R_max.
    PaperLiteral,
}

/// How rules are pruned (`docs/learner.md`, "Each sample" 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Pruning {
    /// [ours, default] A rule older than N_min is removed when its mean
    /// normalised firing since birth, `Σ_t λ_i(t) / age_i` (its share of the
    /// data it has covered), is below `k_e / R`: a relative test, in no
    /// output unit, that a newborn rule cannot move.
    Utility,
    /// \[paper\] Extended rule significance `E_i = |η_i| det(Σ_i)^k / Σ det(Σ_l)^k ≤ k_e`.
    PaperErs,
    /// No pruning.
    Off,
}

/// Unchecked hyper-parameters of the rule base (`docs/learner.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GenefisParams<F> {
    /// Number of (scaled) inputs k.
    pub inputs: usize,
    /// Most rules the base may hold, R_max (default 32).
    pub r_max: usize,
    /// Growth test (default [`Growth::Novelty`]).
    pub growth: Growth,
    /// Novelty radius: a sample is novel when its Mahalanobis distance
    /// `sqrt((Z − C_i) Σ_i⁻¹ (Z − C_i)ᵀ)` to every rule exceeds this (default 1.5).
    pub coverage: F,
    /// Datum-significance threshold g ∈ (0, 1] of [`Growth::PaperLiteral`] (default 0.1).
    pub g: F,
    /// Pruning test (default [`Pruning::Utility`]).
    pub pruning: Pruning,
    /// Pruning threshold (default `None`: 0.1 for [`Pruning::Utility`],
    /// a fraction of the average share `1/R`; 0.1 g for [`Pruning::PaperErs`]).
    pub k_e: Option<F>,
    /// Width σ0 of the first rule (default 0.5).
    pub sigma0: F,
    /// Resolution σ_r: every rule's covariance is its data estimate plus
    /// `σ_r² I` (in scaled units at the rule's birth; it scales with the
    /// rule when the input ranges grow), and a new rule of
    /// [`Growth::Novelty`] starts at that width. It keeps rules from
    /// collapsing onto the few samples they have seen and makes
    /// neighbours overlap (default 0.15; 0 in the paper-literal set).
    pub resolution: F,
    /// Bound on the consequents' inputs: premises see the scaled input
    /// clipped to [−1, 1], the linear consequents `[1, Z]` see it clipped to
    /// [−L, L], so a model extrapolates linearly up to L (default 4: one and
    /// a half box widths beyond the known range; 1 in the paper-literal set).
    pub extrapolation: F,
    /// Smallest width of a new rule σ_min (default 1e-3).
    pub sigma_min: F,
    /// ε-completeness level of a [`Growth::PaperLiteral`] candidate's width (default 0.5).
    pub epsilon: F,
    /// Age grace in samples: a younger rule is never pruned, replaced or
    /// merged, N_min (default 20).
    pub n_min: u32,
    /// Largest `det Σ` a premise may have (default `None`: `(0.2²)^k`, a
    /// standard deviation of a tenth of the scaled box [−1, 1] per input).
    pub v_max: Option<F>,
    /// Smallest `det Σ` a premise update may produce (default `None`: σ_min^(2k)).
    pub v_min: Option<F>,
    /// Memory of the growth trigger's error statistics, samples: 0 keeps the
    /// exact running mean and variance of `docs/learner.md` ("Each sample" 2) (default);
    /// `n > 0` makes them exponential with weight `1/n` once `n` samples are in.
    pub error_window: u32,
    /// Memory of each rule's utility (its mean normalised firing),
    /// samples: the exact mean since birth while a rule is younger, then
    /// exponential with weight `1/n`, so that a rule whose region the data
    /// has left loses its utility and can be pruned or replaced (default
    /// 1000; 0 keeps the mean since birth forever, which a rule that was
    /// busy once never loses).
    pub utility_window: u32,
    /// Premise input weighting (ours; default on, off in the paper-literal
    /// set): each input's distance in the rule firing, the novelty test and
    /// the merge test is multiplied by `ω_j = ρ_j / (Π_l ρ_l)^(1/k)`,
    /// `ρ_j = max(sqrt(s_j / max_l s_l), 0.1)`, where `s_j` is the spread
    /// (support-weighted standard deviation over the rules) of the
    /// consequent slope along input j, in scaled units. An input whose
    /// slope is the same in every rule acts linearly, so the rules need not
    /// partition it: they stretch along it and spend their resolution on
    /// the inputs where the function bends. The geometric-mean
    /// normalisation moves resolution between inputs without changing the
    /// overall scale of the distances. Updated after every sample.
    pub input_weighting: bool,
}

impl<F: Real> GenefisParams<F> {
    /// The one default parameter set for `inputs` inputs (regression and
    /// the suite use it unchanged).
    pub fn new(inputs: usize) -> Self {
        Self {
            inputs,
            r_max: 32,
            growth: Growth::Novelty,
            coverage: F::from_f64(1.5),
            g: F::from_f64(0.1),
            pruning: Pruning::Utility,
            k_e: None,
            sigma0: F::from_f64(0.5),
            resolution: F::from_f64(0.15),
            extrapolation: F::from_f64(4.0),
            sigma_min: F::from_f64(1e-3),
            epsilon: F::from_f64(0.5),
            n_min: 20,
            v_max: None,
            v_min: None,
            error_window: 0,
            utility_window: 1000,
            input_weighting: true,
        }
    }

    /// The paper-literal mechanisms, for comparison: datum-significance
    /// growth with `det^k` that stops at R_max, ERS pruning with
    /// `k_e = 0.1 g`, and `V_max = 2^k` (the whole scaled box).
    pub fn paper_literal(inputs: usize) -> Self {
        Self {
            growth: Growth::PaperLiteral,
            pruning: Pruning::PaperErs,
            r_max: 16,
            resolution: F::ZERO,
            extrapolation: F::ONE,
            v_max: Some(F::from_f64(libm::pow(2.0, inputs as f64))),
            input_weighting: false,
            ..Self::new(inputs)
        }
    }

    /// The same parameters in another float type.
    pub fn cast<G: Real>(&self) -> GenefisParams<G> {
        let c = |x: F| G::from_f64(x.to_f64());
        GenefisParams {
            inputs: self.inputs,
            r_max: self.r_max,
            growth: self.growth,
            coverage: c(self.coverage),
            g: c(self.g),
            pruning: self.pruning,
            k_e: self.k_e.map(c),
            sigma0: c(self.sigma0),
            resolution: c(self.resolution),
            extrapolation: c(self.extrapolation),
            sigma_min: c(self.sigma_min),
            epsilon: c(self.epsilon),
            n_min: self.n_min,
            v_max: self.v_max.map(c),
            v_min: self.v_min.map(c),
            error_window: self.error_window,
            utility_window: self.utility_window,
            input_weighting: self.input_weighting,
        }
    }

    /// Validate: `k ∈ [1, 64]`, `R_max ∈ [1, 4096]`, `g ∈ (0, 1]`,
    /// `coverage > 0`, `k_e ∈ [0, 1)` ([`Pruning::Utility`]) or `[0, g)`
    /// ([`Pruning::PaperErs`]), `σ0 > 0`, `σ_min > 0`, `ε ∈ (0, 1)`,
    /// `0 < V_min < V_max`.
    pub fn check(self) -> Result<GenefisValidParams<F>, GenefisError> {
        let err =
            |name: &'static str, range: &str, value: f64| GenefisError::Param(ParamError::new(name, range, value));
        let f = |x: F| x.to_f64();
        if self.inputs == 0 || self.inputs > 64 {
            return Err(err("inputs", "[1, 64]", self.inputs as f64));
        }
        if self.r_max == 0 || self.r_max > 4096 {
            return Err(err("r_max", "[1, 4096]", self.r_max as f64));
        }
        let g = f(self.g);
        if !(g > 0.0 && g <= 1.0) {
            return Err(err("g", "(0, 1]", g));
        }
        let cov = f(self.coverage);
        if !(cov > 0.0 && cov.is_finite()) {
            return Err(err("coverage", "(0, inf)", cov));
        }
        let k_e = match self.pruning {
            Pruning::PaperErs => {
                let k_e = self.k_e.unwrap_or(self.g * F::from_f64(0.1));
                if !(f(k_e) >= 0.0 && f(k_e) < g) {
                    return Err(GenefisError::Param(ParamError::new("k_e", format!("[0, g = {g})"), f(k_e))));
                }
                k_e
            }
            _ => {
                let k_e = self.k_e.unwrap_or(F::from_f64(0.1));
                if !(f(k_e) >= 0.0 && f(k_e) < 1.0) {
                    return Err(err("k_e", "[0, 1)", f(k_e)));
                }
                k_e
            }
        };
        if !(f(self.sigma0) > 0.0 && self.sigma0.is_finite()) {
            return Err(err("sigma0", "(0, inf)", f(self.sigma0)));
        }
        let res = f(self.resolution);
        let res_ok = match self.growth {
            Growth::Novelty => res > 0.0,
            Growth::PaperLiteral => res >= 0.0,
        };
        if !(res_ok && res.is_finite()) {
            let range = if self.growth == Growth::Novelty { "(0, inf) with novelty growth" } else { "[0, inf)" };
            return Err(err("resolution", range, res));
        }
        let ext = f(self.extrapolation);
        if !(ext >= 1.0 && ext.is_finite()) {
            return Err(err("extrapolation", "[1, inf)", ext));
        }
        if !(f(self.sigma_min) > 0.0 && self.sigma_min.is_finite()) {
            return Err(err("sigma_min", "(0, inf)", f(self.sigma_min)));
        }
        let eps = f(self.epsilon);
        if !(eps > 0.0 && eps < 1.0) {
            return Err(err("epsilon", "(0, 1)", eps));
        }
        let k = self.inputs as f64;
        let v_max = self.v_max.map(f).unwrap_or(libm::pow(0.2 * 0.2, k));
        let v_min = self.v_min.map(f).unwrap_or(libm::pow(f(self.sigma_min), 2.0 * k));
        if !(v_max > 0.0 && v_max.is_finite()) {
            return Err(err("v_max", "(0, inf)", v_max));
        }
        if !(v_min > 0.0 && v_min < v_max) {
            return Err(GenefisError::Param(ParamError::new("v_min", format!("(0, v_max = {v_max})"), v_min)));
        }
        Ok(GenefisValidParams {
            inputs: self.inputs,
            r_max: self.r_max,
            growth: self.growth,
            coverage2: self.coverage * self.coverage,
            g: self.g,
            pruning: self.pruning,
            k_e,
            sigma0: self.sigma0,
            resolution2: self.resolution * self.resolution,
            extrapolation: self.extrapolation,
            sigma_min: self.sigma_min,
            width_divisor: F::from_f64(libm::sqrt(libm::log(1.0 / eps))),
            n_min: self.n_min,
            ln_v_max: F::from_f64(libm::log(v_max)),
            ln_v_min: F::from_f64(libm::log(v_min)),
            root_v_min_lo: libm::sqrt(v_min) * (1.0 - VOLUME_MARGIN),
            root_v_max_hi: libm::sqrt(v_max) * (1.0 + VOLUME_MARGIN),
            error_window: self.error_window,
            utility_window: self.utility_window,
            input_weighting: self.input_weighting,
        })
    }
}

/// Relative margin of the volume shortcut (`root_v_min_lo`,
/// `root_v_max_hi`): 1e-4 in `√det` is 2e-4 in `ln det`, far above the
/// rounding of a logarithm (f32: about 4e-6 at |ln det| = 30).
pub const VOLUME_MARGIN: f64 = 1e-4;

/// Validated hyper-parameters (only [`GenefisParams::check`] makes them).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GenefisValidParams<F> {
    pub(crate) inputs: usize,
    pub(crate) r_max: usize,
    pub(crate) growth: Growth,
    /// `coverage²`, compared with the Mahalanobis form `d Σ⁻¹ dᵀ`.
    pub(crate) coverage2: F,
    pub(crate) g: F,
    pub(crate) pruning: Pruning,
    pub(crate) k_e: F,
    pub(crate) sigma0: F,
    /// `σ_r²`.
    pub(crate) resolution2: F,
    pub(crate) extrapolation: F,
    pub(crate) sigma_min: F,
    /// `sqrt(ln(1/ε))`.
    pub(crate) width_divisor: F,
    pub(crate) n_min: u32,
    pub(crate) ln_v_max: F,
    pub(crate) ln_v_min: F,
    /// `√V_min (1 − m)` and `√V_max (1 + m)`, m = [`VOLUME_MARGIN`]: a
    /// Cholesky diagonal product (`√det Σ`, compared in f64) outside them is outside
    /// [V_min, V_max] whatever the logarithm's rounding, so the premise
    /// update can refuse it without taking the logarithm. 0 (a snapshot
    /// from before these fields) turns the shortcut off.
    #[cfg_attr(feature = "serde", serde(default))]
    pub(crate) root_v_min_lo: f64,
    #[cfg_attr(feature = "serde", serde(default))]
    pub(crate) root_v_max_hi: f64,
    pub(crate) error_window: u32,
    pub(crate) utility_window: u32,
    pub(crate) input_weighting: bool,
}

impl<F: Real> GenefisValidParams<F> {
    /// Number of inputs k.
    pub fn inputs(&self) -> usize {
        self.inputs
    }
    /// R_max.
    pub fn r_max(&self) -> usize {
        self.r_max
    }
    /// Datum-significance threshold g.
    pub fn g(&self) -> F {
        self.g
    }
    /// Pruning threshold k_e.
    pub fn k_e(&self) -> F {
        self.k_e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::string::ToString;

    #[test]
    fn invalid_values_are_named_with_their_range() {
        let e = GenefisParams { g: 1.5, ..GenefisParams::<f64>::new(2) }.check().unwrap_err();
        assert_eq!(e.to_string(), "g should be in (0, 1], but is 1.5");
        let e = GenefisParams { k_e: Some(0.2), ..GenefisParams::<f64>::paper_literal(2) }.check().unwrap_err();
        assert_eq!(e.to_string(), "k_e should be in [0, g = 0.1), but is 0.2");
        let e = GenefisParams { k_e: Some(1.5), ..GenefisParams::<f64>::new(2) }.check().unwrap_err();
        assert_eq!(e.to_string(), "k_e should be in [0, 1), but is 1.5");
        let e = GenefisParams { coverage: -1.0, ..GenefisParams::<f64>::new(2) }.check().unwrap_err();
        assert_eq!(e.to_string(), "coverage should be in (0, inf), but is -1");
        let e = GenefisParams { r_max: 0, ..GenefisParams::<f64>::new(2) }.check().unwrap_err();
        assert!(e.to_string().starts_with("r_max should be in [1, 4096]"));
        let e = GenefisParams { sigma0: 0.0, ..GenefisParams::<f64>::new(2) }.check().unwrap_err();
        assert!(e.to_string().starts_with("sigma0"));
        assert!(GenefisParams::<f64>::new(2).check().is_ok());
        assert!(GenefisParams::<f32>::new(4).check().is_ok());
    }
}
