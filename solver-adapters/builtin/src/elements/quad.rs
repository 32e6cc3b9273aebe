//! Four-node flat shell: MITC4 plate (Dvorkin–Bathe assumed transverse shear), QM6 membrane
//! (Taylor's incompatible modes against in-plane shear locking), Hughes–Brezzi drilling penalty
//! and a rigid-link warping correction, so rigid motions are exactly strain free.

use super::{to_global, v3, ElementError, ShellSection, DRILL_ALPHA_QUAD};
use nalgebra::{DMatrix, Matrix2, Matrix3, SMatrix, Vector3};

const GP: f64 = 0.577_350_269_189_625_8;
const XI: [f64; 4] = [-1.0, 1.0, 1.0, -1.0];
const ETA: [f64; 4] = [-1.0, -1.0, 1.0, 1.0];

/// Element frame (rows e1 e2 e3), centre, local in-plane coordinates and node heights.
pub struct QuadFrame {
    pub rot: Matrix3<f64>,
    pub xy: [[f64; 2]; 4],
    pub z: [f64; 4],
}

pub fn frame(x: &[[f64; 3]; 4]) -> Result<QuadFrame, ElementError> {
    let p: Vec<Vector3<f64>> = x.iter().map(v3).collect();
    let c = (p[0] + p[1] + p[2] + p[3]) / 4.0;
    let d1 = p[1] - p[0] + p[2] - p[3];
    let d2 = p[3] - p[0] + p[2] - p[1];
    if d1.norm() == 0.0 {
        return Err(ElementError::Degenerate("zero length side"));
    }
    let e1 = d1.normalize();
    let n = e1.cross(&d2);
    if n.norm() <= 1e-12 * d1.norm() * d2.norm() {
        return Err(ElementError::Degenerate("zero area"));
    }
    let e3 = n.normalize();
    let e2 = e3.cross(&e1);
    let rot = Matrix3::from_rows(&[e1.transpose(), e2.transpose(), e3.transpose()]);
    let mut xy = [[0.0; 2]; 4];
    let mut z = [0.0; 4];
    for i in 0..4 {
        let d = p[i] - c;
        xy[i] = [d.dot(&e1), d.dot(&e2)];
        z[i] = d.dot(&e3);
    }
    Ok(QuadFrame { rot, xy, z })
}

fn shape(xi: f64, eta: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let mut n = [0.0; 4];
    let mut dxi = [0.0; 4];
    let mut deta = [0.0; 4];
    for i in 0..4 {
        n[i] = 0.25 * (1.0 + XI[i] * xi) * (1.0 + ETA[i] * eta);
        dxi[i] = 0.25 * XI[i] * (1.0 + ETA[i] * eta);
        deta[i] = 0.25 * ETA[i] * (1.0 + XI[i] * xi);
    }
    (n, dxi, deta)
}

/// J = [[x,ξ y,ξ],[x,η y,η]].
fn jacobian(xy: &[[f64; 2]; 4], dxi: &[f64; 4], deta: &[f64; 4]) -> Matrix2<f64> {
    let mut j = Matrix2::zeros();
    for i in 0..4 {
        j[(0, 0)] += dxi[i] * xy[i][0];
        j[(0, 1)] += dxi[i] * xy[i][1];
        j[(1, 0)] += deta[i] * xy[i][0];
        j[(1, 1)] += deta[i] * xy[i][1];
    }
    j
}

