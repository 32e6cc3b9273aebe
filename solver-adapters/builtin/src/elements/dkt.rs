//! Discrete Kirchhoff Triangle plate bending (Batoz, Bathe & Ho 1980, explicit form of
//! Batoz 1982): curvatures from the rotations βx = θy, βy = −θx, DOFs (w, θx, θy) per node.

use nalgebra::{Matrix3, SMatrix};

/// Curvature operator κ = B·[w1 θx1 θy1 … w3 θx3 θy3] at area coordinates (ξ, η), for local
/// node coordinates `xy` (counter-clockwise). κ = [βx,x, βy,y, βx,y + βy,x].
pub fn b_matrix(xy: &[[f64; 2]; 3], xi: f64, eta: f64) -> SMatrix<f64, 3, 9> {
    let x = |i: usize, j: usize| xy[i][0] - xy[j][0];
    let y = |i: usize, j: usize| xy[i][1] - xy[j][1];
    // edges k = 4, 5, 6 ↔ (2,3), (3,1), (1,2) (0-based (1,2), (2,0), (0,1))
    let edges = [(1usize, 2usize), (2, 0), (0, 1)];
    let mut p = [0.0; 3];
    let mut q = [0.0; 3];
    let mut r = [0.0; 3];
    let mut t = [0.0; 3];
    for (k, &(i, j)) in edges.iter().enumerate() {
        let (xij, yij) = (x(i, j), y(i, j));
        let l2 = xij * xij + yij * yij;
        p[k] = -6.0 * xij / l2;
        t[k] = -6.0 * yij / l2;
        q[k] = 3.0 * xij * yij / l2;
        r[k] = 3.0 * yij * yij / l2;
    }
    let (p4, p5, p6) = (p[0], p[1], p[2]);
    let (q4, q5, q6) = (q[0], q[1], q[2]);
    let (r4, r5, r6) = (r[0], r[1], r[2]);
    let (t4, t5, t6) = (t[0], t[1], t[2]);
    let (a, b) = (1.0 - 2.0 * xi, 1.0 - 2.0 * eta);
    let hx_xi = [
        p6 * a + (p5 - p6) * eta,
        q6 * a - (q5 + q6) * eta,
        -4.0 + 6.0 * (xi + eta) + r6 * a - eta * (r5 + r6),
        -p6 * a + eta * (p4 + p6),
        q6 * a - eta * (q6 - q4),
        -2.0 + 6.0 * xi + r6 * a + eta * (r4 - r6),
        -eta * (p5 + p4),
        eta * (q4 - q5),
        -eta * (r5 - r4),
    ];
    let hy_xi = [
        t6 * a + eta * (t5 - t6),
        1.0 + r6 * a - eta * (r5 + r6),
        -q6 * a + eta * (q5 + q6),
        -t6 * a + eta * (t4 + t6),
        -1.0 + r6 * a + eta * (r4 - r6),
        -q6 * a - eta * (q4 - q6),
        -eta * (t4 + t5),
        eta * (r4 - r5),
        -eta * (q4 - q5),
    ];
    let hx_eta = [
        -p5 * b - xi * (p6 - p5),
        q5 * b - xi * (q5 + q6),
        -4.0 + 6.0 * (xi + eta) + r5 * b - xi * (r5 + r6),
        xi * (p4 + p6),
        xi * (q4 - q6),
        -xi * (r6 - r4),
        p5 * b - xi * (p4 + p5),
        q5 * b + xi * (q4 - q5),
        -2.0 + 6.0 * eta + r5 * b + xi * (r4 - r5),
    ];
    let hy_eta = [
        -t5 * b - xi * (t6 - t5),
        1.0 + r5 * b - xi * (r5 + r6),
        -q5 * b + xi * (q5 + q6),
        xi * (t4 + t6),
        xi * (r4 - r6),
        -xi * (q4 - q6),
        t5 * b - xi * (t4 + t5),
        -1.0 + r5 * b + xi * (r4 - r5),
        -q5 * b - xi * (q4 - q5),
    ];
    let (x31, x12, y31, y12) = (x(2, 0), x(0, 1), y(2, 0), y(0, 1));
    let two_a = x31 * y12 - x12 * y31;
    let mut bm = SMatrix::<f64, 3, 9>::zeros();
    for c in 0..9 {
        bm[(0, c)] = (y31 * hx_xi[c] + y12 * hx_eta[c]) / two_a;
        bm[(1, c)] = (-x31 * hy_xi[c] - x12 * hy_eta[c]) / two_a;
        bm[(2, c)] = (-x31 * hx_xi[c] - x12 * hx_eta[c] + y31 * hy_xi[c] + y12 * hy_eta[c]) / two_a;
    }
    bm
}

/// 9×9 DKT stiffness ∫BᵀDB dA (3-point rule, exact for the linear B).
pub fn stiffness(xy: &[[f64; 2]; 3], d: &Matrix3<f64>) -> SMatrix<f64, 9, 9> {
    let area = 0.5 * ((xy[1][0] - xy[0][0]) * (xy[2][1] - xy[0][1]) - (xy[2][0] - xy[0][0]) * (xy[1][1] - xy[0][1]));
    let mut k = SMatrix::<f64, 9, 9>::zeros();
    for (xi, eta) in [(1.0 / 6.0, 1.0 / 6.0), (2.0 / 3.0, 1.0 / 6.0), (1.0 / 6.0, 2.0 / 3.0)] {
        let b = b_matrix(xy, xi, eta);
        k += b.transpose() * d * b * (area / 3.0);
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    /// DKT reproduces any quadratic w exactly: κ = [−w,xx, −w,yy, −2w,xy] everywhere.
    #[test]
    fn quadratic_fields_give_exact_constant_curvature() {
        let xy = [[0.3, -0.2], [2.1, 0.4], [0.9, 1.7]];
        // w = a x² + b xy + c y²; θx = w,y, θy = −w,x
        for (a, b, c) in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.3, -0.7, 1.1)] {
            let mut d = SMatrix::<f64, 9, 1>::zeros();
            for i in 0..3 {
                let (x, y) = (xy[i][0], xy[i][1]);
                d[3 * i] = a * x * x + b * x * y + c * y * y;
                d[3 * i + 1] = b * x + 2.0 * c * y;
                d[3 * i + 2] = -(2.0 * a * x + b * y);
            }
            for (xi, eta) in [(0.2, 0.3), (0.0, 0.0), (1.0, 0.0), (0.1, 0.8), (0.33, 0.33)] {
                let k = b_matrix(&xy, xi, eta) * d;
                let want = [-2.0 * a, -2.0 * c, -2.0 * b];
                for m in 0..3 {
                    assert!((k[m] - want[m]).abs() < 1e-12, "{a} {b} {c} at ({xi},{eta}): {k:?}");
                }
            }
        }
    }

    #[test]
    fn three_rigid_modes_only() {
        let xy = [[0.0, 0.0], [2.0, 0.1], [0.7, 1.3]];
        let k = stiffness(&xy, &Matrix3::identity());
        let dk = nalgebra::DMatrix::from_column_slice(9, 9, k.as_slice());
        assert_eq!(crate::elements::testutil::zero_modes(&dk, 1e-10), 3);
    }
}
