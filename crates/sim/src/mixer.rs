//! Hexa-X allocation (`docs/plant.md`, "Geometry, mixer and attitude loop"): `[T, L, M, N]ᵀ = B f`
//! with rows `1`, `−y_i`, `x_i`, `(k_Q/k_T) d_i`, mixed with the
//! pseudo-inverse; on saturation yaw is given up first, then roll and pitch,
//! and collective is kept.

use crate::params::PlantModel;
use crate::N_ROTORS;
use nalgebra::{SMatrix, Vector4};

/// The allocation matrix, its pseudo-inverse and the thrust limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    /// Effectiveness `B` (4 × 6).
    pub b: SMatrix<f64, 4, N_ROTORS>,
    /// Pseudo-inverse `B⁺ = Bᵀ (B Bᵀ)⁻¹` (6 × 4).
    pub b_pinv: SMatrix<f64, N_ROTORS, 4>,
    /// Per-rotor thrust limits, N.
    pub t_min: f64,
    /// Upper per-rotor thrust limit, N.
    pub t_max: f64,
    k_t: f64,
}

impl Mixer {
    /// The mixer for a validated plant.
    pub fn new(model: &PlantModel) -> Self {
        let ratio = model.k_q / model.k_t;
        let b = SMatrix::<f64, 4, N_ROTORS>::from_fn(|r, i| match r {
            0 => 1.0,
            1 => -model.hubs[i].y,
            2 => model.hubs[i].x,
            _ => ratio * model.spin[i],
        });
        let bbt = b * b.transpose();
        let inv = bbt.try_inverse().expect("hexa-X allocation matrix has full row rank");
        Self { b, b_pinv: b.transpose() * inv, t_min: model.t_min, t_max: model.t_max, k_t: model.k_t }
    }

    /// The mixer for rotors of known efficiency `eta` (a rotor fault that
    /// the flight controller knows of, e.g. from ESC telemetry): the
    /// allocation uses `B diag(η)`, so a lost rotor (η = 0) gets no share and
    /// the others carry its thrust.
    pub fn with_efficiency(model: &PlantModel, eta: &[f64; N_ROTORS]) -> Self {
        let mut m = Self::new(model);
        let mut b_eff = m.b;
        for i in 0..N_ROTORS {
            for r in 0..4 {
                b_eff[(r, i)] *= eta[i].clamp(0.0, 1.0);
            }
        }
        if let Some(inv) = (b_eff * b_eff.transpose()).try_inverse() {
            m.b_pinv = b_eff.transpose() * inv;
        }
        m
    }

    /// Per-rotor thrusts for a wrench `[T, L, M, N]`, within `[t_min, t_max]`.
    pub fn mix(&self, wrench: &Vector4<f64>) -> [f64; N_ROTORS] {
        // B⁺ w split by columns: collective, roll and pitch, yaw.
        let q = &self.b_pinv;
        let base: [f64; N_ROTORS] = core::array::from_fn(|i| q[(i, 0)] * wrench[0]);
        let rp: [f64; N_ROTORS] = core::array::from_fn(|i| q[(i, 1)] * wrench[1] + q[(i, 2)] * wrench[2]);
        let yaw: [f64; N_ROTORS] = core::array::from_fn(|i| q[(i, 3)] * wrench[3]);
        // Largest s in [0, 1] with lo ≤ x_i + s d_i ≤ hi for all i.
        let fit = |x: &[f64; N_ROTORS], d: &[f64; N_ROTORS]| -> f64 {
            let mut s: f64 = 1.0;
            for i in 0..N_ROTORS {
                let hi = x[i] + d[i];
                if hi > self.t_max && d[i] > 0.0 {
                    s = s.min(((self.t_max - x[i]) / d[i]).max(0.0));
                } else if hi < self.t_min && d[i] < 0.0 {
                    s = s.min(((self.t_min - x[i]) / d[i]).max(0.0));
                }
            }
            s
        };
        let s_rp = fit(&base, &rp);
        let with_rp: [f64; N_ROTORS] = core::array::from_fn(|i| base[i] + s_rp * rp[i]);
        let s_yaw = fit(&with_rp, &yaw);
        core::array::from_fn(|i| (with_rp[i] + s_yaw * yaw[i]).clamp(self.t_min, self.t_max))
    }

    /// Rotor speed command for a thrust: `Ω_cmd = sqrt(T / k_T)`.
    #[inline]
    pub fn omega_for_thrust(&self, thrust: f64) -> f64 {
        (thrust.max(0.0) / self.k_t).sqrt()
    }

    /// The wrench `B f` that rotor thrusts `f` produce (static model).
    pub fn wrench(&self, f: &[f64; N_ROTORS]) -> Vector4<f64> {
        self.b * nalgebra::SVector::<f64, N_ROTORS>::from_column_slice(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::PlantParams;

    fn mixer() -> Mixer {
        Mixer::new(&PlantParams::default().check().unwrap())
    }

    #[test]
    fn mixer_pseudo_inverse_is_right_inverse() {
        let m = mixer();
        let e = m.b * m.b_pinv - nalgebra::Matrix4::identity();
        assert!(e.norm() < 1e-12, "B B+ − I = {e}");
    }

    #[test]
    fn mixer_pure_moments_leave_collective_unchanged() {
        let m = mixer();
        let hover = 29.43;
        for w in [
            Vector4::new(hover, 0.5, 0.0, 0.0),
            Vector4::new(hover, 0.0, 0.5, 0.0),
            Vector4::new(hover, 0.0, 0.0, 0.05),
        ] {
            let f = m.mix(&w);
            let total: f64 = f.iter().sum();
            assert!((total - hover).abs() < 1e-12);
            assert!((m.wrench(&f) - w).norm() < 1e-12);
        }
    }

    #[test]
    fn mixer_gives_up_yaw_first_on_saturation() {
        let m = mixer();
        let t = 6.0 * m.t_max * 0.9;
        let w = Vector4::new(t, 0.3, 0.0, 0.5);
        let f = m.mix(&w);
        let got = m.wrench(&f);
        assert!((got[0] - t).abs() < 1e-9, "collective kept");
        assert!((got[1] - 0.3).abs() < 1e-9, "roll kept");
        assert!(got[3].abs() < 0.5, "yaw reduced: {}", got[3]);
        assert!(f.iter().all(|&x| x <= m.t_max + 1e-12 && x >= m.t_min - 1e-12));
    }
}
