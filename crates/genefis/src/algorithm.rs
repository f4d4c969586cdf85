//! The per-sample GENEFIS loop (`docs/learner.md`): firing, GART+ winner,
//! growth (trigger + novelty, or the paper's datum significance), room at
//! R_max, bounded premise update, pruning, consequent learning.

use crate::consequent::{Consequent, Fwgrls, FwgrlsParams, Smc, SmcParams};
use crate::error::GenefisError;
use crate::hyperparams::{GenefisValidParams, Growth, Pruning};
use crate::linalg::{
    cholesky_diag_product, invert_from_cholesky, log_sum_exp, quad_form, update_certainly_grows, LnProduct,
};
use crate::real::Real;
use crate::rules::RuleBase;
use alloc::vec;
use alloc::vec::Vec;

/// Smallest premise weight of [`crate::GenefisParams::input_weighting`]
/// before the weights are divided by their geometric mean.
const WMIN: f64 = 0.1;

/// Firing strengths below 1e-30 count as zero: they change no output, and
/// in `f32` they would be subnormal numbers, which are many times slower
/// to compute with.
#[inline]
/// `exp(−m)` flushed to zero below 1e-30; `m > 70` gives zero without
/// calling exp (exp(−70) ≈ 4e-31 would be flushed anyway).
fn firing_of<F: Real>(m: F) -> F {
    if m > F::from_f64(70.0) {
        F::ZERO
    } else {
        flush((-m).exp())
    }
}

fn flush<F: Real>(r: F) -> F {
    if r < F::from_f64(1e-30) {
        F::ZERO
    } else {
        r
    }
}

/// Exact running mean and variance of the learning-error magnitude
/// (`docs/learner.md`, "Each sample" 2: the paper's recursions with its typos fixed).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ErrorStats<F> {
    /// Samples seen n.
    pub n: u64,
    /// Running mean of |e|.
    pub m1: F,
    /// Running mean of e².
    pub m2: F,
    /// `m1 + var` after the previous sample.
    pub prev: F,
}

impl<F: Real> ErrorStats<F> {
    /// Add `|e|`; returns whether `m1 + var` increased (the growth trigger).
    /// Exact running moments while `window` is 0 or more than the samples
    /// seen; exponential with weight `1/window` after that.
    pub fn update(&mut self, e: F, window: u32) -> bool {
        self.n += 1;
        let n = if window > 0 { self.n.min(window as u64) } else { self.n };
        let inv = F::ONE / F::from_f64(n as f64);
        self.m1 += (e - self.m1) * inv;
        self.m2 += (e * e - self.m2) * inv;
        let var = (self.m2 - self.m1 * self.m1).max(F::ZERO);
        let now = self.m1 + var;
        let fired = self.n > 1 && now > self.prev;
        self.prev = now;
        fired
    }
}

/// Structural events since the rule base was created.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Counts {
    /// Rules added (including those that replaced another).
    pub additions: u64,
    /// Rules pruned.
    pub prunings: u64,
    /// Rules removed to make room for a new one at R_max.
    pub replacements: u64,
    /// Pairs of rules merged into one to make room at R_max.
    pub merges: u64,
    /// Rules whose consequent memory was shortened on a detected change.
    pub drifts: u64,
}

/// What one learning step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo<F> {
    /// Rules after the step.
    pub rules: usize,
    /// Whether a rule was added.
    pub added: bool,
    /// How many rules were pruned.
    pub pruned: usize,
    /// Whether room was made at R_max (a merge or a replacement).
    pub made_room: bool,
    /// Whether the growth trigger fired.
    pub triggered: bool,
    /// Datum significance D of the candidate (0 when not evaluated).
    pub significance: F,
    /// Winning rule before the structural change (usize::MAX when empty).
    pub winner: usize,
}

/// The evolving Takagi–Sugeno system with consequent learner `L`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Genefis<F, L> {
    params: GenefisValidParams<F>,
    rules: RuleBase<F>,
    learner: L,
    stats: ErrorStats<F>,
    samples: u64,
    peak_rules: usize,
    counts: Counts,
    /// Whether `lambda`, `maha`, `post` hold the firing at the loaded `z`.
    fresh: bool,
    /// Cached `ln Σ_l det(Σ_l)^k` and how many incremental updates it has had.
    vol_lse: Option<(F, u32)>,
    z: Vec<F>,
    x_e: Vec<F>,
    lambda: Vec<F>,
    raw: Vec<F>,
    maha: Vec<F>,
    post: Vec<F>,
    tried: Vec<bool>,
    d: Vec<F>,
    v: Vec<F>,
    mat: Vec<F>,
    work: Vec<F>,
    /// Premise weight per input (all 1 until `update_input_weights` runs):
    /// the slope-spread weight times the input's relevance.
    omega: Vec<F>,
    /// The slope-spread part of each premise weight.
    #[cfg_attr(feature = "serde", serde(default = "Vec::new"))]
    spread: Vec<F>,
    /// Each input's relevance ([`Genefis::set_input_relevance`]; all 1
    /// unless a caller sets it).
    #[cfg_attr(feature = "serde", serde(default = "Vec::new"))]
    relevance: Vec<F>,
}

impl<F: Real> Genefis<F, Fwgrls<F>> {
    /// A regression model with the FWGRLS consequent learner.
    pub fn fwgrls(params: GenefisValidParams<F>, fw: FwgrlsParams<F>) -> Self {
        let learner = Fwgrls::new(params.inputs, params.r_max, fw);
        Self::build(params, learner)
    }

    /// An empty rule base again, equal to the one [`Genefis::fwgrls`] makes
    /// with the same parameters, in the same storage (no allocation): the
    /// regressor's fresh rule base at a change is one of these.
    pub fn clear(&mut self) {
        self.rules.clear();
        self.learner.clear();
        self.stats = ErrorStats::default();
        self.samples = 0;
        self.peak_rules = 0;
        self.counts = Counts::default();
        self.fresh = false;
        self.vol_lse = None;
        for v in [
            &mut self.z,
            &mut self.x_e,
            &mut self.lambda,
            &mut self.raw,
            &mut self.maha,
            &mut self.post,
            &mut self.d,
            &mut self.v,
            &mut self.mat,
            &mut self.work,
        ] {
            v.fill(F::ZERO);
        }
        self.tried.fill(false);
        for v in [&mut self.omega, &mut self.spread, &mut self.relevance] {
            v.fill(F::ONE);
        }
    }
}

