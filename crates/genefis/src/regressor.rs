//! GENEFIS as an online regressor for data streams: input scaling to
//! [−1, 1] (ranges given, or learned online as running min/max with an
//! exact re-mapping of the model whenever a range grows), then the rule
//! base with FWGRLS consequents.

use crate::algorithm::{Genefis, StepInfo};
use crate::consequent::{Fwgrls, FwgrlsParams};
use crate::error::{GenefisError, ParamError};
use crate::hyperparams::GenefisParams;
use crate::real::Real;
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

/// How raw inputs are mapped to the rule base's [−1, 1] box.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Scaling<F> {
    /// Running min/max of the inputs seen while learning. When a range
    /// grows, every centre, covariance and consequent (and each rule's
    /// least-squares information) is re-mapped to the new coordinates, so
    /// no rule moves in the raw input space and predictions do not change.
    Online,
    /// Running min/max without re-mapping: rules placed early drift in the
    /// raw input space as the ranges grow (the behaviour before the
    /// re-mapping; kept for the ablation).
    OnlineUnmapped,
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
    remap: bool,
    seen: bool,
    z: Vec<F>,
    a: Vec<F>,
    b: Vec<F>,
    /// Range of the targets learned so far (`None` before the first).
    y_range: Option<(F, F)>,
}

impl<F: Real> Regressor<F> {
    /// Refuse a regressor whose buffers do not fit its inputs (a damaged
    /// snapshot): [`Genefis::check_shape`] and the scaling's k-vectors.
    pub fn check_shape(&self) -> Result<(), GenefisError> {
        self.model.check_shape()?;
        let k = self.model.params().inputs();
        if [self.lo.len(), self.hi.len(), self.z.len(), self.a.len(), self.b.len()].iter().any(|&l| l != k) {
            return Err(GenefisError::Snapshot("the input scaling does not fit k"));
        }
        Ok(())
    }

    /// A regressor; the hyper-parameters and ranges are validated here.
    pub fn new(params: GenefisParams<F>, fw: FwgrlsParams<F>, scaling: Scaling<F>) -> Result<Self, GenefisError> {
        let valid = params.check()?;
        fw.check()?;
        let k = valid.inputs();
        let remap = !matches!(scaling, Scaling::OnlineUnmapped);
        let (lo, hi, online) = match scaling {
            Scaling::Online | Scaling::OnlineUnmapped => (vec![F::ZERO; k], vec![F::ZERO; k], true),
            Scaling::Fixed(r) => {
                if r.len() != k {
                    return Err(GenefisError::Dimension { expected: k, got: r.len() });
                }
                for (j, &(a, b)) in r.iter().enumerate() {
                    if !(a.is_finite() && b.is_finite() && a < b) {
                        return Err(GenefisError::Param(ParamError::new(
                            "ranges",
                            format!("min < max, both finite (input {j})"),
                            format!("({}, {})", a.to_f64(), b.to_f64()),
                        )));
                    }
                }
                (r.iter().map(|x| x.0).collect(), r.iter().map(|x| x.1).collect(), false)
            }
        };
        Ok(Self {
            model: Genefis::fwgrls(valid, fw),
            lo,
            hi,
            online,
            remap,
            seen: !online,
            z: vec![F::ZERO; k],
            a: vec![F::ONE; k],
            b: vec![F::ZERO; k],
            y_range: None,
        })
    }

    /// The underlying rule base.
    pub fn model(&self) -> &Genefis<F, Fwgrls<F>> {
        &self.model
    }

