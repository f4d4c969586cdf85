//! Wind: Dryden turbulence (MIL-F-8785C, low altitude) and discrete
//! 1-cosine gusts, in earth axes (`docs/plant.md`, "Disturbances"). They act on the
//! vehicle only through the rotors' relative air velocity and the body drag.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const FT: f64 = 0.3048;
const KT: f64 = 0.514_444;

/// Turbulence severity: W20 is the wind speed at 20 ft.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Turbulence {
    /// No turbulence.
    None,
    /// W20 = 15 kt.
    Light,
    /// W20 = 30 kt.
    Moderate,
    /// W20 = 45 kt.
    Severe,
    /// An explicit W20, m/s.
    W20(f64),
}

impl Turbulence {
    /// W20 in m/s.
    pub fn w20(self) -> f64 {
        match self {
            Turbulence::None => 0.0,
            Turbulence::Light => 15.0 * KT,
            Turbulence::Moderate => 30.0 * KT,
            Turbulence::Severe => 45.0 * KT,
            Turbulence::W20(w) => w,
        }
    }

    /// By name: `none`, `light`, `moderate`, `severe`.
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "none" => Turbulence::None,
            "light" => Turbulence::Light,
            "moderate" => Turbulence::Moderate,
            "severe" => Turbulence::Severe,
            _ => return None,
        })
    }
}

/// Scale lengths `(L_u = L_v, L_w)` in metres at altitude `h` (m, clamped ≥ 3 m).
pub fn dryden_scales(h: f64) -> (f64, f64) {
    let h_ft = h.max(3.0) / FT;
    let l_u = h_ft / (0.177 + 0.000823 * h_ft).powf(1.2);
    (l_u * FT, h_ft * FT)
}

/// Intensities `(σ_u = σ_v, σ_w)` in m/s at altitude `h` (m) for `w20` (m/s).
pub fn dryden_sigmas(h: f64, w20: f64) -> (f64, f64) {
    let h_ft = h.max(3.0) / FT;
    let sigma_w = 0.1 * w20;
    (sigma_w / (0.177 + 0.000823 * h_ft).powf(0.4), sigma_w)
}

/// Dryden forming filters driven by white noise of two-sided intensity π
/// (discrete: N(0, π/dt) per step), integrated with the plant step.
/// `H_u = σ_u sqrt(2 L_u/(π V)) / (1 + (L_u/V) s)`;
/// `H_v = σ_v sqrt(L_v/(π V)) (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)²`, same for w.
#[derive(Debug, Clone)]
pub struct Dryden {
    w20: f64,
    u: f64,
    v: [f64; 2],
    w: [f64; 2],
    rng: ChaCha8Rng,
}

impl Dryden {
    /// A turbulence generator with its own random stream.
    pub fn new(level: Turbulence, seed: u64) -> Self {
        Self { w20: level.w20(), u: 0.0, v: [0.0; 2], w: [0.0; 2], rng: ChaCha8Rng::seed_from_u64(seed) }
    }

    fn second_order(x: &mut [f64; 2], t: f64, k: f64, n: f64, dt: f64) -> f64 {
        // x1' = x2, x2' = −x1/T² − 2 x2/T + n;  y = (k/T²)(x1 + √3 T x2)
        let (x1, x2) = (x[0], x[1]);
        x[0] = x1 + dt * x2;
        x[1] = x2 + dt * (-x1 / (t * t) - 2.0 * x2 / t + n);
        k / (t * t) * (x[0] + 3f64.sqrt() * t * x[1])
    }