impl<F: Real> Genefis<F, Smc<F>> {
    /// A rule base with the sliding-mode consequent law (the G-controller's).
    pub fn smc(params: GenefisValidParams<F>, smc: SmcParams<F>) -> Self {
        let learner = Smc::new(params.inputs, params.r_max, smc);
        Self::build(params, learner)
    }
}

impl<F: Real, L: Consequent<F>> Genefis<F, L> {
    /// A model with an empty rule base and the given learner, which must be
    /// sized for the same k and R_max.
    pub fn new(params: GenefisValidParams<F>, learner: L) -> Result<Self, GenefisError> {
        if learner.inputs() != params.inputs || learner.capacity() != params.r_max || learner.rules() != 0 {
            return Err(GenefisError::Snapshot("learner must be empty and sized for the same k and R_max"));
        }
        Ok(Self::build(params, learner))
    }

    fn build(params: GenefisValidParams<F>, learner: L) -> Self {
        let (k, r) = (params.inputs, params.r_max);
        Self {
            rules: RuleBase::with_capacity(k, r),
            learner,
            stats: ErrorStats::default(),
            samples: 0,
            peak_rules: 0,
            counts: Counts::default(),
            fresh: false,
            vol_lse: None,
            z: vec![F::ZERO; k],
            x_e: vec![F::ZERO; k + 1],
            lambda: vec![F::ZERO; r],
            raw: vec![F::ZERO; r],
            maha: vec![F::ZERO; r],
            post: vec![F::ZERO; r],
            tried: vec![false; r],
            d: vec![F::ZERO; k],
            v: vec![F::ZERO; k],
            mat: vec![F::ZERO; k * k],
            work: vec![F::ZERO; 4 * k * k],
            omega: vec![F::ONE; k],
            spread: vec![F::ONE; k],
            relevance: vec![F::ONE; k],
            params,
        }
    }

    /// Refuse a model whose buffers do not fit its own k and R_max (a
    /// damaged or hand-made snapshot: decoding checks types, not shapes),
    /// so that no later step can index out of range.
    pub fn check_shape(&self) -> Result<(), GenefisError> {
        let (k, r) = (self.params.inputs, self.params.r_max);
        let bad = |why| Err(GenefisError::Snapshot(why));
        if k == 0 || r == 0 || self.rules.dims() != (k, r) || !self.rules.shape_ok() {
            return bad("the rule storage does not fit k and R_max");
        }
        if self.learner.inputs() != k || self.learner.capacity() != r || !self.learner.shape_ok() {
            return bad("the consequent storage does not fit k and R_max");
        }
        if self.learner.rules() != self.rules.len() {
            return bad("the rule base and the consequents hold different numbers of rules");
        }
        let kk = crate::consequent::size(k, k, 1);
        let ok = self.z.len() == k
            && self.x_e.len() == k + 1
            && [self.lambda.len(), self.raw.len(), self.maha.len(), self.post.len(), self.tried.len()]
                .iter()
                .all(|&l| l == r)
            && self.d.len() == k
            && self.v.len() == k
            && kk == Some(self.mat.len())
            && crate::consequent::size(4, k, k) == Some(self.work.len())
            && self.omega.len() == k
            && [self.spread.len(), self.relevance.len()].iter().all(|&l| l == k || l == 0);
        if !ok {
            return bad("a working buffer does not fit k and R_max");
        }
        Ok(())
    }

    /// The premise weight of each input (all 1 without
    /// [`crate::GenefisParams::input_weighting`]).
    pub fn input_weights(&self) -> &[F] {
        &self.omega
    }

    /// Set each input's relevance in `(0, 1]`, a factor of its premise
    /// weight from the next sample on (with
    /// [`crate::GenefisParams::input_weighting`]; the regressor sets it from
    /// the target's curvature, `docs/learner.md`). The weights' geometric
    /// mean is then taken over the inputs by relevance. A slice of another
    /// length, or a value outside (0, 1], is ignored.
    pub fn set_input_relevance(&mut self, relevance: &[F]) {
        let k = self.params.inputs;
        if relevance.len() != k || !relevance.iter().all(|&r| r > F::ZERO && r <= F::ONE) {
            return;
        }
        if self.relevance.len() != k {
            self.relevance = vec![F::ONE; k];
        }
        self.relevance.copy_from_slice(relevance);
    }

    /// Each input's relevance (all 1 unless set).
    pub fn input_relevance(&self) -> &[F] {
        &self.relevance
    }

    /// The hyper-parameters.
    pub fn params(&self) -> &GenefisValidParams<F> {
        &self.params
    }

    /// The premises.
    pub fn rule_base(&self) -> &RuleBase<F> {
        &self.rules
    }

    /// The consequent learner.
    pub fn learner(&self) -> &L {
        &self.learner
    }

    /// The consequent learner, mutably.
    pub fn learner_mut(&mut self) -> &mut L {
        &mut self.learner
    }

    /// Number of rules R.
    pub fn len(&self) -> usize {
        self.rules.len()
    }

    /// Whether the rule base is empty.
    pub fn is_empty(&self) -> bool {
        self.rules.is_empty()
    }

    /// Bytes of heap storage held, rule base and learner (fixed at
    /// construction; nothing grows while learning).
    pub fn heap_bytes(&self) -> usize {
        let f = core::mem::size_of::<F>();
        let scratch = self.z.capacity()
            + self.x_e.capacity()
            + self.lambda.capacity()
            + self.raw.capacity()
            + self.maha.capacity()
            + self.post.capacity()
            + self.d.capacity()
            + self.v.capacity()
            + self.mat.capacity()
            + self.work.capacity();
        self.rules.heap_bytes() + self.learner.heap_bytes() + f * scratch + self.tried.capacity()
    }