/// Local 24×24 stiffness (per node u v w θx θy θz) of the flat projected quad.
pub fn local_stiffness(xy: &[[f64; 2]; 4], sec: &ShellSection) -> Result<DMatrix<f64>, ElementError> {
    let t = sec.thickness;
    let cm = sec.plane_stress(t);
    let cb = sec.plane_stress(t * t * t / 12.0);
    let gs = 5.0 / 6.0 * sec.shear_modulus() * t;
    let gamma = DRILL_ALPHA_QUAD * sec.shear_modulus() * t;
    let mut k = DMatrix::<f64>::zeros(24, 24);

    let (_, dxi0, deta0) = shape(0.0, 0.0);
    let j0 = jacobian(xy, &dxi0, &deta0);
    let det0 = j0.determinant();
    let j0inv = j0.try_inverse().ok_or(ElementError::Degenerate("singular centre Jacobian"))?;

    // Covariant transverse shear rows at the tying points, over (w, θx, θy) per node.
    let tie_row = |xi: f64, eta: f64, along_xi: bool| -> SMatrix<f64, 1, 12> {
        let (n, dxi, deta) = shape(xi, eta);
        let j = jacobian(xy, &dxi, &deta);
        let (dn, xa, ya) = if along_xi { (dxi, j[(0, 0)], j[(0, 1)]) } else { (deta, j[(1, 0)], j[(1, 1)]) };
        let mut r = SMatrix::<f64, 1, 12>::zeros();
        for i in 0..4 {
            r[3 * i] = dn[i];
            r[3 * i + 1] = -n[i] * ya; // βy = −θx
            r[3 * i + 2] = n[i] * xa; // βx = θy
        }
        r
    };
    let e_a = tie_row(0.0, -1.0, true);
    let e_c = tie_row(0.0, 1.0, true);
    let e_d = tie_row(-1.0, 0.0, false);
    let e_b = tie_row(1.0, 0.0, false);

    // membrane + drilling over (u, v, θz) per node, and the 4 incompatible-mode amplitudes
    let mut kuu = SMatrix::<f64, 12, 12>::zeros();
    let mut kua = SMatrix::<f64, 12, 4>::zeros();
    let mut kaa = SMatrix::<f64, 4, 4>::zeros();
    let mut kp = SMatrix::<f64, 12, 12>::zeros();

    for &xi in &[-GP, GP] {
        for &eta in &[-GP, GP] {
            let (n, dxi, deta) = shape(xi, eta);
            let j = jacobian(xy, &dxi, &deta);
            let det = j.determinant();
            if det <= 0.0 {
                return Err(ElementError::NegativeJacobian);
            }
            let jinv = j.try_inverse().ok_or(ElementError::NegativeJacobian)?;
            let mut nx = [0.0; 4];
            let mut ny = [0.0; 4];
            for i in 0..4 {
                nx[i] = jinv[(0, 0)] * dxi[i] + jinv[(0, 1)] * deta[i];
                ny[i] = jinv[(1, 0)] * dxi[i] + jinv[(1, 1)] * deta[i];
            }
            // membrane
            let mut bm = SMatrix::<f64, 3, 12>::zeros();
            for i in 0..4 {
                bm[(0, 3 * i)] = nx[i];
                bm[(1, 3 * i + 1)] = ny[i];
                bm[(2, 3 * i)] = ny[i];
                bm[(2, 3 * i + 1)] = nx[i];
            }
            // incompatible modes (1−ξ², 1−η²) with the centre Jacobian (Taylor et al. 1976)
            let s = det0 / det;
            let p = [(-2.0 * xi, 0.0), (0.0, -2.0 * eta)];
            let mut bi = SMatrix::<f64, 3, 4>::zeros();
            // drilling row θz − ½(v,x − u,y) with the incompatible modes included, so that the
            // rotation of an in-plane bending field is matched and the penalty does not lock
            let mut gi = SMatrix::<f64, 1, 4>::zeros();
            for (m, &(pxi, peta)) in p.iter().enumerate() {
                let px = s * (j0inv[(0, 0)] * pxi + j0inv[(0, 1)] * peta);
                let py = s * (j0inv[(1, 0)] * pxi + j0inv[(1, 1)] * peta);
                bi[(0, 2 * m)] = px;
                bi[(1, 2 * m + 1)] = py;
                bi[(2, 2 * m)] = py;
                bi[(2, 2 * m + 1)] = px;
                gi[2 * m] = 0.5 * py;
                gi[2 * m + 1] = -0.5 * px;
            }
            kuu += bm.transpose() * cm * bm * det;
            kua += bm.transpose() * cm * bi * det;
            kaa += bi.transpose() * cm * bi * det;

            // bending over (w, θx, θy): βx = θy, βy = −θx
            let mut bb = SMatrix::<f64, 3, 12>::zeros();
            for i in 0..4 {
                bb[(0, 3 * i + 2)] = nx[i];
                bb[(1, 3 * i + 1)] = -ny[i];
                bb[(2, 3 * i + 1)] = -nx[i];
                bb[(2, 3 * i + 2)] = ny[i];
            }
            kp += bb.transpose() * cb * bb * det;
            // MITC4 shear
            let exi = e_a * (0.5 * (1.0 - eta)) + e_c * (0.5 * (1.0 + eta));
            let eeta = e_d * (0.5 * (1.0 - xi)) + e_b * (0.5 * (1.0 + xi));
            let mut bs = SMatrix::<f64, 2, 12>::zeros();
            for c in 0..12 {
                bs[(0, c)] = jinv[(0, 0)] * exi[c] + jinv[(0, 1)] * eeta[c];
                bs[(1, c)] = jinv[(1, 0)] * exi[c] + jinv[(1, 1)] * eeta[c];
            }
            kp += bs.transpose() * bs * (gs * det);
            let mut g = SMatrix::<f64, 1, 12>::zeros();
            for i in 0..4 {
                g[3 * i] = 0.5 * ny[i];
                g[3 * i + 1] = -0.5 * nx[i];
                g[3 * i + 2] = n[i];
            }
            kuu += g.transpose() * g * (gamma * det);
            kua += g.transpose() * gi * (gamma * det);
            kaa += gi.transpose() * gi * (gamma * det);
        }
    }
    let kaa_inv = kaa.try_inverse().ok_or(ElementError::Degenerate("incompatible modes"))?;
    let km = kuu - kua * kaa_inv * kua.transpose();
    for a in 0..4 {
        for b in 0..4 {
            for (r, rr) in [0usize, 1, 5].iter().enumerate() {
                for (c, cc) in [0usize, 1, 5].iter().enumerate() {
                    k[(6 * a + rr, 6 * b + cc)] += km[(3 * a + r, 3 * b + c)];
                }
            }
            for (r, rr) in [2usize, 3, 4].iter().enumerate() {
                for (c, cc) in [2usize, 3, 4].iter().enumerate() {
                    k[(6 * a + rr, 6 * b + cc)] += kp[(3 * a + r, 3 * b + c)];
                }
            }
        }
    }
    Ok(k)
}

