//! GENEFIS as an online regressor for data streams: input scaling to
//! [−1, 1] (ranges given, or learned online as running min/max with an
//! exact re-mapping of the model whenever a range grows), then the rule
//! base with FWGRLS consequents.

use crate::algorithm::{Genefis, StepInfo};
use crate::consequent::{Fwgrls, FwgrlsParams};
use crate::error::{GenefisError, ParamError};
use crate::hyperparams::GenefisParams;
use crate::linear::Linear;
use crate::real::Real;
use crate::relevance::Relevance;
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

/// The samples a global refit reads and when it runs
/// ([`Regressor::with_global_refit`]); off by default (all zero, empty).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Refit<F> {
    /// Samples between refits (0: off).
    period: usize,
    /// The last `window` samples are kept and refit on.
    window: usize,
    /// Inputs (`window × k`, a ring) and targets of the kept samples.
    xs: Vec<F>,
    ys: Vec<F>,
    /// Samples kept, and where the next one goes.
    len: usize,
    head: usize,
    /// Samples learned since the last refit.
    since: usize,
    /// Refits installed so far.
    done: u64,
    /// Recent mean squared prequential error of the output with the
    /// jointly fitted consequents and with the rules' own (exponential,
    /// [`REFIT_SELECT_WINDOW`] samples).
    err_global: f64,
    err_local: f64,
    /// The output's change detector, on its absolute prequential errors.
    #[cfg_attr(feature = "serde", serde(default))]
    change: Detector,
    /// Changes detected so far.
    #[cfg_attr(feature = "serde", serde(default))]
    changes: u64,
}

impl<F> Refit<F> {
    /// Forget the kept samples and start the count to the next refit
    /// afresh (they were of an old function, or of an old rule base).
    fn drop_kept(&mut self) {
        self.len = 0;
        self.head = 0;
        self.since = 0;
    }

    /// Whether the kept samples fit `k` inputs and the window (a decoded
    /// snapshot is checked with it).
    fn fits(&self, k: usize) -> bool {
        let off = self.period == 0 && self.window == 0 && self.xs.is_empty() && self.ys.is_empty() && self.len == 0;
        off || (self.window > 0
            && self.window.checked_mul(k) == Some(self.xs.len())
            && self.ys.len() == self.window
            && self.len <= self.window
            && self.head < self.window)
    }
}

/// A global refit waits until its window holds this many samples per
/// consequent parameter (`R (k + 1)` parameters): with fewer, a refit of
/// every consequent at once overfits and the prequential error rises
/// (measured in issue 26's notes).
pub const REFIT_SAMPLES_PER_PARAMETER: usize = 10;

/// Memory, in samples, of the two recent errors that choose the output's
/// consequents: the jointly fitted ones while their recent error is no
/// larger than the rules' own, else the rules' own. After a change of the
/// function the rules' own relearn first (their change detector), and the
/// output follows them until a refit on the new data wins again.
pub const REFIT_SELECT_WINDOW: f64 = 64.0;

/// Windows, in samples, of the refit's change detector: a change of the
/// function is declared when the output's recent mean absolute prequential
/// error (over the fast window) exceeds √`drift_ratio` (FWGRLS's ratio of
/// squared residuals, 3) times its long-run one (over the slow window). The kept samples then restart and
/// the fitted consequents are dropped, so that the next refit reads only
/// samples after the change. The windows are four times a rule's
/// (`drift_fast` 16, `drift_slow` 256): at a rule's, the detector fired about
/// once a run on the stationary streams of the suite and cost Mackey–Glass
/// its refit gain; at these, it fired on none of them (issue 26's notes).
pub const REFIT_CHANGE_FAST: f64 = 64.0;
/// See [`REFIT_CHANGE_FAST`].
pub const REFIT_CHANGE_SLOW: f64 = 1024.0;
/// The refit's change detector reads absolute errors clipped at this many
/// times their long-run mean: without the clip, single bursts of
/// heavy-tailed noise (Student-t, ν = 2) declared a change on 1 of 8 data
/// seeds of a stationary stream, with squared errors on 4 of 8; with it, on
/// none. At 4 the suite's drift was found late (ratio 1.35); at 8 it is
/// found as without the clip (0.95).
pub const REFIT_CHANGE_CLIP: f64 = 8.0;

