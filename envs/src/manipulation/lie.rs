//! Rotations and rigid transforms in ogbench's `lie` arithmetic (quaternions `wxyz`), written
//! operation for operation as ogbench computes them, so the controller's targets carry the same
//! rounding.

use mujoco_rs::wrappers::fun::utility::mju_mat_2_quat;

/// A unit quaternion `(w, x, y, z)`.
pub type Quat = [f64; 4];

/// ogbench's float64 `get_epsilon`.
const EPS: f64 = 1e-10;

/// `SO3.multiply`.
#[inline]
pub fn mul(a: &Quat, b: &Quat) -> Quat {
    let [w0, x0, y0, z0] = *a;
    let [w1, x1, y1, z1] = *b;
    [
        -x0 * x1 - y0 * y1 - z0 * z1 + w0 * w1,
        x0 * w1 + y0 * z1 - z0 * y1 + w0 * x1,
        -x0 * z1 + y0 * w1 + z0 * x1 + w0 * y1,
        x0 * y1 - y0 * x1 + z0 * w1 + w0 * z1,
    ]
}

/// `SO3.inverse` (conjugate).
#[inline]
pub fn inverse(q: &Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

/// `SO3.exp` of a tangent vector.
pub fn exp(t: [f64; 3]) -> Quat {
    let theta_sq = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
    let theta_4 = theta_sq * theta_sq;
    let taylor = theta_sq < EPS;
    let safe = if taylor { 1.0 } else { theta_sq.sqrt() };
    let half = 0.5 * safe;
    let (real, imag) = if taylor {
        (1.0 - theta_sq / 8.0 + theta_4 / 384.0, 0.5 - theta_sq / 48.0 + theta_4 / 3840.0)
    } else {
        (half.cos(), half.sin() / safe)
    };
    [real, imag * t[0], imag * t[1], imag * t[2]]
}

/// `SO3.from_z_radians`.
#[inline]
pub fn from_z(theta: f64) -> Quat {
    exp([0.0, 0.0, theta])
}

/// `SO3.compute_yaw_radians`.
#[inline]
pub fn yaw(q: &Quat) -> f64 {
    let [q0, q1, q2, q3] = *q;
    (2.0 * (q0 * q3 + q1 * q2)).atan2(1.0 - 2.0 * (q2 * q2 + q3 * q3))
}

/// `SO3.from_matrix` (MuJoCo's `mju_mat2Quat` of a row-major 3×3 matrix).
#[inline]
pub fn from_matrix(m: &[f64; 9]) -> Quat {
    let mut q = [0.0; 4];
    mju_mat_2_quat(&mut q, m);
    q
}

/// `SO3.apply`: `q ⊗ (0, v) ⊗ q⁻¹`.
#[inline]
pub fn apply(q: &Quat, v: &[f64; 3]) -> [f64; 3] {
    let r = mul(&mul(q, &[0.0, v[0], v[1], v[2]]), &inverse(q));
    [r[1], r[2], r[3]]
}

/// A rigid transform (ogbench's `SE3`, `wxyz_xyz`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se3 {
    /// The rotation.
    pub rot: Quat,
    /// The translation.
    pub pos: [f64; 3],
}

impl Se3 {
    /// `SE3.multiply`: `(R_a R_b, R_a t_b + t_a)`.
    pub fn compose(&self, other: &Se3) -> Se3 {
        let r = apply(&self.rot, &other.pos);
        Se3 { rot: mul(&self.rot, &other.rot), pos: [r[0] + self.pos[0], r[1] + self.pos[1], r[2] + self.pos[2]] }
    }

    /// `SE3.inverse`.
    pub fn inverse(&self) -> Se3 {
        let r_inv = inverse(&self.rot);
        let t = apply(&r_inv, &self.pos);
        Se3 { rot: r_inv, pos: [-t[0], -t[1], -t[2]] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotations_compose_and_invert() {
        let a = from_z(0.7);
        assert!((yaw(&a) - 0.7).abs() < 1e-15);
        let b = mul(&a, &from_z(-0.2));
        assert!((yaw(&b) - 0.5).abs() < 1e-15);
        let t = Se3 { rot: mul(&from_z(0.3), &[0.0, 1.0, 0.0, 0.0]), pos: [0.1, -0.2, 0.3] };
        let id = t.compose(&t.inverse());
        assert!(id.pos.iter().all(|x| x.abs() < 1e-15), "{id:?}");
        assert!((id.rot[0].abs() - 1.0).abs() < 1e-15);
        // A quarter turn about z maps x to y.
        let v = apply(&from_z(std::f64::consts::FRAC_PI_2), &[1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15);
    }
}