    /// Largest R seen.
    pub fn peak_rules(&self) -> usize {
        self.peak_rules
    }

    /// Samples learned.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Structural events so far (the learner's change resets included).
    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    /// Re-express the whole model for inputs mapped as `z' = a∘z + b`
    /// (every `a_j > 0`): centres, covariances, consequents and the
    /// learner's matrices move with the coordinates, so the model predicts
    /// exactly what it did at the same raw input. Used when an online input
    /// range grows.
    pub fn rescale(&mut self, a: &[F], b: &[F]) {
        let k = self.params.inputs;
        if a.len() != k || b.len() != k || !a.iter().all(|&x| x > F::ZERO && x.is_finite()) {
            return;
        }
        self.rules.rescale(a, b);
        self.learner.rescale(a, b);
        self.vol_lse = None;
        self.fresh = false;
    }

    /// The consequent input `x_e = [1, Z]` (clipped to [−L, L]) of the last
    /// evaluated input.
    pub fn consequent_input(&self) -> &[F] {
        &self.x_e
    }

    /// Normalised firing strengths λ of the last evaluated input (length R).
    pub fn firing(&self) -> &[F] {
        &self.lambda[..self.rules.len()]
    }

    /// Copy `z` into the rule base's coordinates: the premise input clipped
    /// to [−1, 1], the consequent input `x_e = [1, Z]` to [−L, L]
    /// (`extrapolation`), a non-finite entry read as 0.
    fn load(&mut self, z: &[F]) -> Result<(), GenefisError> {
        let k = self.params.inputs;
        if z.len() != k {
            return Err(GenefisError::Dimension { expected: k, got: z.len() });
        }
        self.x_e[0] = F::ONE;
        let l = self.params.extrapolation;
        for j in 0..k {
            let v = if z[j].is_finite() { z[j] } else { F::ZERO };
            let x = v.clamp(-F::ONE, F::ONE);
            if self.z[j] != x {
                self.fresh = false;
            }
            self.z[j] = x;
            self.x_e[j + 1] = v.clamp(-l, l);
        }
        Ok(())
    }

    /// Firing of every rule at the loaded input: Mahalanobis distances,
    /// `R_i = exp(−d Σ⁻¹ dᵀ)`, normalised λ (nearest rule when the sum
    /// underflows), and log posteriors `ln p(Z|i) + ln P(i)`.
    fn fire(&mut self) {
        // The per-rule loops compiled for a fixed k (`fixed_k`).
        crate::linalg::fixed_k!(self.params.inputs, k => self.fire_with(k))
    }

    #[inline(always)]
    fn fire_with(&mut self, k: usize) {
        let n = self.rules.len();
        let mut sum = F::ZERO;
        let mut total_support = F::ZERO;
        for i in 0..n {
            total_support += self.rules.support(i);
        }
        let ln_total = total_support.ln();
        let (mut nearest, mut best) = (0, F::MAX);
        // Every slice cut to its length first, so that the indexing below
        // needs no bounds checks.
        let (z, omega, d) = (&self.z[..k], &self.omega[..k], &mut self.d[..k]);
        let (maha, raw) = (&mut self.maha[..n], &mut self.raw[..n]);
        let (lambda, post) = (&mut self.lambda[..n], &mut self.post[..n]);
        let rules = &self.rules;
        for i in 0..n {
            let c = &rules.center(i)[..k];
            for j in 0..k {
                d[j] = (z[j] - c[j]) * omega[j];
            }
            let m = quad_form(rules.inv_cov(i), d, k).max(F::ZERO);
            maha[i] = m;
            if m < best {
                nearest = i;
                best = m;
            }
            let r = firing_of(m);
            raw[i] = r;
            lambda[i] = r;
            sum += r;
            // ln p(Z|i) + ln P(i), dropping the constant −k/2 ln 2π.
            post[i] = F::from_f64(-0.5) * rules.ln_det(i) - m + rules.ln_support(i) - ln_total;
        }
        self.normalise(sum, nearest);
        self.fresh = true;
    }

    fn weighted_output(&self) -> F {
        self.output_with(|l, i| l.weights(i))
    }

    /// `Σ λ_i x_e w_i` at the last evaluated input, `w_i` from `weights`.
    #[inline(always)]
    fn output_with(&self, weights: impl Fn(&L, usize) -> &[F]) -> F {
        let k1 = self.params.inputs + 1;
        let x = &self.x_e[..k1];
        let mut y = F::ZERO;
        for (i, &l) in self.lambda[..self.rules.len()].iter().enumerate() {
            let mut yi = F::ZERO;
            for (&xj, &wj) in x.iter().zip(weights(&self.learner, i)) {
                yi += xj * wj;
            }
            y += l * yi;
        }
        y
    }

    /// The output with every rule's own consequent
    /// ([`Consequent::local_weights`]) at the last evaluated input: the same
    /// as [`Genefis::predict`]'s unless the output uses jointly fitted
    /// consequents.
    pub fn local_output(&self) -> F {
        self.output_with(|l, i| l.local_weights(i))
    }

    /// The model output `ŷ = Σ λ_i x_e w_i` at `z` (0 while the base is empty).
    pub fn predict(&mut self, z: &[F]) -> Result<F, GenefisError> {
        self.load(z)?;
        if !self.fresh {
            self.fire();
        }
        Ok(self.weighted_output())
    }