/// Global 24×24 stiffness of a (possibly warped, possibly offset) quad.
pub fn stiffness(x: &[[f64; 3]; 4], sec: &ShellSection) -> Result<DMatrix<f64>, ElementError> {
    let f = frame(x)?;
    let kl = local_stiffness(&f.xy, sec)?;
    let off = sec.offset * sec.thickness;
    let z: Vec<f64> = f.z.iter().map(|zi| zi + off).collect();
    Ok(to_global::<4>(&kl, &f.rot, &z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elements::testutil::{assert_rigid_free, zero_modes};

    fn sec() -> ShellSection {
        ShellSection { young: 210e3, poisson: 0.3, thickness: 1.0, offset: 0.0 }
    }

    #[test]
    fn rigid_modes_are_free_also_when_warped_and_offset() {
        let flat = [[0.0, 0.0, 0.0], [2.0, 0.1, 0.0], [2.2, 1.5, 0.0], [-0.1, 1.2, 0.0]];
        let warped = [[0.0, 0.0, 0.0], [2.0, 0.1, 0.2], [2.2, 1.5, -0.1], [-0.1, 1.2, 0.15]];
        for x in [flat, warped] {
            let k = stiffness(&x, &sec()).unwrap();
            assert_rigid_free(&k, &x);
            assert_eq!(zero_modes(&k, 1e-12), 6, "exactly six rigid modes");
            let k = stiffness(&x, &ShellSection { offset: 0.5, ..sec() }).unwrap();
            assert_rigid_free(&k, &x);
        }
    }

    #[test]
    fn symmetric() {
        let x = [[0.0, 0.0, 0.0], [2.0, 0.1, 0.2], [2.2, 1.5, -0.1], [-0.1, 1.2, 0.15]];
        let k = stiffness(&x, &sec()).unwrap();
        assert!((&k - k.transpose()).amax() < 1e-9 * k.amax());
    }

    #[test]
    fn membrane_constant_strain_is_exact_on_distorted_quad() {
        // u = a x + b y: nodal forces must equal the boundary tractions of the constant stress.
        let xy = [[0.0, 0.0], [2.0, 0.3], [2.4, 1.7], [0.2, 1.1]];
        let k = local_stiffness(&xy, &sec()).unwrap();
        let mut d = nalgebra::DVector::zeros(24);
        for i in 0..4 {
            d[6 * i] = 1e-3 * xy[i][0];
            d[6 * i + 1] = 0.5e-3 * xy[i][1];
        }
        let f = &k * &d;
        // equilibrium: sum of forces is zero and the element is in a constant stress state,
        // so the energy equals σ:ε·A·t
        let c = sec().plane_stress(1.0);
        let eps = nalgebra::Vector3::new(1e-3, 0.5e-3, 0.0);
        let area = 0.5 * ((xy[2][0] - xy[0][0]) * (xy[3][1] - xy[1][1]) - (xy[3][0] - xy[1][0]) * (xy[2][1] - xy[0][1]));
        let energy = d.dot(&f);
        let exact = (eps.transpose() * c * eps)[0] * area;
        assert!((energy - exact).abs() < 1e-9 * exact, "{energy} vs {exact}");
    }
}
