//! Nelson's 6-DOF rigid-body equations in body axes, with quaternion
//! attitude and earth-frame position (`docs/plant.md`, "Rigid body").

use crate::quat::quat_rate;
use nalgebra::{Matrix3, Vector3, Vector4};

/// Mass properties at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProps {
    /// Total mass, kg.
    pub mass: f64,
    /// Inertia tensor `[[Ix, −Ixy, −Ixz], …]` about the reference point, kg·m².
    pub inertia: Matrix3<f64>,
    /// Its inverse.
    pub inertia_inv: Matrix3<f64>,
}

impl MassProps {
    /// Mass properties from a mass and a symmetric inertia tensor (must be
    /// invertible; its upper triangle is used). The inverse is the
    /// adjugate over the determinant: six cofactors and one division.
    #[inline]
    pub fn new(mass: f64, inertia: Matrix3<f64>) -> Self {
        let j = &inertia;
        let (a, b, c, d, e, f) = (j[(0, 0)], j[(1, 1)], j[(2, 2)], j[(0, 1)], j[(0, 2)], j[(1, 2)]);
        let (ca, cb, cc) = (b * c - f * f, a * c - e * e, a * b - d * d);
        let (cd, ce, cf) = (e * f - d * c, d * f - b * e, d * e - a * f);
        let det = a * ca + d * cd + e * ce;
        let inertia_inv = if det != 0.0 && det.is_finite() {
            let k = 1.0 / det;
            Matrix3::new(ca * k, cd * k, ce * k, cd * k, cb * k, cf * k, ce * k, cf * k, cc * k)
        } else {
            Matrix3::identity()
        };
        Self { mass, inertia, inertia_inv }
    }
}

/// Time derivatives of the rigid-body part of the state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidRates {
    /// Earth-frame position rate `C_bnᵀ [u, v, w]`.
    pub pos: Vector3<f64>,
    /// Body acceleration `[u̇, v̇, ẇ]`.
    pub vel: Vector3<f64>,
    /// Body angular acceleration `[ṗ, q̇, ṙ]`.
    pub rates: Vector3<f64>,
    /// Quaternion rate.
    pub quat: Vector4<f64>,
}

/// Derivatives for body velocity `vel`, body rates `w`, attitude `q` (with
/// its DCM `c_bn`), non-gravitational body force `force` and moment `moment`.
/// Gravity `g` enters through `C_bn [0, 0, g]`.
///
/// `u̇ = Fx/m − q w + r v` (and cyclic), `J ω̇ = M − ω × J ω`, which is
/// Nelson's set with `Ixy = Iyz = 0`.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn derivatives(
    vel: &Vector3<f64>,
    w: &Vector3<f64>,
    q: &Vector4<f64>,
    c_bn: &Matrix3<f64>,
    mp: &MassProps,
    force: &Vector3<f64>,
    moment: &Vector3<f64>,
    g: f64,
) -> RigidRates {
    let gravity_b = c_bn.column(2) * g;
    let acc = force / mp.mass + gravity_b - w.cross(vel);
    let h = mp.inertia * w;
    let ang = mp.inertia_inv * (moment - w.cross(&h));
    RigidRates { pos: c_bn.transpose() * vel, vel: acc, rates: ang, quat: quat_rate(q, w) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_a_full_symmetric_inertia() {
        let j = Matrix3::new(0.021, -0.0013, 0.0021, -0.0013, 0.019, -0.0007, 0.0021, -0.0007, 0.037);
        let mp = MassProps::new(2.0, j);
        assert!((mp.inertia_inv * j - Matrix3::identity()).norm() < 1e-12);
        assert!((mp.inertia_inv - j.try_inverse().unwrap()).norm() < 1e-9 * mp.inertia_inv.norm());
        assert_eq!(MassProps::new(1.0, Matrix3::zeros()).inertia_inv, Matrix3::identity());
    }
}