    /// One learning step at `z`: structure learning driven by the learning
    /// error `err`, then the consequent update with `signal` (the target
    /// for FWGRLS, the sliding variable σ for SMC).
    pub fn learn(&mut self, z: &[F], signal: F, err: F) -> Result<StepInfo<F>, GenefisError> {
        self.load(z)?;
        let p = self.params;
        let k = p.inputs;
        self.samples += 1;
        let e = if err.is_finite() { err.abs() } else { F::ZERO };
        let triggered = self.stats.update(e, p.error_window);
        let mut updated = None;
        let mut info = StepInfo {
            rules: 0,
            added: false,
            pruned: 0,
            made_room: false,
            triggered,
            significance: F::ZERO,
            winner: usize::MAX,
        };
        if self.rules.is_empty() {
            // The first rule: σ0² I (paper) on top of the floor; with
            // novelty growth it starts at the resolution like every other.
            let s0 = if p.growth == Growth::PaperLiteral { p.sigma0 * p.sigma0 } else { F::ZERO };
            let var = [s0; 64];
            let floor = [p.resolution2; 64];
            self.rules.push_diag(&self.z, &var[..k], &floor[..k], &mut self.work);
            self.vol_lse = None;
            self.learner.add_rule(None);
            info.added = true;
        } else {
            if !self.fresh {
                self.fire();
            }
            let n = self.rules.len();
            let mut win = 0;
            for i in 1..n {
                if self.post[i] > self.post[win] {
                    win = i;
                }
            }
            info.winner = win;
            match p.growth {
                Growth::Novelty => {
                    let nearest = (0..n).fold(F::MAX, |m, i| m.min(self.maha[i]));
                    if triggered && nearest > p.coverage2 {
                        info.added = self.grow_novel(win, &mut info.made_room);
                    }
                }
                Growth::PaperLiteral => {
                    if triggered && n < p.r_max {
                        info.added = self.grow_paper(win, &mut info.significance);
                    }
                }
            }
            if !info.added {
                updated = self.adapt_premise(win);
            }
        }
        self.rules.tick();
        info.pruned = self.prune();
        match updated {
            // Only one premise moved: refresh that rule's firing alone.
            Some(i) if info.pruned == 0 && !info.added => self.refire_one(i),
            _ => self.fire(),
        }
        let n = self.rules.len();
        self.rules.accumulate(&self.lambda[..n], self.params.utility_window);
        self.learner.update(&self.lambda[..n], &self.x_e, signal);
        self.update_input_weights();
        self.counts.additions += info.added as u64;
        self.counts.prunings += info.pruned as u64;
        self.counts.drifts = self.learner.drift_resets();
        self.peak_rules = self.peak_rules.max(n);
        info.rules = n;
        Ok(info)
    }

    /// [`Growth::PaperLiteral`]: the ε-completeness diagonal candidate and
    /// its datum significance; adds the rule when `D ≥ g`.
    fn grow_paper(&mut self, win: usize, significance: &mut F) -> bool {
        let (k, p) = (self.params.inputs, self.params);
        let c = self.rules.center(win);
        for j in 0..k {
            let s = ((self.z[j] - c[j]).abs() / p.width_divisor).max(p.sigma_min);
            self.v[j] = s * s;
        }
        let v = core::mem::take(&mut self.v);
        let d = self.datum_significance(&v);
        self.v = v;
        *significance = d;
        if d < p.g {
            return false;
        }
        let floor = [p.resolution2; 64];
        if !self.rules.push_diag(&self.z, &self.v, &floor[..k], &mut self.work) {
            return false;
        }
        self.vol_lse = None;
        self.learner.add_rule(Some(win));
        true
    }

    /// [`Growth::Novelty`]: a rule at `z` with the winner's covariance shape
    /// (volume kept inside [V_min, V_max]) and the winner's consequent. At
    /// R_max, room is made first; without room nothing is added.
    fn grow_novel(&mut self, mut win: usize, made_room: &mut bool) -> bool {
        let k = self.params.inputs;
        if self.rules.len() >= self.params.r_max {
            if self.make_room().is_none() {
                return false;
            }
            *made_room = true;
            // The winner may have left or moved: choose it again.
            self.fire();
            win = (0..self.rules.len()).fold(0, |w, i| if self.post[i] > self.post[w] { i } else { w });
        }
        // A new rule starts at the resolution (no data covariance yet).
        self.mat.iter_mut().for_each(|x| *x = F::ZERO);
        let floor = [self.params.resolution2; 64];
        if !self.rules.push(&self.z, &self.mat, &floor[..k], &mut self.work[..3 * k * k]) {
            return false;
        }
        self.vol_lse = None;
        self.fresh = false;
        self.learner.add_rule(Some(win));
        true
    }

    /// Free one place at R_max. A mature rule used less than half the
    /// average share (`utility · R < ½`) is replaced; otherwise the closest
    /// pair of mature rules (symmetric Mahalanobis form
    /// `δ (Σ_a⁻¹ + Σ_b⁻¹)/2 δᵀ`) is merged, which keeps what both learned.
    /// Returns the index that left the base (later rules moved down one),
    /// or `None` when fewer than two rules are mature.
    fn make_room(&mut self) -> Option<usize> {
        let (k, n) = (self.params.inputs, self.rules.len());
        let n_min = self.params.n_min;
        let mature = |rb: &RuleBase<F>, i: usize| rb.age(i) > n_min;
        let mut worst: Option<usize> = None;
        for i in 0..n {
            if mature(&self.rules, i) && worst.is_none_or(|w| self.rules.utility(i) < self.rules.utility(w)) {
                worst = Some(i);
            }
        }
        if let Some(w) = worst {
            if self.rules.utility(w) * F::from_f64(n as f64) < F::from_f64(0.5) {
                self.rules.remove(w);
                self.learner.remove_rule(w);
                self.vol_lse = None;
                self.fresh = false;
                self.counts.replacements += 1;
                return Some(w);
            }
        }
        let mut best: Option<(F, usize, usize)> = None;
        for a in 0..n {
            if !mature(&self.rules, a) {
                continue;
            }
            for b in a + 1..n {
                if !mature(&self.rules, b) {
                    continue;
                }
                let (ca, cb) = (self.rules.center(a), self.rules.center(b));
                for j in 0..k {
                    self.d[j] = (cb[j] - ca[j]) * self.omega[j];
                }
                let m = F::from_f64(0.5)
                    * (quad_form(self.rules.inv_cov(a), &self.d, k) + quad_form(self.rules.inv_cov(b), &self.d, k));
                if best.is_none_or(|(bm, _, _)| m < bm) {
                    best = Some((m, a, b));
                }
            }
        }
        let (_, a, b) = best?;
        if !self.merge(a, b) {
            return None;
        }
        self.counts.merges += 1;
        Some(b)
    }

