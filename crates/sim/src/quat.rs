//! Quaternion attitude (scalar first, `q = [q0, q1, q2, q3]`), the
//! earth-to-body direction cosine matrix and Euler angles (ZYX), as
//! corrected in `docs/plant.md`.

use nalgebra::{Matrix3, Vector3, Vector4};

/// Earth-to-body direction cosine matrix `C_bn = R_x(φ) R_y(θ) R_z(ψ)`
/// (`docs/plant.md`, "Kinematics"). Position rates use its transpose.
#[inline]
pub fn dcm_earth_to_body(q: &Vector4<f64>) -> Matrix3<f64> {
    let (q0, q1, q2, q3) = (q[0], q[1], q[2], q[3]);
    let (q00, q11, q22, q33) = (q0 * q0, q1 * q1, q2 * q2, q3 * q3);
    Matrix3::new(
        q00 + q11 - q22 - q33,
        2.0 * (q1 * q2 + q0 * q3),
        2.0 * (q1 * q3 - q0 * q2),
        2.0 * (q1 * q2 - q0 * q3),
        q00 - q11 + q22 - q33,
        2.0 * (q2 * q3 + q0 * q1),
        2.0 * (q1 * q3 + q0 * q2),
        2.0 * (q2 * q3 - q0 * q1),
        q00 - q11 - q22 + q33,
    )
}

/// Quaternion rate `q̇ = ½ Ω(ω) q` with
/// `Ω = [[0,−p,−q,−r],[p,0,r,−q],[q,−r,0,p],[r,q,−p,0]]`.
#[inline]
pub fn quat_rate(q: &Vector4<f64>, w: &Vector3<f64>) -> Vector4<f64> {
    let (p, qq, r) = (w[0], w[1], w[2]);
    0.5 * Vector4::new(
        -p * q[1] - qq * q[2] - r * q[3],
        p * q[0] + r * q[2] - qq * q[3],
        qq * q[0] - r * q[1] + p * q[3],
        r * q[0] + qq * q[1] - p * q[2],
    )
}

/// Euler angles `(φ, θ, ψ)` in radians from a unit quaternion (ZYX order).
#[inline]
pub fn euler_from_quat(q: &Vector4<f64>) -> Vector3<f64> {
    let (q0, q1, q2, q3) = (q[0], q[1], q[2], q[3]);
    let phi = (2.0 * (q0 * q1 + q2 * q3)).atan2(q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3);
    let theta = (2.0 * (q0 * q2 - q1 * q3)).clamp(-1.0, 1.0).asin();
    let psi = (2.0 * (q1 * q2 + q0 * q3)).atan2(q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3);
    Vector3::new(phi, theta, psi)
}

/// Unit quaternion from Euler angles (the paper's eq. for q0..q3, ZYX).
pub fn quat_from_euler(phi: f64, theta: f64, psi: f64) -> Vector4<f64> {
    let (sf, cf) = (0.5 * phi).sin_cos();
    let (st, ct) = (0.5 * theta).sin_cos();
    let (sp, cp) = (0.5 * psi).sin_cos();
    Vector4::new(
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dcm_matches_euler_rotation_product() {
        let (phi, theta, psi) = (0.3, -0.2, 1.1);
        let q = quat_from_euler(phi, theta, psi);
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, phi.cos(), phi.sin(), 0.0, -phi.sin(), phi.cos());
        let ry = Matrix3::new(theta.cos(), 0.0, -theta.sin(), 0.0, 1.0, 0.0, theta.sin(), 0.0, theta.cos());
        let rz = Matrix3::new(psi.cos(), psi.sin(), 0.0, -psi.sin(), psi.cos(), 0.0, 0.0, 0.0, 1.0);
        let c = dcm_earth_to_body(&q);
        assert!((c - rx * ry * rz).norm() < 1e-12);
        assert!((c * c.transpose() - Matrix3::identity()).norm() < 1e-12);
    }

    #[test]
    fn euler_round_trip() {
        let q = quat_from_euler(0.4, 0.5, -2.0);
        let e = euler_from_quat(&q);
        assert!((e - Vector3::new(0.4, 0.5, -2.0)).norm() < 1e-12);
        assert!((q.norm() - 1.0).abs() < 1e-15);
    }
}
