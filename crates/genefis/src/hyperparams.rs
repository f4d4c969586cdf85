//! Hyper-parameters: an unchecked [`GenefisParams`] that [`GenefisParams::check`]
//! turns into [`GenefisValidParams`] (the linfa pattern), so that an invalid
//! value is refused once, with its name and range.

use crate::error::GenefisError;
use crate::real::Real;
use alloc::format;
use alloc::string::ToString;

/// Unchecked hyper-parameters of the rule base (ALGORITHM.md §1 defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GenefisParams<F> {
    /// Number of (scaled) inputs k.
    pub inputs: usize,
    /// Most rules the base may hold, R_max (default 16).
    pub r_max: usize,
    /// Datum-significance threshold g ∈ (0, 1] (default 0.1).
    pub g: F,
    /// Pruning threshold k_e < g (default `None`: 0.1 g).
    pub k_e: Option<F>,
    /// Width σ0 of the first rule (default 0.5).
    pub sigma0: F,
    /// Smallest width of a new rule σ_min (default 1e-3).
    pub sigma_min: F,
    /// ε-completeness level of a new rule's width (default 0.5).
    pub epsilon: F,
    /// Minimum age in samples before a rule may be pruned, N_min (default 20).
    pub n_min: u32,
    /// Largest `det Σ` a premise update may produce (default `None`: 2^k,
    /// the volume of the scaled input box [−1, 1]^k).
    pub v_max: Option<F>,
    /// Smallest `det Σ` a premise update may produce (default `None`: σ_min^(2k)).
    pub v_min: Option<F>,
}

impl<F: Real> GenefisParams<F> {
    /// The defaults for `inputs` inputs.
    pub fn new(inputs: usize) -> Self {
        Self {
            inputs,
            r_max: 16,
            g: F::from_f64(0.1),
            k_e: None,
            sigma0: F::from_f64(0.5),
            sigma_min: F::from_f64(1e-3),
            epsilon: F::from_f64(0.5),
            n_min: 20,
            v_max: None,
            v_min: None,
        }
    }

    /// The preset for online regression (`hexafly learn`, the regressor
    /// tests): the defaults, except a pruning threshold `k_e = 1e-6` and a
    /// size bound `V_max = (0.18²)^k` (each rule's standard deviation about
    /// 9 % of the scaled box). With the spec defaults (`k_e = 0.1 g`,
    /// `V_max = 2^k`) the first rule absorbs the whole stream (it wins every
    /// posterior through its support prior) and ERS pruning then keeps two or
    /// three rules; see the GENEFIS issue note for the figures.
    pub fn regression(inputs: usize) -> Self {
        Self {
            k_e: Some(F::from_f64(1e-6)),
            v_max: Some(F::from_f64(libm::pow(0.18 * 0.18, inputs as f64))),
            ..Self::new(inputs)
        }
    }

    /// Validate: `g ∈ (0, 1]`, `0 ≤ k_e < g`, `R_max ≥ 1`, `σ0 > 0`,
    /// `σ_min > 0`, `ε ∈ (0, 1)`, `k ≥ 1`, `0 < V_min < V_max`.
    pub fn check(self) -> Result<GenefisValidParams<F>, GenefisError> {
        let err = |name: &'static str, range: &str, value: f64| GenefisError::Param {
            name,
            range: range.to_string(),
            value: format!("{value}"),
        };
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
        let k_e = self.k_e.unwrap_or(self.g * F::from_f64(0.1));
        if !(f(k_e) >= 0.0 && f(k_e) < g) {
            return Err(GenefisError::Param {
                name: "k_e",
                range: format!("[0, g = {g})"),
                value: format!("{}", f(k_e)),
            });
        }
        if !(f(self.sigma0) > 0.0 && self.sigma0.is_finite()) {
            return Err(err("sigma0", "(0, inf)", f(self.sigma0)));
        }
        if !(f(self.sigma_min) > 0.0 && self.sigma_min.is_finite()) {
            return Err(err("sigma_min", "(0, inf)", f(self.sigma_min)));
        }
        let eps = f(self.epsilon);
        if !(eps > 0.0 && eps < 1.0) {
            return Err(err("epsilon", "(0, 1)", eps));
        }
        let k = self.inputs as f64;
        let v_max = self.v_max.map(f).unwrap_or(libm::pow(2.0, k));
        let v_min = self.v_min.map(f).unwrap_or(libm::pow(f(self.sigma_min), 2.0 * k));
        if !(v_max > 0.0 && v_max.is_finite()) {
            return Err(err("v_max", "(0, inf)", v_max));
        }
        if !(v_min > 0.0 && v_min < v_max) {
            return Err(GenefisError::Param {
                name: "v_min",
                range: format!("(0, v_max = {v_max})"),
                value: format!("{v_min}"),
            });
        }
        Ok(GenefisValidParams {
            inputs: self.inputs,
            r_max: self.r_max,
            g: self.g,
            k_e,
            sigma0: self.sigma0,
            sigma_min: self.sigma_min,
            width_divisor: F::from_f64(libm::sqrt(libm::log(1.0 / eps))),
            n_min: self.n_min,
            ln_v_max: F::from_f64(libm::log(v_max)),
            ln_v_min: F::from_f64(libm::log(v_min)),
        })
    }
}

/// Validated hyper-parameters (only [`GenefisParams::check`] makes them).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GenefisValidParams<F> {
    pub(crate) inputs: usize,
    pub(crate) r_max: usize,
    pub(crate) g: F,
    pub(crate) k_e: F,
    pub(crate) sigma0: F,
    pub(crate) sigma_min: F,
    /// `sqrt(ln(1/ε))`.
    pub(crate) width_divisor: F,
    pub(crate) n_min: u32,
    pub(crate) ln_v_max: F,
    pub(crate) ln_v_min: F,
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
        let e = GenefisParams { k_e: Some(0.2), ..GenefisParams::<f64>::new(2) }.check().unwrap_err();
        assert_eq!(e.to_string(), "k_e should be in [0, g = 0.1), but is 0.2");
        let e = GenefisParams { r_max: 0, ..GenefisParams::<f64>::new(2) }.check().unwrap_err();
        assert!(e.to_string().starts_with("r_max should be in [1, 4096]"));
        let e = GenefisParams { sigma0: 0.0, ..GenefisParams::<f64>::new(2) }.check().unwrap_err();
        assert!(e.to_string().starts_with("sigma0"));
        assert!(GenefisParams::<f64>::new(2).check().is_ok());
        assert!(GenefisParams::<f32>::new(4).check().is_ok());
    }
}