    /// Merge rule `b` into rule `a` (`a < b`): premises by moment matching,
    /// consequents by the learner's own rule. `false` when the merged
    /// covariance is unusable (nothing changed).
    fn merge(&mut self, a: usize, b: usize) -> bool {
        let (sa, sb) = (self.rules.support(a), self.rules.support(b));
        let kk = self.params.inputs * self.params.inputs;
        if !self.rules.merge(a, b, &mut self.work[..4 * kk]) {
            return false;
        }
        self.learner.merge_rules(a, b, sa, sb);
        self.vol_lse = None;
        self.fresh = false;
        true
    }

    /// Recompute rule `i`'s firing after its premise changed and
    /// renormalise λ (the raw firings of the others are unchanged). Leaves
    /// the posteriors stale.
    fn refire_one(&mut self, i: usize) {
        let (k, n) = (self.params.inputs, self.rules.len());
        let c = self.rules.center(i);
        for j in 0..k {
            self.d[j] = (self.z[j] - c[j]) * self.omega[j];
        }
        self.maha[i] = quad_form(self.rules.inv_cov(i), &self.d, k).max(F::ZERO);
        self.raw[i] = firing_of(self.maha[i]);
        let mut sum = F::ZERO;
        let mut nearest = 0;
        for l in 0..n {
            if self.maha[l] < self.maha[nearest] {
                nearest = l;
            }
            self.lambda[l] = self.raw[l];
            sum += self.raw[l];
        }
        self.normalise(sum, nearest);
        self.fresh = false;
    }

    /// Premise weights ([`crate::GenefisParams::input_weighting`]): each
    /// input's slope-spread weight times its relevance.
    fn update_input_weights(&mut self) {
        if !self.params.input_weighting {
            return;
        }
        let k = self.params.inputs;
        if self.spread.len() != k {
            // A snapshot from before the relevance: its weights were the
            // spread's alone.
            self.spread = self.omega.clone();
        }
        self.update_spread_weights();
        for j in 0..k {
            let r = self.relevance.get(j).copied().unwrap_or(F::ONE);
            let w = self.spread[j] * r;
            if w != self.omega[j] {
                self.omega[j] = w;
                self.fresh = false;
            }
        }
    }

    /// The slope-spread weights, from how much each input's consequent
    /// slope differs between rules: an input whose slope is the same in
    /// every rule acts linearly and needs no partition. Slopes are in the
    /// scaled coordinates, so the spread is per box width of each input.
    fn update_spread_weights(&mut self) {
        let (k, n) = (self.params.inputs, self.rules.len());
        if n < 2 {
            return;
        }
        let mut tot = F::ZERO;
        for i in 0..n {
            tot += self.rules.support(i);
        }
        if !(tot > F::ZERO) {
            return;
        }
        // Support-weighted mean and second moment of each slope, one pass.
        let inv = F::ONE / tot;
        self.v[..k].iter_mut().for_each(|x| *x = F::ZERO);
        self.d[..k].iter_mut().for_each(|x| *x = F::ZERO);
        for i in 0..n {
            let (pi, w) = (self.rules.support(i) * inv, self.learner.local_weights(i));
            for j in 0..k {
                self.d[j] += pi * w[j + 1];
                self.v[j] += pi * w[j + 1] * w[j + 1];
            }
        }
        let mut best = F::ZERO;
        for j in 0..k {
            self.v[j] = (self.v[j] - self.d[j] * self.d[j]).max(F::ZERO).sqrt();
            best = best.max(self.v[j]);
        }
        if !(best > F::ZERO && best.is_finite()) {
            return;
        }
        let lo = F::from_f64(WMIN);
        let mut ln_prod = LnProduct::new();
        for j in 0..k {
            self.v[j] = (self.v[j] / best).sqrt().max(lo);
            ln_prod.push(self.v[j]);
        }
        // Divided by their geometric mean: the weights move resolution
        // between inputs, they do not change the overall scale of the
        // distances (so the coverage test keeps its meaning). The mean is
        // over the inputs weighted by relevance: an input the target
        // ignores has no slope spread, and counted fully it raised
        // the other weights (to 3.6 on a ten-input stream with two relevant
        // inputs), the rules shrank to specks, and one that had learned
        // from two samples decided the prediction over a whole region.
        let mut g = (ln_prod.ln() / F::from_f64(k as f64)).exp();
        if self.relevance.len() == k && self.relevance.iter().any(|&r| r != F::ONE) {
            // Σ r_j ln v_j / Σ r_j, with one logarithm for the fully
            // relevant inputs together.
            let (mut full, mut num, mut den) = (LnProduct::new(), F::ZERO, F::ZERO);
            for j in 0..k {
                let r = self.relevance[j];
                if r == F::ONE {
                    full.push(self.v[j]);
                } else {
                    num += r * self.v[j].ln();
                }
                den += r;
            }
            if den > F::ZERO {
                g = ((num + full.ln()) / den).exp();
            }
        }
        for j in 0..k {
            self.spread[j] = self.v[j] / g;
        }
    }

    fn normalise(&mut self, sum: F, nearest: usize) {
        let n = self.rules.len();
        if sum > F::from_f64(1e-300) && sum.is_finite() {
            let inv = F::ONE / sum;
            for l in &mut self.lambda[..n] {
                *l *= inv;
            }
        } else {
            for (i, l) in self.lambda[..n].iter_mut().enumerate() {
                *l = if i == nearest { F::ONE } else { F::ZERO };
            }
        }
    }

