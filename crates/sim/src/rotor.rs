//! Blade-element/momentum rotor (`docs/plant.md`, "Rotors"): Seddon's thrust with
//! Glauert's inflow, solved jointly by a warm-started, step-halving Newton
//! iteration; torque from induced plus profile power; optional H-force.

/// Geometry and aerodynamics of one rotor (the inputs of [`RotorModel`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorParams {
    /// Air density ρ, kg/m³.
    pub rho: f64,
    /// Blade radius R, m.
    pub radius: f64,
    /// Number of blades N_b.
    pub blades: f64,
    /// Blade chord c, m.
    pub chord: f64,
    /// Lift-curve slope a, 1/rad.
    pub lift_slope: f64,
    /// Blade pitch θ0 at 0.75 R, rad.
    pub theta0: f64,
    /// Profile drag coefficient C_D0.
    pub cd0: f64,
    /// Induced power correction k_ind.
    pub k_ind: f64,
    /// Forward-flight profile power correction κ.
    pub kappa: f64,
    /// Whether the in-plane H-force is produced.
    pub h_force: bool,
}

/// A rotor ready to solve: [`RotorParams`] plus derived constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorModel {
    /// The parameters it was built from.
    pub params: RotorParams,
    sigma: f64,
    area: f64,
    half_sa: f64,
    profile: f64,
    h_coef: f64,
}

impl From<RotorParams> for RotorModel {
    fn from(p: RotorParams) -> Self {
        let area = core::f64::consts::PI * p.radius * p.radius;
        let sigma = p.blades * p.chord / (core::f64::consts::PI * p.radius);
        Self {
            params: p,
            sigma,
            area,
            half_sa: 0.5 * sigma * p.lift_slope,
            profile: sigma * p.cd0 / 8.0 * p.rho * area,
            h_coef: if p.h_force { 0.25 * p.rho * p.blades * p.chord * p.radius } else { 0.0 },
        }
    }
}

/// Stop tolerance of the Newton inflow iteration on `|Δλ_i|`. Convergence is
/// quadratic, so the error left after a step this small is about
/// `|f″/2f′| Δ² ≈ 1e-13` (λ_i is about 0.05 at hover).
pub const NEWTON_TOL: f64 = 1e-7;
/// Iteration cap of the Newton inflow iteration.
pub const NEWTON_MAX_ITER: u32 = 10;

/// One Newton step `Δλ_i = −f/f'` for `f(λ_i) = λ_i − C_T/(2s)`,
/// `s = sqrt(μ² + λ²)`, `λ = λ_c + λ_i`, `C_T = (σa/2)(base − λ/2)`, with
/// `f' = 1 + (σa/2)/(4s) + C_T λ/(2s³)`. Numerator and denominator are
/// multiplied by `4s³`, so the step costs one square root and one division:
/// `Δλ_i = −s² (4 λ_i s − 2 C_T) / (s² (4s + σa/2) + 2 C_T λ)`.
#[inline(always)]
fn newton_step(half_sa: f64, base: f64, mu2: f64, lambda_c: f64, li: f64) -> f64 {
    let lt = lambda_c + li;
    let s2 = mu2 + lt * lt;
    let s = s2.sqrt();
    let ct = half_sa * (base - 0.5 * lt);
    -(s2 * (4.0 * li * s - 2.0 * ct)) / (s2 * (4.0 * s + half_sa) + 2.0 * ct * lt)
}

/// Whether a warm-start guess of the total inflow `λ = λ_c + λ_i` cannot
/// be near a solution: `λ ≤ 0` (outside momentum theory's branch), or far
/// beyond `2 base` where the blade's thrust `(σa/2)(base − λ/2)` is
/// already negative. The second happens when a rotor spins up from rest
/// in a descent, where the last solution's `λ_i ≈ −λ_c` was taken at a
/// tip speed near zero; Newton would not get back within its iterations.
#[inline(always)]
fn implausible(lambda: f64, base: f64) -> bool {
    lambda <= 0.0 || lambda > 2.0 * base + 1.0
}

/// What one rotor produces at one operating point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotorSolution {
    /// Thrust T along the rotor axis (upwards), N.
    pub thrust: f64,
    /// Thrust coefficient C_T = T / (ρ A (ΩR)²).
    pub c_t: f64,
    /// Induced inflow ratio λ_i.
    pub lambda_i: f64,
    /// Induced velocity v_i = λ_i Ω R, m/s.
    pub v_i: f64,
    /// Rotor (shaft) torque Q = P / Ω, N·m.
    pub torque: f64,
    /// Shaft power P = P_ind + P_0, W.
    pub power: f64,
    /// In-plane H-force magnitude, N (opposes the in-plane relative velocity).
    pub h_force: f64,
    /// Newton iterations used.
    pub iterations: u32,
}

