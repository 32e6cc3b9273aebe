//! Element stiffness matrices in global axes (6 DOF per node: ux uy uz rx ry rz):
//! flat facet shells (MITC4 quad, DKT+OPT triangle) and B31-like Timoshenko beams.
//!
//! Deck types map as: S4, S4R, S4R5 → [`quad`] (MITC4 plate + QM6 membrane + Hughes–Brezzi
//! drilling + rigid-link warping correction); S3, S3R, STRI3 → [`tri`] (DKT plate + OPT
//! membrane with drilling rotations); B31 → [`beam`]. These are *not* Abaqus' own formulations: results agree
//! with them to discretisation error, not to the digit.

pub mod beam;
pub mod dkt;
pub mod quad;
pub mod spring;
pub mod tri;

use nalgebra::{Matrix3, Vector3};

/// Shell section data of one element: isotropic plane stress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellSection {
    pub young: f64,
    pub poisson: f64,
    pub thickness: f64,
    /// Abaqus `OFFSET` as a fraction of the thickness: the nodes lie at `offset·t` along the
    /// element normal from the mid-surface (honoured with rigid links).
    pub offset: f64,
}

impl ShellSection {
    pub fn shear_modulus(&self) -> f64 {
        self.young / (2.0 * (1.0 + self.poisson))
    }

    /// Plane-stress elasticity matrix times `factor`.
    pub fn plane_stress(&self, factor: f64) -> Matrix3<f64> {
        let (e, nu) = (self.young, self.poisson);
        let c = factor * e / (1.0 - nu * nu);
        Matrix3::new(c, c * nu, 0.0, c * nu, c, 0.0, 0.0, 0.0, c * (1.0 - nu) / 2.0)
    }
}

/// Relative weight of the quad's Hughes–Brezzi drilling penalty γ = α·G·t. The penalty includes
/// the incompatible modes, so it does not lock in-plane bending even at α = 1; a weak one
/// (1e-3) left the rotation about the normal nearly free, which made the thick MacNeal–Harder
/// twisted beam 30 % too flexible. 0.1 gives 0.999/1.004 there and changes in-plane bending by
/// < 0.1 %.
pub const DRILL_ALPHA_QUAD: f64 = 0.1;

/// Geometry errors of a single element (reported with the element id by the caller).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ElementError {
    #[error("degenerate element geometry ({0})")]
    Degenerate(&'static str),
    #[error("non-positive Jacobian determinant (distorted or mis-ordered element)")]
    NegativeJacobian,
    #[error("invalid section: {0}")]
    Section(String),
}

pub(crate) fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Transforms a local stiffness (per node: u v w θx θy θz in the element frame at the projected
/// mid-surface point) into global nodal DOFs. `rot` rows are the element axes e1 e2 e3; `z[i]`
/// is the height of node i above its mid-surface point (warping and offset), bridged by a
/// rigid link u_mid = u_node + θ × (−z e3).
pub(crate) fn to_global<const N: usize>(kl: &nalgebra::DMatrix<f64>, rot: &Matrix3<f64>, z: &[f64]) -> nalgebra::DMatrix<f64> {
    let n = 6 * N;
    let mut k = kl.clone();
    // K ← Wᵀ·K·W for the links, W = I but for W[6i, 6i+4] = −zᵢ and W[6i+1, 6i+3] = zᵢ (local
    // u' = u − z θy, v' = v + z θx); the columns and rows changed are never read by another node
    for (i, &zi) in z.iter().take(N).enumerate().filter(|(_, &zi)| zi != 0.0) {
        let (u, v, rx, ry) = (6 * i, 6 * i + 1, 6 * i + 3, 6 * i + 4);
        for r in 0..n {
            let (a, b) = (k[(r, u)], k[(r, v)]);
            k[(r, ry)] -= zi * a;
            k[(r, rx)] += zi * b;
        }
        for c in 0..n {
            let (a, b) = (k[(u, c)], k[(v, c)]);
            k[(ry, c)] -= zi * a;
            k[(rx, c)] += zi * b;
        }
    }
    // then every 3×3 block (translations and rotations alike) into global axes: Rᵀ·B·R
    let rt = rot.transpose();
    for bj in 0..2 * N {
        for bi in 0..2 * N {
            let b: Matrix3<f64> = k.fixed_view::<3, 3>(3 * bi, 3 * bj).into_owned();
            k.fixed_view_mut::<3, 3>(3 * bi, 3 * bj).copy_from(&(rt * b * rot));
        }
    }
    k
}

#[cfg(test)]
pub(crate) mod testutil {
    use nalgebra::DMatrix;

    /// Global DOF vector of a rigid motion u = a + ω × (x − 0), θ = ω at the given nodes.
    pub fn rigid(x: &[[f64; 3]], a: [f64; 3], w: [f64; 3]) -> nalgebra::DVector<f64> {
        let mut d = nalgebra::DVector::zeros(6 * x.len());
        for (i, p) in x.iter().enumerate() {
            let c = [w[1] * p[2] - w[2] * p[1], w[2] * p[0] - w[0] * p[2], w[0] * p[1] - w[1] * p[0]];
            for k in 0..3 {
                d[6 * i + k] = a[k] + c[k];
                d[6 * i + 3 + k] = w[k];
            }
        }
        d
    }

    pub fn assert_rigid_free(k: &DMatrix<f64>, x: &[[f64; 3]]) {
        let scale = k.amax();
        for (a, w) in [
            ([1.0, 0.0, 0.0], [0.0; 3]),
            ([0.0, 1.0, 0.0], [0.0; 3]),
            ([0.0, 0.0, 1.0], [0.0; 3]),
            ([0.0; 3], [1.0, 0.0, 0.0]),
            ([0.0; 3], [0.0, 1.0, 0.0]),
            ([0.0; 3], [0.0, 0.0, 1.0]),
        ] {
            let d = rigid(x, a, w);
            let f = k * &d;
            let size = x.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
            assert!(f.amax() < 1e-10 * scale * size, "rigid mode {a:?} {w:?} loads {}", f.amax());
        }
    }

    /// Number of eigenvalues below `tol·max` (zero-energy modes).
    pub fn zero_modes(k: &DMatrix<f64>, tol: f64) -> usize {
        let e = k.clone().symmetric_eigen();
        let m = e.eigenvalues.amax();
        e.eigenvalues.iter().filter(|&&v| v.abs() < tol * m).count()
    }
}