    /// GART+ premise update of the winner (or the next rule by posterior
    /// when the winner's new volume leaves [V_min, V_max]). Returns the rule
    /// that was updated.
    fn adapt_premise(&mut self, winner: usize) -> Option<usize> {
        let k = self.params.inputs;
        let n = self.rules.len();
        self.tried[..n].iter_mut().for_each(|t| *t = false);
        let mut cand = winner;
        for _ in 0..n {
            self.tried[cand] = true;
            let alpha = F::ONE / (self.rules.support(cand) + F::ONE);
            let c = self.rules.center(cand);
            for j in 0..k {
                self.d[j] = self.z[j] - c[j];
            }
            let one_m = F::ONE - alpha;
            let aa = alpha * one_m;
            let old = self.rules.ln_det(cand);
            let (lo, hi) = (self.params.ln_v_min, self.params.ln_v_max);
            // A rule inside the range must stay below V_max; one above it
            // may only shrink.
            let excess = if old <= hi && old >= lo {
                Some(old - hi)
            } else if old > hi {
                Some(F::ZERO)
            } else {
                None
            };
            if excess.is_some_and(|x| self.certainly_grows_past(cand, one_m, aa, x)) {
                // Refused without the factorisation (the same decision).
            } else if let Some(i) = self.try_premise(cand, alpha, one_m, aa, old) {
                return Some(i);
            }
            // Next rule by posterior.
            let mut next = None;
            for i in 0..n {
                if !self.tried[i] && next.is_none_or(|b: usize| self.post[i] > self.post[b]) {
                    next = Some(i);
                }
            }
            match next {
                Some(i) => cand = i,
                None => return None,
            }
        }
        None
    }

    /// [`update_certainly_grows`] for rule `i` at `d = z − c` (in `self.d`).
    fn certainly_grows_past(&self, i: usize, one_m: F, aa: F, x: F) -> bool {
        update_certainly_grows(self.rules.inv_cov(i), self.rules.floor(i), &self.d, self.params.inputs, one_m, aa, x)
    }

    /// The GART+ update of rule `cand` at the loaded input if its new
    /// volume is acceptable (`self.d` holds `z − c`).
    fn try_premise(&mut self, cand: usize, alpha: F, one_m: F, aa: F, old: F) -> Option<usize> {
        let k = self.params.inputs;
        // Recursive covariance (GART+): S ← (1−α) S + α(1−α) d dᵀ, then
        // the firing's inverse covariance of S + diag(floor) by Cholesky.
        let sd = self.rules.cov(cand);
        for r in 0..k {
            for cc in 0..k {
                self.mat[r * k + cc] = one_m * sd[r * k + cc] + aa * self.d[r] * self.d[cc];
            }
        }
        let kk = k * k;
        let (full, rest) = self.work.split_at_mut(kk);
        RuleBase::with_floor(&self.mat, self.rules.floor(cand), full);
        let (inv, rest) = rest.split_at_mut(kk);
        // The volume decides first; the inverse is computed only for an
        // update that is accepted (the same numbers as inverting first).
        if let Some(root) = cholesky_diag_product(full, k, &mut rest[..kk]) {
            // Within [V_min, V_max], or moving towards it (a rule born
            // larger than V_max may still shrink).
            let (lo, hi) = (self.params.ln_v_min, self.params.ln_v_max);
            // A rule inside the range whose update is certainly outside
            // it: refused without the logarithm (the same decision).
            let (rlo, rhi) = (self.params.root_v_min_lo, self.params.root_v_max_hi);
            let certainly_out = old <= hi
                && old >= lo
                && root.product().map(F::to_f64).is_some_and(|p| p < rlo || (rhi > 0.0 && p > rhi));
            if certainly_out {
                return None;
            }
            let half = root.ln();
            let ln_det = half + half;
            let inside = ln_det <= hi && ln_det >= lo;
            let towards = (old > hi && ln_det < old && ln_det >= lo) || (old < lo && ln_det > old && ln_det <= hi);
            if (inside || towards) && ln_det.is_finite() {
                invert_from_cholesky(&rest[..kk], k, inv);
                self.rules.set_premise(cand, &self.d, alpha, &self.mat, inv, ln_det);
                self.volume_changed(old, ln_det);
                self.fresh = false;
                return Some(cand);
            }
        }
        None
    }

    /// `ln Σ_l det(Σ_l)^k` over the rules, cached.
    fn volume_lse(&mut self) -> F {
        if let Some((v, _)) = self.vol_lse {
            return v;
        }
        let kf = F::from_f64(self.params.inputs as f64);
        let rules = &self.rules;
        let v = log_sum_exp((0..rules.len()).map(|l| kf * rules.ln_det(l)));
        self.vol_lse = Some((v, 0));
        v
    }

    /// Update the cached normaliser after one rule's `ln det` went from
    /// `old` to `new`: two exponentials instead of R. Recomputed in full when
    /// that rule dominated the sum (cancellation) and every 64 updates.
    fn volume_changed(&mut self, old: F, new: F) {
        // Only the paper's growth and ERS pruning read the normaliser;
        // otherwise it is recomputed if ever asked for.
        if self.params.growth != Growth::PaperLiteral && self.params.pruning != Pruning::PaperErs {
            self.vol_lse = None;
            return;
        }
        let kf = F::from_f64(self.params.inputs as f64);
        self.vol_lse = match self.vol_lse {
            Some((l, n)) if n < 64 => {
                let x = (kf * old - l).exp();
                let y = (kf * new - l).exp();
                let s = F::ONE - x + y;
                if x < F::from_f64(0.5) && s > F::ZERO && s.is_finite() {
                    Some((l + s.ln(), n + 1))
                } else {
                    None
                }
            }
            _ => None,
        };
    }

    /// Datum significance (volume-only form) of a candidate with diagonal
    /// covariance `diag(var)`: `D = det(Σ*)^k / (Σ_i det(Σ_i)^k + det(Σ*)^k)`,
    /// computed in log space.
    pub fn datum_significance(&mut self, var: &[F]) -> F {
        let k = self.params.inputs;
        let kf = F::from_f64(k as f64);
        let a_star = kf * var[..k].iter().fold(F::ZERO, |s, &v| s + v.ln());
        if self.rules.is_empty() {
            return F::ONE;
        }
        let l = self.volume_lse();
        // ln(e^l + e^a*) − a*, stably.
        let (hi, lo) = if l > a_star { (l, a_star) } else { (a_star, l) };
        let lse = hi + (F::ONE + (lo - hi).exp()).ln();
        (a_star - lse).exp()
    }