/// Memory, in samples, of the linear stack's weight
/// ([`Regressor::stack_weight`]): the output is `l + w (r − l)`, `r` the
/// rule base's prediction, `l` the online linear fit's, and `w` in [0, 1]
/// the least-squares weight of `r − l` on `y − l` over the recent
/// prequential predictions (exponential, this many samples). Chosen on the
/// tuning part among 250, 1,000, 3,000 and no forgetting (issue 26's
/// notes): the same frozen scores, and the best prequential ones.
pub const STACK_WINDOW: f64 = 250.0;

/// The linear stack: the online linear fit beside the rule base and the
/// weight between them ([`STACK_WINDOW`]).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Stack<F> {
    /// Off: the output is the rule base's (the ablation).
    off: bool,
    linear: Linear<F>,
    /// Recent means of `(r − l)²` and `(r − l)(y − l)`.
    dd: f64,
    de: f64,
    /// The rule base's and the linear fit's predictions at the last
    /// sample learned.
    last: (f64, f64),
    /// The linear fit's change detector, on its own errors, and the
    /// samples it has learned since its last change.
    detector: Detector,
    learned: f64,
    changes: u64,
}

impl<F: Real> Stack<F> {
    /// The weight of the rule base in the output.
    fn weight(&self) -> f64 {
        if self.off || !(self.dd > 0.0) {
            return 1.0;
        }
        (self.de / self.dd).clamp(0.0, 1.0)
    }

    /// The output from the rule base's prediction `r` at the scaled input
    /// `z`, both parts first held within the output bound (`bound`); with
    /// `learn`, the weight learns from the sample and the linear fit learns
    /// it. A young rule's wild extrapolation would otherwise stay in the
    /// weight's memory for hundreds of samples.
    /// `detect`: the linear fit's change detector is on (FWGRLS's
    /// `drift_ratio` is not 0).
    fn output(&mut self, r: F, z: &[F], y: F, learn: bool, detect: bool, bound: impl Fn(F) -> F) -> F {
        let l = bound(if learn { self.linear.learn_one(z, y) } else { self.linear.predict(z) });
        let r = bound(r);
        let (rf, lf) = (r.to_f64(), l.to_f64());
        let w = self.weight();
        if learn {
            self.last = (rf, lf);
            let yf = y.to_f64();
            self.learned += 1.0;
            if !self.off && detect && self.detector.observe((yf - lf).abs()) {
                self.linear.forget(self.learned, LINEAR_CHANGE_MEMORY);
                self.learned = LINEAR_CHANGE_MEMORY.min(self.learned);
                self.changes += 1;
            }
            let (d, e) = (rf - lf, yf - lf);
            if (d * d).is_finite() && (d * e).is_finite() {
                let a = 1.0 / STACK_WINDOW;
                self.dd += a * (d * d - self.dd);
                self.de += a * (d * e - self.de);
            }
        }
        if self.off || !l.is_finite() || !r.is_finite() {
            return r;
        }
        F::from_f64(lf + w * (rf - lf))
    }
}

/// The output bound: the targets learned so far span `[lo, hi]`; a
/// prediction is kept inside `[lo − (hi − lo), hi + (hi − lo)]`. A
/// rule far from its data extrapolates its linear model, and a young
/// rule's slopes can rest on a few nearly collinear samples: on a
/// smooth two-input stream, sample 11 was predicted at 37.6 for targets
/// within ±1.5. Learning still sees the unbounded prediction's error.
fn output_bound<F: Real>(y_range: Option<(F, F)>, p: F) -> F {
    match y_range {
        Some((lo, hi)) if p.is_finite() => {
            let span = hi - lo;
            p.clamp(lo - span, hi + span)
        }
        _ => p,
    }
}

/// The linear fit's change detector: a change is declared when the recent
/// mean absolute error of the linear fit (over [`REFIT_CHANGE_FAST`]
/// samples) exceeds its long-run mean (over [`REFIT_CHANGE_SLOW`]) by
/// this many standard errors of a recent mean (the long-run standard
/// deviation of the absolute errors over √`REFIT_CHANGE_FAST`). Each error
/// is clipped after the warm-up at [`REFIT_CHANGE_CLIP`] times the
/// long-run mean.
pub const LINEAR_CHANGE_Z: f64 = 3.0;

