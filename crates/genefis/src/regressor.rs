//! GENEFIS as an online regressor for data streams: input scaling to
//! [−1, 1] (ranges given, or learned online as running min/max), then the
//! rule base with FWGRLS consequents.

use crate::algorithm::{Genefis, StepInfo};
use crate::consequent::{Fwgrls, FwgrlsParams};
use crate::error::GenefisError;
use crate::hyperparams::GenefisParams;
use crate::real::Real;
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

/// How raw inputs are mapped to the rule base's [−1, 1] box.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Scaling<F> {
    /// Running min/max of the inputs seen while learning.
    Online,
    /// Declared `(min, max)` per input, `min < max`.
    Fixed(Vec<(F, F)>),
}

/// An online regressor: `learn_one` (test-then-train) and `predict`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Regressor<F> {
    model: Genefis<F, Fwgrls<F>>,
    lo: Vec<F>,
    hi: Vec<F>,
    online: bool,
    seen: bool,
    z: Vec<F>,
}

impl<F: Real> Regressor<F> {
    /// A regressor; the hyper-parameters and ranges are validated here.
    pub fn new(params: GenefisParams<F>, fw: FwgrlsParams<F>, scaling: Scaling<F>) -> Result<Self, GenefisError> {
        let valid = params.check()?;
        let k = valid.inputs();
        let (lo, hi, online) = match scaling {
            Scaling::Online => (vec![F::ZERO; k], vec![F::ZERO; k], true),
            Scaling::Fixed(r) => {
                if r.len() != k {
                    return Err(GenefisError::Dimension { expected: k, got: r.len() });
                }
                for (j, &(a, b)) in r.iter().enumerate() {
                    if !(a.is_finite() && b.is_finite() && a < b) {
                        return Err(GenefisError::Param {
                            name: "ranges",
                            range: format!("min < max, both finite (input {j})"),
                            value: format!("({}, {})", a.to_f64(), b.to_f64()),
                        });
                    }
                }
                (r.iter().map(|x| x.0).collect(), r.iter().map(|x| x.1).collect(), false)
            }
        };
        Ok(Self { model: Genefis::fwgrls(valid, fw), lo, hi, online, seen: !online, z: vec![F::ZERO; k] })
    }

    /// The underlying rule base.
    pub fn model(&self) -> &Genefis<F, Fwgrls<F>> {
        &self.model
    }

    fn scale(&mut self, x: &[F], learn: bool) -> Result<(), GenefisError> {
        let k = self.z.len();
        if x.len() != k {
            return Err(GenefisError::Dimension { expected: k, got: x.len() });
        }
        if learn && self.online {
            for j in 0..k {
                if !x[j].is_finite() {
                    continue;
                }
                if !self.seen {
                    self.lo[j] = x[j];
                    self.hi[j] = x[j];
                } else {
                    self.lo[j] = self.lo[j].min(x[j]);
                    self.hi[j] = self.hi[j].max(x[j]);
                }
            }
            self.seen = true;
        }
        let two = F::from_f64(2.0);
        for j in 0..k {
            let span = self.hi[j] - self.lo[j];
            self.z[j] = if span > F::ZERO && span.is_finite() {
                (two * (x[j] - self.lo[j]) / span - F::ONE).clamp(-F::ONE, F::ONE)
            } else {
                F::ZERO
            };
        }
        Ok(())
    }

    /// Predict, then learn from `(x, y)`; returns the prediction made before
    /// the update (prequential, test-then-train).
    pub fn learn_one(&mut self, x: &[F], y: F) -> Result<(F, StepInfo<F>), GenefisError> {
        self.scale(x, true)?;
        let z = core::mem::take(&mut self.z);
        let pred = self.model.predict(&z);
        let out = pred.and_then(|p| self.model.learn(&z, y, y - p).map(|i| (p, i)));
        self.z = z;
        out
    }

    /// Predict at `x` with the model frozen.
    pub fn predict(&mut self, x: &[F]) -> Result<F, GenefisError> {
        self.scale(x, false)?;
        let z = core::mem::take(&mut self.z);
        let out = self.model.predict(&z);
        self.z = z;
        out
    }
}
