//! Three-node flat shell: DKT plate + Felippa's OPT membrane (ANDES, with corner drilling
//! rotations); rigid motions are strain free and there are no spurious modes.

use super::{dkt, to_global, v3, ElementError, ShellSection};
use nalgebra::{DMatrix, Matrix3, SMatrix};

pub struct TriFrame {
    pub rot: Matrix3<f64>,
    pub xy: [[f64; 2]; 3],
}

pub fn frame(x: &[[f64; 3]; 3]) -> Result<TriFrame, ElementError> {
    let p = [v3(&x[0]), v3(&x[1]), v3(&x[2])];
    let a = p[1] - p[0];
    let b = p[2] - p[0];
    let n = a.cross(&b);
    if a.norm() == 0.0 || n.norm() <= 1e-12 * a.norm() * b.norm() {
        return Err(ElementError::Degenerate("zero area"));
    }
    let e1 = a.normalize();
    let e3 = n.normalize();
    let e2 = e3.cross(&e1);
    let rot = Matrix3::from_rows(&[e1.transpose(), e2.transpose(), e3.transpose()]);
    let c = (p[0] + p[1] + p[2]) / 3.0;
    let mut xy = [[0.0; 2]; 3];
    for i in 0..3 {
        let d = p[i] - c;
        xy[i] = [d.dot(&e1), d.dot(&e2)];
    }
    Ok(TriFrame { rot, xy })
}

/// Felippa's optimal ANDES membrane triangle OPT (CMAME 192 (2003) 2125), DOFs (u, v, θz) per
/// node: basic stiffness with α_b = 3/2 plus the higher-order stiffness of the deviatoric corner
/// rotations, β0 = max(½(1 − 4ν²), 0.01), β1..β9 = 1, 2, 1, 0, 1, −1, −1, −1, −2.
pub fn membrane_opt(xy: &[[f64; 2]; 3], sec: &ShellSection) -> SMatrix<f64, 9, 9> {
    let (x, y) = ([xy[0][0], xy[1][0], xy[2][0]], [xy[0][1], xy[1][1], xy[2][1]]);
    let xd = |i: usize, j: usize| x[i - 1] - x[j - 1];
    let yd = |i: usize, j: usize| y[i - 1] - y[j - 1];
    let area = 0.5 * (xd(2, 1) * yd(3, 1) - xd(3, 1) * yd(2, 1));
    let h = sec.thickness;
    let e = sec.plane_stress(1.0);
    let ab = 1.5;
    let (x12, x21, x13, x31, x23, x32) = (xd(1, 2), xd(2, 1), xd(1, 3), xd(3, 1), xd(2, 3), xd(3, 2));
    let (y12, y21, y13, y31, y23, y32) = (yd(1, 2), yd(2, 1), yd(1, 3), yd(3, 1), yd(2, 3), yd(3, 2));
    #[rustfmt::skip]
    let l = SMatrix::<f64, 9, 3>::from_row_slice(&[
        y23, 0.0, x32,
        0.0, x32, y23,
        ab / 6.0 * y23 * (y13 - y21), ab / 6.0 * x32 * (x31 - x12), ab / 3.0 * (x31 * y13 - x12 * y21),
        y31, 0.0, x13,
        0.0, x13, y31,
        ab / 6.0 * y31 * (y21 - y32), ab / 6.0 * x13 * (x12 - x23), ab / 3.0 * (x12 * y21 - x23 * y32),
        y12, 0.0, x21,
        0.0, x21, y12,
        ab / 6.0 * y12 * (y32 - y13), ab / 6.0 * x21 * (x23 - x31), ab / 3.0 * (x23 * y32 - x31 * y13),
    ]) * (h / 2.0);
    let v = area * h;
    let kb = l * e * l.transpose() / v;
    let (l21, l32, l13) = (x21 * x21 + y21 * y21, x32 * x32 + y32 * y32, x13 * x13 + y13 * y13);
    // natural-strain to Cartesian-strain transformation
    #[rustfmt::skip]
    let te = nalgebra::Matrix3::new(
        y23 * y13 * l21, y31 * y21 * l32, y12 * y32 * l13,
        x23 * x13 * l21, x31 * x21 * l32, x12 * x32 * l13,
        (y23 * x31 + x32 * y13) * l21, (y31 * x12 + x13 * y21) * l32, (y12 * x23 + x21 * y32) * l13,
    ) / (4.0 * area * area);
    let enat = te.transpose() * e * te;
    let b = [1.0, 2.0, 1.0, 0.0, 1.0, -1.0, -1.0, -1.0, -2.0];
    let q = |p: [usize; 9]| {
        #[rustfmt::skip]
        let m = nalgebra::Matrix3::new(
            b[p[0]] / l21, b[p[1]] / l21, b[p[2]] / l21,
            b[p[3]] / l32, b[p[4]] / l32, b[p[5]] / l32,
            b[p[6]] / l13, b[p[7]] / l13, b[p[8]] / l13,
        );
        m * (2.0 * area / 3.0)
    };
    let q1 = q([0, 1, 2, 3, 4, 5, 6, 7, 8]);
    let q2 = q([8, 6, 7, 2, 0, 1, 5, 3, 4]);
    let q3 = q([4, 5, 3, 7, 8, 6, 1, 2, 0]);
    let (q4, q5, q6) = ((q1 + q2) / 2.0, (q2 + q3) / 2.0, (q3 + q1) / 2.0);
    let nu = sec.poisson;
    let beta0 = (0.5 * (1.0 - 4.0 * nu * nu)).max(0.01);
    let kr = (q4.transpose() * enat * q4 + q5.transpose() * enat * q5 + q6.transpose() * enat * q6) * (0.75 * beta0 * v);
    // deviatoric corner rotations θ_i − θ0 (θ0: rotation of the constant-strain field)
    let a4 = 4.0 * area;
    #[rustfmt::skip]
    let ttu = SMatrix::<f64, 3, 9>::from_row_slice(&[
        x32, y32, a4, x13, y13, 0.0, x21, y21, 0.0,
        x32, y32, 0.0, x13, y13, a4, x21, y21, 0.0,
        x32, y32, 0.0, x13, y13, 0.0, x21, y21, a4,
    ]) / a4;
    kb + ttu.transpose() * kr * ttu
}

