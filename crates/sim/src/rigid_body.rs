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
    /// Mass properties from a mass and an inertia tensor (must be invertible).
    pub fn new(mass: f64, inertia: Matrix3<f64>) -> Self {
        let inertia_inv = inertia.try_inverse().unwrap_or_else(Matrix3::identity);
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