/// The samples the linear fit keeps of its past at a declared change, as
/// a prior (FWGRLS's `drift_memory` does the same for a rule).
pub const LINEAR_CHANGE_MEMORY: f64 = 2.0;

/// The running means of a change detector on a stream of absolute errors
/// (the refit's, [`REFIT_CHANGE_FAST`], and the linear fit's,
/// [`LINEAR_CHANGE_Z`]): recent and long-run means and the long-run mean
/// square, over the samples `seen` since it last started. Each caller tests
/// them its own way, and restarts it (`Default`) at a change.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Detector {
    fast: f64,
    slow: f64,
    square: f64,
    seen: f64,
}

impl Detector {
    /// Learn the absolute error `e` (finite). After the warm-up (twice the
    /// fast window), each error counts at most [`REFIT_CHANGE_CLIP`] times
    /// the long-run mean (winsorised means): a few bursts cannot carry the
    /// recent mean over a threshold; a change, whose errors stay high, does.
    fn update(&mut self, e: f64) {
        let e = if self.seen >= 2.0 * REFIT_CHANGE_FAST { e.min(REFIT_CHANGE_CLIP * self.slow) } else { e };
        self.seen += 1.0;
        self.fast += (e - self.fast) / self.seen.min(REFIT_CHANGE_FAST);
        self.slow += (e - self.slow) / self.seen.min(REFIT_CHANGE_SLOW);
        self.square += (e * e - self.square) / self.seen.min(REFIT_CHANGE_SLOW);
    }

    /// The linear fit's test ([`LINEAR_CHANGE_Z`]) after learning `e`:
    /// whether a change is declared; the detector then starts afresh.
    /// FWGRLS's `drift_ratio = 0` turns it off, with the rules' detectors
    /// and the refit's.
    fn observe(&mut self, e: f64) -> bool {
        if !e.is_finite() {
            return false;
        }
        let warm = self.seen >= 2.0 * REFIT_CHANGE_FAST;
        self.update(e);
        let sd = (self.square - self.slow * self.slow).max(0.0).sqrt();
        if warm && self.fast - self.slow > LINEAR_CHANGE_Z * sd / REFIT_CHANGE_FAST.sqrt() + 1e-300 {
            *self = Self::default();
            return true;
        }
        false
    }
}

/// Ridge of a global refit, `1e-3 ‖w‖²` (the features are firings times
/// scaled inputs, of order 1).
const REFIT_RIDGE: f64 = 1e-3;

/// Samples a fresh rule base learns after a declared change before it may
/// replace the rule base that learned the old function, and the memory of
/// the two recent errors that decide it ([`Regressor::learn_one`]).
pub const CHALLENGE_WINDOW: f64 = 250.0;

/// A fresh rule base that has not beaten the old one after this many
/// samples is dropped: the change did not need a new structure.
pub const CHALLENGE_MAX: u64 = 2_000;

/// A rule base started afresh at a declared change, learning beside the
/// one that learned the old function, with the recent mean squared
/// prequential errors of both (the old one's within the output bound, as
/// the stack reads it).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Challenger<F> {
    model: Genefis<F, Fwgrls<F>>,
    n: u64,
    err_old: f64,
    err_new: f64,
}

/// The storage of the next fresh rule base, made at construction so that
/// a change allocates nothing (it doubles the rule base's memory). Not
/// part of the regressor's state: not compared, not serialized (a restored
/// regressor makes it at its first change).
#[derive(Clone)]
struct Spare<F>(Option<alloc::boxed::Box<Challenger<F>>>);

impl<F> Default for Spare<F> {
    fn default() -> Self {
        Self(None)
    }
}