    /// Add a rule by hand (expert knowledge, or a test): centre `center`,
    /// covariance `diag(var)`, consequent copied from rule `like` or zero.
    /// Returns `false` when the base is full or the values are not usable.
    pub fn insert_rule(&mut self, center: &[F], var: &[F], like: Option<usize>) -> bool {
        let k = self.params.inputs;
        let ok = center.len() == k
            && var.len() == k
            && center.iter().all(|c| c.is_finite())
            && var.iter().all(|&v| v > F::ZERO && v.is_finite());
        let floor = [F::ZERO; 64];
        if !ok || !self.rules.push_diag(center, var, &floor[..k], &mut self.work) {
            return false;
        }
        self.fresh = false;
        self.vol_lse = None;
        self.learner.add_rule(like);
        self.peak_rules = self.peak_rules.max(self.rules.len());
        true
    }

    /// Extended rule significance `E_i = |η_i| det(Σ_i)^k / Σ_l det(Σ_l)^k`
    /// of rule `i`, with `η_i` the sum of its consequent coefficients.
    pub fn ers(&self, i: usize) -> F {
        let n = self.rules.len();
        let kf = F::from_f64(self.params.inputs as f64);
        let rules = &self.rules;
        let lse = log_sum_exp((0..n).map(|l| kf * rules.ln_det(l)));
        let eta = self.learner.local_weights(i).iter().fold(F::ZERO, |s, &w| s + w);
        eta.abs() * (kf * rules.ln_det(i) - lse).exp()
    }

