//! Rigid motions x ↦ R·x + t as plain arrays, their 4×4 form, composition and inverse, and
//! the least-squares rigid motion between paired points (Kabsch).

use nalgebra::{Matrix3, Vector3};

/// A proper rigid motion: `rotation` is orthonormal with determinant +1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidMotion {
    pub rotation: [[f64; 3]; 3],
    pub translation: [f64; 3],
}

/// Why a 4×4 matrix is not a proper rigid motion.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MatrixError {
    #[error("the matrix has a non-finite entry")]
    NonFinite,
    #[error("its last row is {0:?}, not [0, 0, 0, 1]")]
    LastRow([f64; 4]),
    #[error("its 3×3 part is not a rotation (|RᵀR − I| = {0:.2e}, det {1:.6}); only rigid motions are allowed")]
    NotRotation(f64, f64),
}

impl RigidMotion {
    pub const IDENTITY: RigidMotion = RigidMotion { rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], translation: [0.0; 3] };

    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let q = self.rotate(p);
        [q[0] + self.translation[0], q[1] + self.translation[1], q[2] + self.translation[2]]
    }

    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
    }

    /// `self` after `first`: x ↦ self(first(x)).
    pub fn after(&self, first: &RigidMotion) -> RigidMotion {
        let r = self.r() * first.r();
        RigidMotion::from_parts(&r, &(self.r() * first.t() + self.t()))
    }

    pub fn inverse(&self) -> RigidMotion {
        let rt = self.r().transpose();
        RigidMotion::from_parts(&rt, &(-(rt * self.t())))
    }

    /// Rotation angle in degrees.
    pub fn angle_degrees(&self) -> f64 {
        ((self.r().trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// Unit rotation axis (any unit vector when the angle is 0).
    pub fn axis(&self) -> [f64; 3] {
        let r = &self.rotation;
        let w = Vector3::new(r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]);
        if w.norm() > 1e-9 {
            let u = w.normalize();
            return [u[0], u[1], u[2]];
        }
        // angle 0 or 180°: the axis is the eigenvector of R + I with the largest column
        let m = self.r() + Matrix3::identity();
        let c = (0..3).max_by(|&a, &b| m.column(a).norm().total_cmp(&m.column(b).norm())).unwrap_or(0);
        let col = m.column(c);
        if col.norm() > 1e-9 {
            let u = col.normalize();
            [u[0], u[1], u[2]]
        } else {
            [0.0, 0.0, 1.0]
        }
    }

    pub fn translation_length(&self) -> f64 {
        self.t().norm()
    }

    /// The largest displacement this motion gives a point within `radius` of `centre`, against
    /// `other`: how far apart two motions are over a part.
    pub fn distance_over(&self, other: &RigidMotion, centre: [f64; 3], radius: f64) -> f64 {
        let d = self.r() - other.r();
        let shift = (self.t() - other.t()) + d * v(centre);
        shift.norm() + d.norm() * radius
    }

    /// Row-major 4×4 matrix.
    pub fn matrix(&self) -> [[f64; 4]; 4] {
        let (r, t) = (&self.rotation, &self.translation);
        [[r[0][0], r[0][1], r[0][2], t[0]], [r[1][0], r[1][1], r[1][2], t[1]], [r[2][0], r[2][1], r[2][2], t[2]], [0.0, 0.0, 0.0, 1.0]]
    }

    /// The motion of a row-major 4×4 matrix, which must be rigid to 1e-6.
    pub fn from_matrix(m: &[[f64; 4]; 4]) -> Result<RigidMotion, MatrixError> {
        if m.iter().flatten().any(|x| !x.is_finite()) {
            return Err(MatrixError::NonFinite);
        }
        if m[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(MatrixError::LastRow(m[3]));
        }
        let r = Matrix3::from_fn(|i, j| m[i][j]);
        let off = (r.transpose() * r - Matrix3::identity()).norm();
        let det = r.determinant();
        if off > 1e-6 || (det - 1.0).abs() > 1e-6 {
            return Err(MatrixError::NotRotation(off, det));
        }
        Ok(RigidMotion::from_parts(&orthonormalised(&r), &Vector3::new(m[0][3], m[1][3], m[2][3])))
    }

    /// Rotation by the rotation vector `w` (axis · angle in radians), then translation `t`.
    pub fn from_rotation_vector(w: [f64; 3], t: [f64; 3]) -> RigidMotion {
        RigidMotion::from_parts(&exp_so3(v(w)), &v(t))
    }

    pub(crate) fn r(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.rotation[i][j])
    }

    pub(crate) fn t(&self) -> Vector3<f64> {
        v(self.translation)
    }

    pub(crate) fn from_parts(r: &Matrix3<f64>, t: &Vector3<f64>) -> RigidMotion {
        RigidMotion { rotation: [0, 1, 2].map(|i| [0, 1, 2].map(|j| r[(i, j)])), translation: [t[0], t[1], t[2]] }
    }
}