    /// Advance by `dt` at altitude `h` (m) and airspeed `airspeed` (m/s,
    /// relative to the mean wind; the filters use `V = max(airspeed, 1)`); returns the gust velocity in earth
    /// axes (north, east, down).
    pub fn step(&mut self, dt: f64, h: f64, airspeed: f64) -> Vector3<f64> {
        if self.w20 <= 0.0 {
            return Vector3::zeros();
        }
        let v = airspeed.max(1.0);
        let (l_u, l_w) = dryden_scales(h);
        let (s_u, s_w) = dryden_sigmas(h, self.w20);
        let scale = (std::f64::consts::PI / dt).sqrt();
        let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
        let (nu, nv, nw) = (n() * scale, n() * scale, n() * scale);
        // Keep the Euler-integrated filters well inside their stability
        // region (T ≥ 20 dt); at 1 ms this only binds above 150 m/s.
        let tmin = 20.0 * dt;
        let tu = (l_u / v).max(tmin);
        let ku = s_u * (2.0 * tu / std::f64::consts::PI).sqrt();
        self.u += dt / tu * (-self.u + ku * nu);
        let kv = s_u * (tu / std::f64::consts::PI).sqrt();
        let yv = Self::second_order(&mut self.v, tu, kv, nv, dt);
        let tw = (l_w / v).max(tmin);
        let kw = s_w * (tw / std::f64::consts::PI).sqrt();
        let yw = Self::second_order(&mut self.w, tw, kw, nw, dt);
        Vector3::new(self.u, yv, yw)
    }
}

/// A discrete 1-cosine gust `w_g = (W/2)(1 − cos(2π (t − t0)/T_g))` on
/// `[t0, t0 + T_g]`, along `direction` (earth axes; `[0, 0, −1]` is an updraft).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gust {
    /// Start time t0, s.
    pub t0: f64,
    /// Length T_g, s.
    pub length: f64,
    /// Peak W, m/s.
    pub amplitude: f64,
    /// Unit direction in earth axes.
    pub direction: Vector3<f64>,
}

impl Gust {
    /// The gust velocity at `t`.
    pub fn velocity(&self, t: f64) -> Vector3<f64> {
        if t < self.t0 || t > self.t0 + self.length || self.length <= 0.0 {
            return Vector3::zeros();
        }
        let w = 0.5 * self.amplitude * (1.0 - (2.0 * std::f64::consts::PI * (t - self.t0) / self.length).cos());
        self.direction * w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_and_sigmas_at_ten_metres() {
        let (l_u, l_w) = dryden_scales(10.0);
        assert!((l_u - 67.4).abs() < 0.1, "L_u = {l_u}");
        assert!((l_w - 10.0).abs() < 1e-9);
        let (s_u, s_w) = dryden_sigmas(10.0, Turbulence::Light.w20());
        assert!((s_w - 0.77).abs() < 0.005, "σ_w = {s_w}");
        assert!((s_u - 1.46).abs() < 0.005, "σ_u = {s_u}");
    }

    #[test]
    fn dryden_output_standard_deviations_match_the_sigmas() {
        // 2000 correlation times of the slowest (u, v: T = L_u/V = 67 s).
        let (dt, h) = (0.05, 10.0);
        let (l_u, _) = dryden_scales(h);
        let n = (2000.0 * l_u / dt) as usize;
        let mut d = Dryden::new(Turbulence::Moderate, 42);
        let mut acc = [0.0f64; 3];
        let mut sq = [0.0f64; 3];
        for _ in 0..n {
            let g = d.step(dt, h, 0.0);
            for j in 0..3 {
                acc[j] += g[j];
                sq[j] += g[j] * g[j];
            }
        }
        let (s_u, s_w) = dryden_sigmas(h, Turbulence::Moderate.w20());
        for (j, want) in [s_u, s_u, s_w].iter().enumerate() {
            let mean = acc[j] / n as f64;
            let sd = (sq[j] / n as f64 - mean * mean).sqrt();
            assert!((sd / want - 1.0).abs() < 0.05, "axis {j}: σ = {sd}, MIL-F-8785C {want}");
        }
    }

    #[test]
    fn gust_has_the_one_minus_cosine_shape_and_peak() {
        let g = Gust { t0: 2.0, length: 1.0, amplitude: 2.0, direction: Vector3::new(0.0, 0.0, -1.0) };
        assert_eq!(g.velocity(1.99), Vector3::zeros());
        assert!((g.velocity(2.5).z + 2.0).abs() < 1e-12, "peak W at the middle");
        assert!((g.velocity(2.25).z + 1.0).abs() < 1e-12, "half at a quarter");
        assert!(g.velocity(3.0).z.abs() < 1e-12);
        assert_eq!(g.velocity(3.01), Vector3::zeros());
    }
}