impl RotorModel {
    /// Disc area A = π R², m².
    #[inline]
    pub fn area(&self) -> f64 {
        self.area
    }

    /// Solidity σ = N_b c / (π R).
    #[inline]
    pub fn solidity(&self) -> f64 {
        self.sigma
    }

    /// Seddon's thrust coefficient
    /// `C_T = (σ a/2)[θ0/3 (1 + 3/2 μ²) − (λ_c + λ_i)/2]`.
    #[inline]
    pub fn c_t(&self, lambda_c: f64, mu: f64, lambda_i: f64) -> f64 {
        self.half_sa * (self.params.theta0 / 3.0 * (1.0 + 1.5 * mu * mu) - 0.5 * (lambda_c + lambda_i))
    }

    /// A cold-start inflow guess that depends on nothing but the blade:
    /// `sqrt(C_T*/2)` with `C_T* = σ a θ0 / 6` (thrust from pitch alone).
    #[inline]
    pub fn cold_start(&self) -> f64 {
        (self.half_sa * self.params.theta0 / 6.0).sqrt()
    }

    /// Static (hover) inflow ratio: the positive root of
    /// `2 λ² = (σa/2)(θ0/3 − λ/2)`.
    pub fn static_inflow(&self) -> f64 {
        let b = self.half_sa;
        // 2λ² + (b/2) λ − b θ0/3 = 0
        let (qa, qb, qc) = (2.0, 0.5 * b, -b * self.params.theta0 / 3.0);
        (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa)
    }

    /// Static thrust coefficient `T = k_T Ω²`, `k_T = ρ A R² C_T0`.
    pub fn k_t(&self) -> f64 {
        let l = self.static_inflow();
        let r = self.params.radius;
        self.params.rho * self.area * r * r * 2.0 * l * l
    }

    /// Static torque coefficient `Q = k_Q Ω²` (induced plus profile power).
    pub fn k_q(&self) -> f64 {
        let l = self.static_inflow();
        self.params.k_ind * self.k_t() * l * self.params.radius + self.profile * self.params.radius.powi(3)
    }

    /// Newton solve of `f(λ_i) = λ_i − C_T(λ_i)/(2 s)`,
    /// `s = sqrt(μ² + (λ_c + λ_i)²)`, from `guess`; returns `(λ_i, C_T, iterations)`.
    /// Keeps `λ_c + λ_i > 0` by halving the step.
    #[inline]
    pub fn solve_inflow(&self, lambda_c: f64, mu: f64, guess: f64) -> (f64, f64, u32) {
        let half_sa = self.half_sa;
        let base = self.params.theta0 / 3.0 * (1.0 + 1.5 * mu * mu);
        let mu2 = mu * mu;
        let mut li = guess;
        if implausible(lambda_c + li, base) || !li.is_finite() {
            li = (self.cold_start()).max(-lambda_c + 1e-6);
        }
        let mut iters = 0;
        while iters < NEWTON_MAX_ITER {
            iters += 1;
            let mut delta = newton_step(half_sa, base, mu2, lambda_c, li);
            let mut halvings = 0;
            while lambda_c + li + delta <= 0.0 && halvings < 60 {
                delta *= 0.5;
                halvings += 1;
            }
            li += delta;
            if delta.abs() < NEWTON_TOL {
                break;
            }
        }
        let ct = half_sa * (base - 0.5 * (lambda_c + li));
        (li, ct, iters)
    }