impl<F> PartialEq for Spare<F> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<F> core::fmt::Debug for Spare<F> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(if self.0.is_some() { "Spare(ready)" } else { "Spare(none)" })
    }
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
    #[cfg_attr(feature = "serde", serde(default))]
    refit: Refit<F>,
    #[cfg_attr(feature = "serde", serde(default))]
    stack: Stack<F>,
    /// Each input's relevance for the premises, from the linear fit's
    /// residuals (`relevance.rs`); `None`: off (the ablation, and a
    /// snapshot from before it).
    #[cfg_attr(feature = "serde", serde(default))]
    relevance: Option<Relevance<F>>,
    /// The fresh rule base after a declared change ([`CHALLENGE_WINDOW`]),
    /// whether they are started (off: the ablation), and how many replaced
    /// the rule base.
    #[cfg_attr(feature = "serde", serde(default))]
    challenger: Option<alloc::boxed::Box<Challenger<F>>>,
    #[cfg_attr(feature = "serde", serde(default))]
    no_challenger: bool,
    #[cfg_attr(feature = "serde", serde(default))]
    replaced: u64,
    /// A fresh rule base is due once the one learning now is done: the
    /// relevance gave its first verdict meanwhile.
    #[cfg_attr(feature = "serde", serde(default))]
    relayout_due: bool,
    /// No fresh rule base at the relevance's first verdict (the ablation).
    #[cfg_attr(feature = "serde", serde(default))]
    no_relayout: bool,
    #[cfg_attr(feature = "serde", serde(skip))]
    spare: Spare<F>,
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
        if !self.refit.fits(k) {
            return Err(GenefisError::Snapshot("the global refit's kept samples do not fit k and its window"));
        }
        if !self.stack.linear.fits(k) {
            return Err(GenefisError::Snapshot("the linear fit does not fit k"));
        }
        if self.relevance.as_ref().is_some_and(|r| !r.fits(k)) {
            return Err(GenefisError::Snapshot("the input relevance does not fit k"));
        }
        if let Some(c) = &self.challenger {
            c.model.check_shape()?;
            if c.model.params().inputs() != k {
                return Err(GenefisError::Snapshot("the fresh rule base does not fit k"));
            }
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
        let fresh = Challenger { model: Genefis::fwgrls(valid, fw), n: 0, err_old: 0.0, err_new: 0.0 };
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
            refit: Refit::default(),
            stack: Stack { linear: Linear::new(k), ..Stack::default() },
            relevance: Some(Relevance::new(k)),
            challenger: None,
            no_challenger: false,
            replaced: 0,
            relayout_due: false,
            no_relayout: false,
            spare: Spare(Some(alloc::boxed::Box::new(fresh))),
        })
    }

    /// The premise weights without the input relevance (the ablation): the
    /// slope spread's alone, as before the relevance.
    pub fn without_input_relevance(mut self) -> Self {
        self.relevance = None;
        self.model.set_input_relevance(&vec![F::ONE; self.z.len()]);
        self
    }

    /// The output is the rule base's alone, without the linear stack
    /// ([`STACK_WINDOW`]; the ablation).
    pub fn without_linear_stack(mut self) -> Self {
        self.stack.off = true;
        self
    }

    /// Start no fresh rule base at a declared change (the ablation): the
    /// rule base that learned the old function adapts alone. Nor at the
    /// relevance's first verdict ([`Regressor::without_relayout`] turns
    /// off that one alone).
    pub fn without_fresh_rule_base(mut self) -> Self {
        self.no_challenger = true;
        self.challenger = None;
        self.spare = Spare(None);
        self
    }

    /// Start no fresh rule base when the input relevance gives its first
    /// verdict (the ablation): the rules laid out with every input weighed
    /// fully adapt to the new weights alone. Fresh rule bases at a declared
    /// change are kept.
    pub fn without_relayout(mut self) -> Self {
        self.no_relayout = true;
        self.relayout_due = false;
        self
    }

    /// Fresh rule bases that replaced the old one, after a declared change
    /// or the relevance's first verdict ([`CHALLENGE_WINDOW`]), and whether
    /// one is learning now.
    pub fn replacements(&self) -> (u64, bool) {
        (self.replaced, self.challenger.is_some())
    }

    /// The rule base's weight `w` in the output `l + w (r − l)` ([`STACK_WINDOW`]):
    /// near 0 where the rule base does not beat the online linear fit.
    pub fn stack_weight(&self) -> f64 {
        self.stack.weight()
    }

    /// The rule base's own prediction and the online linear fit's at the
    /// last sample learned, both before learning it and both within the
    /// output bound.
    pub fn last_parts(&self) -> (f64, f64) {
        self.stack.last
    }

    /// Changes the linear fit's detector declared.
    pub fn linear_changes(&self) -> u64 {
        self.stack.changes
    }

    /// The online linear fit beside the rule base (in the scaled inputs).
    pub fn linear(&self) -> &Linear<F> {
        &self.stack.linear
    }

    /// Refit every consequent jointly, every `period` samples, by least
    /// squares over the last `window` samples with the current premises
    /// (ridge 1e-3). The output then uses these consequents; each rule keeps
    /// its own least squares for learning, and the structure reads those.
    /// Between refits the fitted consequents follow every structural change
    /// (a new rule starts from its own). A refit waits until the window
    /// holds [`REFIT_SAMPLES_PER_PARAMETER`] samples per parameter.
    /// Opt-in: `period`, `window` in [1, 10⁷] and `window · (k + 1) ≤ 10⁸`.
    pub fn with_global_refit(mut self, period: usize, window: usize) -> Result<Self, GenefisError> {
        let k = self.z.len();
        for (name, v) in [("refit period", period), ("refit window", window)] {
            if !(1..=10_000_000).contains(&v) {
                return Err(GenefisError::Param(ParamError::new(name, "[1, 1e7]", v as f64)));
            }
        }
        if window.saturating_mul(k + 1) > 100_000_000 {
            return Err(GenefisError::Param(ParamError::new(
                "refit window",
                format!("[1, {}] (window × (k + 1) ≤ 1e8 values kept)", 100_000_000 / (k + 1)),
                window as f64,
            )));
        }
        self.refit =
            Refit { period, window, xs: vec![F::ZERO; window * k], ys: vec![F::ZERO; window], ..Refit::default() };
        Ok(self)
    }

    /// Global refits installed so far ([`Regressor::with_global_refit`]).
    pub fn refits(&self) -> u64 {
        self.refit.done
    }

    /// Changes of the function the refit's detector declared
    /// ([`REFIT_CHANGE_FAST`]); each restarted the kept samples.
    pub fn refit_changes(&self) -> u64 {
        self.refit.changes
    }

    /// The refit's change detector, after the output `out` at target `y`:
    /// on a change the kept samples restart and the fitted consequents are
    /// dropped (the output uses the rules' own until the next refit).
    fn watch_for_change(&mut self, out: F, y: F) {
        let ratio = self.model.learner().params().drift_ratio.to_f64();
        let r = &mut self.refit;
        if r.period == 0 || ratio <= 0.0 || !(out.is_finite() && y.is_finite()) {
            return;
        }
        // Absolute errors, not squared: a mean of squares follows single
        // bursts of heavy-tailed noise (Student-t, ν = 2, has no variance)
        // and declared changes of a function that had none. The ratio on
        // squares becomes its square root on absolute values.
        let e = (y - out).to_f64().abs();
        if !e.is_finite() {
            return;
        }
        let d = &mut r.change;
        d.update(e);
        if d.seen >= 2.0 * REFIT_CHANGE_FAST && d.fast > ratio.sqrt() * d.slow + 1e-300 {
            // The detector starts afresh on the new function (its means
            // restart, and it waits its warm-up again), as the window does.
            *d = Detector::default();
            r.drop_kept();
            r.changes += 1;
            self.model.learner_mut().clear_global();
        }
    }

    /// After a declared change of the function (`restarted`), a fresh rule
    /// base learns beside the old one; it replaces the old one once its
    /// recent error is the lower, after [`CHALLENGE_WINDOW`] samples, and
    /// is dropped if it has not after [`CHALLENGE_MAX`]. The old rules were
    /// laid out for the old function: their consequents relearn (FWGRLS's
    /// change detector), but their premises, their number and their
    /// utilities stay where the old function needed them.
    fn challenge(&mut self, z: &[F], y: F, restarted: bool) {
        if restarted {
            // The relevance restarts too: its next verdict lays out again.
            self.relayout_due = false;
            self.start_fresh();
        } else if self.challenger.is_none() && core::mem::take(&mut self.relayout_due) {
            self.start_fresh();
        }
        let Some(c) = &mut self.challenger else {
            return;
        };
        let range = self.y_range;
        let Ok(p) = c.model.predict(z) else {
            self.spare.0 = self.challenger.take();
            return;
        };
        if c.model.learn(z, y, y - p).is_err() {
            self.spare.0 = self.challenger.take();
            return;
        }
        let (yf, old, new) = (y.to_f64(), self.stack.last.0, output_bound(range, p).to_f64());
        let (eo, en) = ((yf - old) * (yf - old), (yf - new) * (yf - new));
        if !(eo.is_finite() && en.is_finite()) {
            return;
        }
        c.n += 1;
        // An exponential mean, exact over the first samples.
        let a = 1.0 / (c.n as f64).min(CHALLENGE_WINDOW);
        c.err_old += a * (eo - c.err_old);
        c.err_new += a * (en - c.err_new);
        if c.n as f64 >= CHALLENGE_WINDOW && c.err_new < c.err_old {
            if let Some(mut c) = self.challenger.take() {
                core::mem::swap(&mut self.model, &mut c.model);
                self.spare.0 = Some(c);
                self.replaced += 1;
                // The refit's kept samples were fitted by the old rules.
                self.refit.drop_kept();
            }
        } else if c.n >= CHALLENGE_MAX {
            self.spare.0 = self.challenger.take();
        }
    }

    /// Start a fresh rule base beside the rule base (replacing one that is
    /// learning), with the rule base's input relevance; not with the
    /// ablation.
    fn start_fresh(&mut self) {
        if self.no_challenger {
            return;
        }
        // In the storage of the one learning now, else in the spare's;
        // only a restored regressor's first start allocates it.
        let mut c = self.challenger.take().or_else(|| self.spare.0.take()).unwrap_or_else(|| {
            let model = Genefis::fwgrls(*self.model.params(), *self.model.learner().params());
            alloc::boxed::Box::new(Challenger { model, n: 0, err_old: 0.0, err_new: 0.0 })
        });
        c.model.clear();
        (c.n, c.err_old, c.err_new) = (0, 0.0, 0.0);
        c.model.set_input_relevance(self.model.input_relevance());
        self.challenger = Some(c);
    }

    /// Keep `(x, y)` for the refit, and refit when it is due.
    fn keep_for_refit(&mut self, x: &[F], y: F) {
        let k = self.z.len();
        let r = &mut self.refit;
        if r.period == 0 || !r.fits(k) {
            return;
        }
        let h = r.head;
        r.xs[h * k..(h + 1) * k].copy_from_slice(x);
        r.ys[h] = y;
        r.head = (h + 1) % r.window;
        r.len = (r.len + 1).min(r.window);
        r.since += 1;
        let m = self.model.len() * (k + 1);
        if r.since >= r.period && m > 0 && r.len >= REFIT_SAMPLES_PER_PARAMETER * m {
            r.since = 0;
            self.refit_consequents();
        }
    }

    /// Least squares of every consequent at once over the kept samples
    /// (normal equations in f64, a Cholesky factor); installed when the
    /// factor exists and the solution is finite ([`Fwgrls::set_global`]).
    fn refit_consequents(&mut self) {
        let k = self.z.len();
        let k1 = k + 1;
        let n = self.model.len();
        let m = n * k1;
        let min_firing = self.model.learner().params().min_firing.to_f64();
        let mut a = vec![0.0f64; m * m];
        let mut rhs = vec![0.0f64; m];
        let (mut idx, mut val) = (Vec::with_capacity(m), Vec::with_capacity(m));
        let mut x = vec![F::ZERO; k];
        for s in 0..self.refit.len {
            x.copy_from_slice(&self.refit.xs[s * k..(s + 1) * k]);
            let y = self.refit.ys[s].to_f64();
            if self.scale(&x, false).is_err() {
                return;
            }
            let z = core::mem::take(&mut self.z);
            let ok = self.model.predict(&z).is_ok();
            self.z = z;
            if !ok {
                return;
            }
            idx.clear();
            val.clear();
            let (lam, xe) = (self.model.firing(), self.model.consequent_input());
            for (i, &l) in lam.iter().enumerate() {
                let l = l.to_f64();
                if !(l > min_firing) {
                    continue;
                }
                for (j, &v) in xe[..k1].iter().enumerate() {
                    idx.push(i * k1 + j);
                    val.push(l * v.to_f64());
                }
            }
            for (u, (&iu, &vu)) in idx.iter().zip(&val).enumerate() {
                rhs[iu] += vu * y;
                let row = &mut a[iu * m..(iu + 1) * m];
                for (&iv, &vv) in idx[u..].iter().zip(&val[u..]) {
                    row[iv] += vu * vv;
                }
            }
        }
        // The upper triangle was accumulated where iv ≥ iu in the sample's
        // order, which is increasing: mirror it.
        for r in 0..m {
            a[r * m + r] += REFIT_RIDGE;
            for c in r + 1..m {
                let v = a[r * m + c] + a[c * m + r];
                a[r * m + c] = v;
                a[c * m + r] = v;
            }
        }
        let mut factor = vec![0.0f64; m * m];
        if crate::linalg::cholesky_diag_product(&a, m, &mut factor).is_none() {
            return;
        }
        crate::linalg::cholesky_solve(&factor, m, &mut rhs);
        let w: Vec<F> = rhs.iter().map(|&v| F::from_f64(v)).collect();
        if self.model.learner_mut().set_global(&w) {
            self.refit.done += 1;
        }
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
                if let Some(c) = &mut self.challenger {
                    c.model.rescale(&self.a, &self.b);
                }
                self.stack.linear.rescale(&self.a, &self.b);
                if let Some(r) = &mut self.relevance {
                    r.rescale(&self.a, &self.b);
                }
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
        let pred = self.model.predict(&z).map(|p| self.choose(p, y));
        if let Ok(p) = pred {
            self.watch_for_change(p, y);
        }
        let out = pred.and_then(|p| self.model.learn(&z, y, y - p).map(|i| (p, i)));
        let out = out.map(|(p, i)| {
            let (range, detect) = (self.y_range, self.model.learner().params().drift_ratio > F::ZERO);
            let changes = self.stack.changes;
            let o = self.stack.output(p, &z, y, y.is_finite(), detect, |v| output_bound(range, v));
            if y.is_finite() {
                let restarted = self.stack.changes != changes;
                self.challenge(&z, y, restarted);
                let mut relayout = false;
                if let Some(r) = &mut self.relevance {
                    if restarted {
                        r.restart();
                    }
                    if r.learn(&z, y.to_f64() - self.stack.last.1) || restarted {
                        let uniform = |w: &[F]| w.iter().all(|&v| v == F::ONE);
                        relayout = uniform(self.model.input_relevance()) && !uniform(r.weights());
                        self.model.set_input_relevance(r.weights());
                        if let Some(c) = &mut self.challenger {
                            c.model.set_input_relevance(r.weights());
                        }
                    }
                }
                if relayout && !self.no_relayout && self.model.params().input_weighting {
                    // The rules were laid out with every input weighed
                    // fully; a fresh rule base lays them out with the
                    // weights the relevance has now found (once the one
                    // learning now, laid out the same way, has won or
                    // been dropped).
                    if self.challenger.is_some() {
                        self.relayout_due = true;
                    } else {
                        self.start_fresh();
                    }
                }
            }
            (o, i)
        });
        self.z = z;
        if out.is_ok() && y.is_finite() {
            self.y_range = Some(match self.y_range {
                Some((lo, hi)) => (lo.min(y), hi.max(y)),
                None => (y, y),
            });
            if self.refit.period > 0 && x.iter().all(|v| v.is_finite()) {
                self.keep_for_refit(x, y);
            }
        }
        out
    }

    /// The output to use at the input just evaluated, `p` being the one
    /// with the output's consequents; while the model uses jointly fitted
    /// consequents, the recent errors at target `y` (when given) are updated
    /// and the better of the two outputs is chosen.
    fn choose(&mut self, p: F, y: F) -> F {
        if !self.model.learner().global_active() {
            return p;
        }
        let local = self.model.local_output();
        let r = &mut self.refit;
        if y.is_finite() && p.is_finite() && local.is_finite() {
            let a = 1.0 / REFIT_SELECT_WINDOW;
            let (eg, el) = ((y - p).to_f64(), (y - local).to_f64());
            r.err_global += a * (eg * eg - r.err_global);
            r.err_local += a * (el * el - r.err_local);
        }
        if r.err_global <= r.err_local {
            p
        } else {
            local
        }
    }

    /// Predict at `x` with the model frozen.
    pub fn predict(&mut self, x: &[F]) -> Result<F, GenefisError> {
        self.scale(x, false)?;
        let z = core::mem::take(&mut self.z);
        let nan = F::from_f64(f64::NAN);
        let out = self.model.predict(&z).map(|p| self.choose(p, nan));
        let out = out.map(|p| {
            let range = self.y_range;
            self.stack.output(p, &z, nan, false, false, |v| output_bound(range, v))
        });
        self.z = z;
        out
    }
}