    /// The current input ranges `(min, max)` per input.
    pub fn ranges(&self) -> impl Iterator<Item = (F, F)> + '_ {
        self.lo.iter().copied().zip(self.hi.iter().copied())
    }

    fn scale(&mut self, x: &[F], learn: bool) -> Result<(), GenefisError> {
        let k = self.z.len();
        if x.len() != k {
            return Err(GenefisError::Dimension { expected: k, got: x.len() });
        }
        if learn && self.online {
            let half = F::from_f64(0.5);
            let mut grew = false;
            for j in 0..k {
                self.a[j] = F::ONE;
                self.b[j] = F::ZERO;
                if !x[j].is_finite() {
                    continue;
                }
                if !self.seen {
                    self.lo[j] = x[j];
                    self.hi[j] = x[j];
                    continue;
                }
                let (lo, hi) = (self.lo[j].min(x[j]), self.hi[j].max(x[j]));
                if lo == self.lo[j] && hi == self.hi[j] {
                    continue;
                }
                // z = (x − m)/h → z' = (x − m')/h' = a z + b with
                // a = h/h', b = (m − m')/h'. A range that was a single
                // point carried no scale: keep a = 1 there (every sample so
                // far sat at z = 0, and maps to z' = b).
                let (m, h) = ((self.lo[j] + self.hi[j]) * half, (self.hi[j] - self.lo[j]) * half);
                let (m2, h2) = ((lo + hi) * half, (hi - lo) * half);
                self.a[j] = if h > F::ZERO { h / h2 } else { F::ONE };
                self.b[j] = (m - m2) / h2;
                self.lo[j] = lo;
                self.hi[j] = hi;
                grew = true;
            }
            if grew && self.remap && (0..k).all(|j| self.a[j] > F::ZERO && self.a[j].is_finite()) {
                self.model.rescale(&self.a, &self.b);
            }
            self.seen = true;
        }
        let two = F::from_f64(2.0);
        for j in 0..k {
            let span = self.hi[j] - self.lo[j];
            // Unclipped: the rule base clips premises and consequents itself.
            self.z[j] =
                if span > F::ZERO && span.is_finite() { two * (x[j] - self.lo[j]) / span - F::ONE } else { F::ZERO };
        }
        Ok(())
    }

    /// The output bound: the targets learned so far span `[lo, hi]`; a
    /// prediction is kept inside `[lo − (hi − lo), hi + (hi − lo)]`. A
    /// rule far from its data extrapolates its linear model, and a young
    /// rule's slopes can rest on a few nearly collinear samples: on a
    /// smooth two-input stream, sample 11 was predicted at 37.6 for targets
    /// within ±1.5. Learning still sees the unbounded prediction's error.
    fn bound(&self, p: F) -> F {
        match self.y_range {
            Some((lo, hi)) if p.is_finite() => {
                let span = hi - lo;
                p.clamp(lo - span, hi + span)
            }
            _ => p,
        }
    }

    /// Predict, then learn from `(x, y)`; returns the prediction made before
    /// the update (prequential, test-then-train). A target or input beyond
    /// [`crate::MAX_MAGNITUDE`] (or, in `f32`, beyond 1e15) is refused: its
    /// square overflows least squares and every later prediction would be
    /// NaN.
    pub fn learn_one(&mut self, x: &[F], y: F) -> Result<(F, StepInfo<F>), GenefisError> {
        let bound = if F::from_f64(crate::MAX_MAGNITUDE).is_finite() { crate::MAX_MAGNITUDE } else { 1e15 };
        let lim = F::from_f64(bound);
        let big = |v: F| v.is_finite() && v.abs() > lim;
        if big(y) || x.iter().any(|&v| big(v)) {
            let (name, v) = if big(y) { ("y", y) } else { ("x", x.iter().copied().find(|&v| big(v)).unwrap_or(y)) };
            return Err(GenefisError::Param(crate::ParamError::new(
                name,
                format!("[-{bound:e}, {bound:e}] (a larger value overflows the squares of least squares)"),
                hexafly_param::short(v.to_f64()),
            )));
        }
        self.scale(x, true)?;
        let z = core::mem::take(&mut self.z);
        let pred = self.model.predict(&z);
        let out = pred.and_then(|p| self.model.learn(&z, y, y - p).map(|i| (self.bound(p), i)));
        self.z = z;
        if out.is_ok() && y.is_finite() {
            self.y_range = Some(match self.y_range {
                Some((lo, hi)) => (lo.min(y), hi.max(y)),
                None => (y, y),
            });
        }
        out
    }

    /// Predict at `x` with the model frozen.
    pub fn predict(&mut self, x: &[F]) -> Result<F, GenefisError> {
        self.scale(x, false)?;
        let z = core::mem::take(&mut self.z);
        let out = self.model.predict(&z).map(|p| self.bound(p));
        self.z = z;
        out
    }
}