    /// [`solve`](Self::solve) for `N` rotors at once, with exactly the same
    /// arithmetic per rotor (bit-identical results): the Newton iterations
    /// of all rotors run side by side, so their independent chains of square
    /// roots and divisions overlap instead of running one after the other.
    /// A rotor stops iterating when it alone has converged.
    pub fn solve_all<const N: usize>(
        &self,
        omega: &[f64; N],
        v_n: &[f64; N],
        v_t: &[f64; N],
        guess: &[f64; N],
    ) -> [RotorSolution; N] {
        let p = &self.params;
        let half_sa = self.half_sa;
        let mut tip = [0.0; N];
        let mut inv_tip = [0.0; N];
        let mut lc = [0.0; N];
        let mut mu = [0.0; N];
        let mut base = [0.0; N];
        let mut mu2 = [0.0; N];
        let mut li = *guess;
        let mut iters = [0u32; N];
        // Lanes still iterating (a still rotor is never solved).
        let mut active = [false; N];
        let mut cold = false;
        for i in 0..N {
            // Branch-free, so that it vectorises; a still rotor's lane is
            // computed (with a unit tip speed) and then ignored.
            tip[i] = omega[i] * p.radius;
            active[i] = tip[i].abs() >= 1e-6;
            inv_tip[i] = 1.0 / if active[i] { tip[i] } else { 1.0 };
            lc[i] = v_n[i] * inv_tip[i];
            mu[i] = v_t[i] * inv_tip[i];
            base[i] = p.theta0 / 3.0 * (1.0 + 1.5 * mu[i] * mu[i]);
            mu2[i] = mu[i] * mu[i];
            cold |= active[i] && (implausible(lc[i] + li[i], base[i]) || !li[i].is_finite());
        }
        if cold {
            for i in 0..N {
                if active[i] && (implausible(lc[i] + li[i], base[i]) || !li[i].is_finite()) {
                    li[i] = (self.cold_start()).max(-lc[i] + 1e-6);
                }
            }
        }
        let mut delta = [0.0; N];
        let mut any_active = active.iter().any(|&a| a);
        while any_active {
            // The same expressions as `solve_inflow`, for every lane (the
            // finished ones too, so that the loop has no branch and
            // vectorises; their steps are discarded).
            let mut any_bad = false;
            for i in 0..N {
                delta[i] = newton_step(half_sa, base[i], mu2[i], lc[i], li[i]);
                any_bad |= lc[i] + li[i] + delta[i] <= 0.0;
            }
            if any_bad {
                // Rare: halve the step until λ_c + λ_i stays positive.
                for i in 0..N {
                    let mut halvings = 0;
                    while lc[i] + li[i] + delta[i] <= 0.0 && halvings < 60 {
                        delta[i] *= 0.5;
                        halvings += 1;
                    }
                }
            }
            any_active = false;
            for i in 0..N {
                let a = active[i];
                li[i] = if a { li[i] + delta[i] } else { li[i] };
                iters[i] += u32::from(a);
                let converged = delta[i].abs() < NEWTON_TOL;
                active[i] = a && !converged && iters[i] < NEWTON_MAX_ITER;
                any_active |= active[i];
            }
        }
        core::array::from_fn(|i| {
            if tip[i].abs() < 1e-6 {
                return RotorSolution { lambda_i: guess[i], ..RotorSolution::default() };
            }
            let c_t = half_sa * (base[i] - 0.5 * (lc[i] + li[i]));
            self.finish(p.radius * inv_tip[i], v_n[i], v_t[i], tip[i], mu[i], li[i], c_t, iters[i])
        })
    }

    /// The thrust, power, torque and H-force of a solved inflow.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        inv_omega: f64,
        v_n: f64,
        v_t: f64,
        tip: f64,
        mu: f64,
        li: f64,
        c_t: f64,
        iterations: u32,
    ) -> RotorSolution {
        let p = &self.params;
        let tip2 = tip * tip;
        let thrust = c_t * p.rho * self.area * tip2;
        let v_i = li * tip;
        let p_ind = p.k_ind * thrust * v_i + thrust * v_n;
        let p_0 = self.profile * (1.0 + p.kappa * mu * mu) * tip2 * tip;
        let power = p_ind + p_0;
        let h_force = self.h_force_per_speed(tip, v_i) * v_t;
        RotorSolution { thrust, c_t, lambda_i: li, v_i, torque: power * inv_omega, power, h_force, iterations }
    }

    /// The H-force per unit in-plane speed, `H / V_t = ¼ ρ N_b c R (C_D0 ΩR + a θ0 v_i)`
    /// (0 when the H-force is off), N·s/m: the force's direction needs no
    /// division by `V_t`.
    #[inline]
    pub fn h_force_per_speed(&self, tip: f64, v_i: f64) -> f64 {
        let p = &self.params;
        self.h_coef * (p.cd0 * tip + p.lift_slope * p.theta0 * v_i)
    }

    /// Thrust, inflow, torque and power at rotor speed `omega` (rad/s), with
    /// the normal relative velocity `v_n` (positive in climb) and the in-plane
    /// speed `v_t` (m/s), warm-started from the inflow ratio `guess`.
    #[inline]
    pub fn solve(&self, omega: f64, v_n: f64, v_t: f64, guess: f64) -> RotorSolution {
        let p = &self.params;
        let tip = omega * p.radius;
        if tip.abs() < 1e-6 {
            return RotorSolution { lambda_i: guess, ..RotorSolution::default() };
        }
        let inv_tip = 1.0 / tip;
        let lambda_c = v_n * inv_tip;
        let mu = v_t * inv_tip;
        let (li, c_t, iterations) = self.solve_inflow(lambda_c, mu, guess);
        self.finish(p.radius * inv_tip, v_n, v_t, tip, mu, li, c_t, iterations)
    }
}