pub(crate) fn v(p: [f64; 3]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}

/// Rodrigues' formula.
pub(crate) fn exp_so3(w: Vector3<f64>) -> Matrix3<f64> {
    let theta = w.norm();
    let k = Matrix3::new(0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0);
    if theta < 1e-12 {
        return Matrix3::identity() + k;
    }
    Matrix3::identity() + k * (theta.sin() / theta) + k * k * ((1.0 - theta.cos()) / (theta * theta))
}

/// The rotation nearest to `r` (polar factor), so rounding never accumulates.
pub(crate) fn orthonormalised(r: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = r.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(vt)) => {
            let mut d = Matrix3::identity();
            if (u * vt).determinant() < 0.0 {
                d[(2, 2)] = -1.0;
            }
            u * d * vt
        }
        _ => *r,
    }
}

/// The rigid motion that maps the first points of the pairs onto the second in the least-squares
/// sense (Kabsch); `None` for fewer than 3 pairs or a degenerate set.
pub fn kabsch(pairs: &[([f64; 3], [f64; 3])]) -> Option<RigidMotion> {
    if pairs.len() < 3 {
        return None;
    }
    let n = pairs.len() as f64;
    let cx = pairs.iter().fold(Vector3::zeros(), |a, p| a + v(p.0)) / n;
    let cy = pairs.iter().fold(Vector3::zeros(), |a, p| a + v(p.1)) / n;
    let h = pairs.iter().fold(Matrix3::zeros(), |a, p| a + (v(p.0) - cx) * (v(p.1) - cy).transpose());
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * d * u.transpose();
    Some(RigidMotion::from_parts(&r, &(cy - r * cx)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_motion_and_its_inverse_cancel() {
        let m = RigidMotion::from_rotation_vector([0.3, -0.5, 0.7], [120.0, -40.0, 300.0]);
        let p = [12.0, 34.0, -56.0];
        let q = m.inverse().apply(m.apply(p));
        assert!((0..3).all(|k| (q[k] - p[k]).abs() < 1e-12), "{q:?}");
        assert!((m.angle_degrees() - (0.83f64).sqrt().to_degrees()).abs() < 1e-9);
        let back = RigidMotion::from_matrix(&m.matrix()).unwrap();
        assert!(back.distance_over(&m, [0.0; 3], 1000.0) < 1e-9);
    }

    #[test]
    fn a_scaled_or_mirrored_matrix_is_refused() {
        let mut m = RigidMotion::IDENTITY.matrix();
        m[0][0] = 2.0;
        assert!(matches!(RigidMotion::from_matrix(&m), Err(MatrixError::NotRotation(..))));
        m[0][0] = -1.0;
        assert!(matches!(RigidMotion::from_matrix(&m), Err(MatrixError::NotRotation(..))));
        let mut m = RigidMotion::IDENTITY.matrix();
        m[3][0] = 1.0;
        assert!(matches!(RigidMotion::from_matrix(&m), Err(MatrixError::LastRow(_))));
    }

    #[test]
    fn kabsch_recovers_a_motion() {
        let m = RigidMotion::from_rotation_vector([0.0, 0.0, 3.0], [1.0, 2.0, 3.0]);
        let pts = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 7.0]];
        let pairs: Vec<_> = pts.iter().map(|&p| (p, m.apply(p))).collect();
        let k = kabsch(&pairs).unwrap();
        assert!(k.distance_over(&m, [0.0; 3], 10.0) < 1e-9);
        assert!((m.axis()[2] - 1.0).abs() < 1e-12);
    }
}