    /// Prune every rule older than N_min that fails the pruning test
    /// ([`Pruning`]), keeping at least one rule. Returns how many were removed.
    fn prune(&mut self) -> usize {
        if self.params.pruning == Pruning::Off {
            return 0;
        }
        let mut removed = 0;
        let kf = F::from_f64(self.params.inputs as f64);
        let mut i = self.rules.len();
        while i > 0 {
            i -= 1;
            if self.rules.len() <= 1 {
                break;
            }
            if self.rules.age(i) <= self.params.n_min {
                continue;
            }
            let prune = match self.params.pruning {
                Pruning::Utility => {
                    let r = F::from_f64(self.rules.len() as f64);
                    self.rules.utility(i) * r < self.params.k_e
                }
                _ => {
                    let total = self.volume_lse();
                    let eta = self.learner.local_weights(i).iter().fold(F::ZERO, |s, &w| s + w);
                    eta.abs() * (kf * self.rules.ln_det(i) - total).exp() <= self.params.k_e
                }
            };
            if prune {
                self.rules.remove(i);
                self.learner.remove_rule(i);
                self.fresh = false;
                self.vol_lse = None;
                removed += 1;
            }
        }
        removed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hyperparams::GenefisParams;
    use alloc::vec::Vec;

    fn model(k: usize) -> Genefis<f64, Fwgrls<f64>> {
        Genefis::fwgrls(GenefisParams::new(k).check().unwrap(), FwgrlsParams::default())
    }

    fn paper_model(k: usize) -> Genefis<f64, Fwgrls<f64>> {
        Genefis::fwgrls(GenefisParams::paper_literal(k).check().unwrap(), FwgrlsParams::paper_literal())
    }

    #[test]
    fn sherman_morrison_update_equals_direct_recursive_covariance() {
        let mut m = paper_model(2);
        m.learn(&[0.1, -0.2], 0.0, 0.0).unwrap();
        m.learn(&[0.3, 0.1], 0.0, 0.0).unwrap(); // no trigger (error 0): premise update
        m.learn(&[0.2, 0.4], 0.0, 0.0).unwrap();
        assert_eq!(m.len(), 1);
        // Direct: Σ_{n+1} = (1−α)Σ_n + α(1−α) d dᵀ, C += α d, α = 1/(N+1).
        let mut sigma = [0.25, 0.0, 0.0, 0.25];
        let mut c = [0.1, -0.2];
        for (nn, z) in [(1.0, [0.3, 0.1]), (2.0, [0.2, 0.4])] {
            let a = 1.0 / (nn + 1.0);
            let d = [z[0] - c[0], z[1] - c[1]];
            for r in 0..2 {
                for cc in 0..2 {
                    sigma[r * 2 + cc] = (1.0 - a) * sigma[r * 2 + cc] + a * (1.0 - a) * d[r] * d[cc];
                }
                c[r] += a * d[r];
            }
        }
        let det = sigma[0] * sigma[3] - sigma[1] * sigma[2];
        let inv = [sigma[3] / det, -sigma[1] / det, -sigma[2] / det, sigma[0] / det];
        let got = m.rule_base().inv_cov(0);
        for j in 0..4 {
            assert!((got[j] - inv[j]).abs() < 1e-10 * inv[j].abs().max(1.0), "entry {j}: {} vs {}", got[j], inv[j]);
        }
        assert!((m.rule_base().center(0)[0] - c[0]).abs() < 1e-15);
        assert!((m.rule_base().center(0)[1] - c[1]).abs() < 1e-15);
        assert!((m.rule_base().ln_det(0) - det.ln()).abs() < 1e-12);
        assert_eq!(m.rule_base().support(0), 3.0);
    }

    #[test]
    fn datum_significance_and_ers_on_three_rules() {
        let mut m = paper_model(2);
        // Volumes det Σ: 0.01, 0.04, 0.0001 → det^k (k = 2): 1e-4, 1.6e-3, 1e-8.
        assert!(m.insert_rule(&[0.0, 0.0], &[0.1, 0.1], None));
        assert!(m.insert_rule(&[0.5, 0.5], &[0.2, 0.2], None));
        assert!(m.insert_rule(&[-0.5, 0.5], &[0.01, 0.01], None));
        let learner = m.learner_mut();
        learner.set_weights(0, &[1.0, 0.5, -0.5]); // η = 1
        learner.set_weights(1, &[-2.0, 0.0, 0.0]); // η = −2
        learner.set_weights(2, &[3.0, 0.0, 0.0]); // η = 3
        let s = [1e-4, 1.6e-3, 1e-8];
        let total: f64 = s.iter().sum();
        // A candidate with det Σ* = 0.0225 (var 0.15 each): det^k = 5.0625e-4.
        let cand: f64 = 0.0225f64 * 0.0225;
        let d = m.datum_significance(&[0.15, 0.15]);
        assert!((d - cand / (total + cand)).abs() < 1e-12, "D = {d}");
        for (i, eta) in [1.0, 2.0, 3.0].iter().enumerate() {
            let want = eta * s[i] / total;
            assert!((m.ers(i) - want).abs() < 1e-12, "E_{i} = {} vs {want}", m.ers(i));
        }
    }

    #[test]
    fn pruning_removes_the_insignificant_rule_after_n_min() {
        let p = GenefisParams { n_min: 5, ..GenefisParams::paper_literal(1) }.check().unwrap();
        let mut m = Genefis::fwgrls(p, FwgrlsParams { decay: 0.0, ..Default::default() });
        m.insert_rule(&[0.0], &[0.25], None);
        m.insert_rule(&[0.9], &[1e-4], None); // tiny volume: E ≈ 0
        m.learner_mut().set_weights(0, &[1.0, 0.0]);
        m.learner_mut().set_weights(1, &[1.0, 0.0]);
        let mut pruned_at = None;
        for t in 0..10 {
            let info = m.learn(&[0.0], 1.0, 0.0).unwrap();
            if info.pruned > 0 {
                pruned_at = Some(t);
                break;
            }
        }
        assert_eq!(pruned_at, Some(5), "pruned once older than N_min = 5");
        assert_eq!(m.len(), 1);
        assert_eq!(m.rule_base().center(0), &[0.0]);
    }

    #[test]
    fn growth_trigger_follows_running_mean_and_variance() {
        let mut s = ErrorStats::<f64>::default();
        assert!(!s.update(1.0, 0)); // first sample: nothing to compare with
        assert!(!s.update(1.0, 0)); // m1 = 1, var = 0: unchanged
        assert!(s.update(3.0, 0)); // m1 = 5/3, var = 11/3 − 25/9 > 0: increased
        assert!(!s.update(0.0, 0));
        assert!((s.m1 - 1.25).abs() < 1e-15);
        assert!((s.m2 - 11.0 / 4.0).abs() < 1e-15);
    }

    #[test]
    fn empty_base_predicts_zero_and_first_sample_creates_a_rule() {
        let mut m = model(2);
        assert_eq!(m.predict(&[0.3, 0.3]).unwrap(), 0.0);
        let info = m.learn(&[0.3, -0.1], 1.0, 1.0).unwrap();
        assert!(info.added);
        assert_eq!(m.len(), 1);
        assert_eq!(m.rule_base().center(0), &[0.3, -0.1]);
        // With novelty growth the first rule starts at the resolution 0.15.
        assert!((m.rule_base().ln_det(0) - 2.0 * 0.0225f64.ln()).abs() < 1e-12);
        assert!(m.predict(&[0.3]).is_err());
        let mut p = paper_model(2);
        p.learn(&[0.3, -0.1], 1.0, 1.0).unwrap();
        assert!((p.rule_base().ln_det(0) - 2.0 * 0.25f64.ln()).abs() < 1e-15, "paper: σ0² I");
    }

    /// A rule that has covered the data for 300 samples, then a rule born
    /// wide elsewhere: the default (utility) pruning keeps the mature rule;
    /// the paper's ERS, which compares volumes with the newborn's, prunes it.
    #[test]
    fn a_mature_useful_rule_survives_a_wide_newborn() {
        let run = |p: GenefisParams<f64>| {
            let mut m = Genefis::fwgrls(p.check().unwrap(), FwgrlsParams::default());
            let mut x = 0.37f64;
            for _ in 0..300 {
                x = (x * 7.31).fract();
                let z = [0.1 * (x - 0.5), 0.1 * (0.5 - x)];
                m.learn(&z, 1.0, 0.0).unwrap(); // error 0: no trigger, premise updates only
            }
            assert_eq!(m.len(), 1);
            assert!(m.insert_rule(&[0.8, 0.8], &[1.0, 1.0], Some(0)));
            let mut pruned_first = false;
            for t in 0..40 {
                x = (x * 7.31).fract();
                let info = m.learn(&[0.1 * (x - 0.5), 0.1 * (0.5 - x)], 1.0, 0.0).unwrap();
                if info.pruned > 0 && t < 30 && m.rule_base().center(0)[0] > 0.5 {
                    pruned_first = true;
                }
            }
            (m.len(), pruned_first)
        };
        let (n, _) = run(GenefisParams::new(2));
        assert!(n >= 1);
        let (_, pruned) = run(GenefisParams::new(2));
        assert!(!pruned, "utility pruning removed the mature rule");
        let (_, pruned) = run(GenefisParams { n_min: 5, ..GenefisParams::paper_literal(2) });
        assert!(pruned, "ERS prunes the mature rule once the wide rule is older than N_min");
    }

    #[test]
    fn rescaling_leaves_every_prediction_unchanged() {
        let mut m = model(2);
        let mut x = 0.123f64;
        for _ in 0..400 {
            x = (x * 9.17).fract();
            let y = (x * 13.3).fract();
            let z = [2.0 * x - 1.0, 2.0 * y - 1.0];
            let p = m.predict(&z).unwrap();
            let t = (3.0 * z[0]).sin() * z[1];
            m.learn(&z, t, t - p).unwrap();
        }
        assert!(m.len() > 3, "{} rules", m.len());
        let (a, b) = ([0.6, 0.8], [-0.2, 0.1]);
        let probes: Vec<[f64; 2]> = (0..50).map(|i| [(i as f64 * 0.37).sin(), (i as f64 * 0.73).cos()]).collect();
        let before: Vec<f64> = probes.iter().map(|z| m.predict(z).unwrap()).collect();
        m.rescale(&a, &b);
        for (z, want) in probes.iter().zip(before) {
            let got = m.predict(&[a[0] * z[0] + b[0], a[1] * z[1] + b[1]]).unwrap();
            assert!((got - want).abs() < 1e-9 * want.abs().max(1.0), "{got} vs {want}");
        }
    }
}