pub fn local_stiffness(xy: &[[f64; 2]; 3], sec: &ShellSection) -> Result<DMatrix<f64>, ElementError> {
    let two_a = (xy[1][0] - xy[0][0]) * (xy[2][1] - xy[0][1]) - (xy[2][0] - xy[0][0]) * (xy[1][1] - xy[0][1]);
    if two_a <= 0.0 {
        return Err(ElementError::NegativeJacobian);
    }
    let t = sec.thickness;
    let km = membrane_opt(xy, sec);
    let kb = dkt::stiffness(xy, &sec.plane_stress(t * t * t / 12.0));
    let mut k = DMatrix::<f64>::zeros(18, 18);
    let mdof = [0usize, 1, 5];
    let bdof = [2usize, 3, 4];
    for a in 0..3 {
        for b in 0..3 {
            for r in 0..3 {
                for c in 0..3 {
                    k[(6 * a + mdof[r], 6 * b + mdof[c])] += km[(3 * a + r, 3 * b + c)];
                    k[(6 * a + bdof[r], 6 * b + bdof[c])] += kb[(3 * a + r, 3 * b + c)];
                }
            }
        }
    }
    Ok(k)
}

/// Global 18×18 stiffness of a flat (optionally offset) triangle.
pub fn stiffness(x: &[[f64; 3]; 3], sec: &ShellSection) -> Result<DMatrix<f64>, ElementError> {
    let f = frame(x)?;
    let kl = local_stiffness(&f.xy, sec)?;
    let off = sec.offset * sec.thickness;
    Ok(to_global::<3>(&kl, &f.rot, &[off; 3]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elements::testutil::{assert_rigid_free, zero_modes};

    fn sec() -> ShellSection {
        ShellSection { young: 210e3, poisson: 0.3, thickness: 1.0, offset: 0.0 }
    }

    #[test]
    fn rigid_modes_free_and_no_spurious_modes() {
        let x = [[0.0, 0.0, 0.0], [2.0, 0.3, 0.5], [0.4, 1.6, -0.2]];
        let k = stiffness(&x, &sec()).unwrap();
        assert_rigid_free(&k, &x);
        assert_eq!(zero_modes(&k, 1e-11), 6);
        assert!((&k - k.transpose()).amax() < 1e-9 * k.amax());
        let k = stiffness(&x, &ShellSection { offset: -0.5, ..sec() }).unwrap();
        assert_rigid_free(&k, &x);
    }

    #[test]
    fn membrane_constant_strain_energy() {
        let xy = [[0.0, 0.0], [2.0, 0.3], [0.4, 1.6]];
        let km = membrane_opt(&xy, &sec());
        let mut d = SMatrix::<f64, 9, 1>::zeros();
        let (a, b, c) = (1e-3, -4e-4, 6e-4); // u = a x + c y, v = b y
        for i in 0..3 {
            d[3 * i] = a * xy[i][0] + c * xy[i][1];
            d[3 * i + 1] = b * xy[i][1];
            d[3 * i + 2] = -0.5 * c; // ω = ½(v,x − u,y)
        }
        let eps = nalgebra::Vector3::new(a, b, c);
        let area = 0.5 * (2.0 * 1.6 - 0.4 * 0.3);
        let exact = (eps.transpose() * sec().plane_stress(1.0) * eps)[0] * area;
        let e = (d.transpose() * km * d)[0];
        assert!((e - exact).abs() < 1e-9 * exact, "{e} vs {exact}");
    }
}
