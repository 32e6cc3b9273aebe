//! Linear springs: SPRINGA along the line of its two nodes, SPRING2 between a DOF of each
//! node, SPRING1 from a DOF of one node to ground (stiffness `k`, DOFs 0-based).

use super::ElementError;
use nalgebra::DMatrix;

/// What a spring couples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpringLaw {
    /// SPRINGA: axial, along x_b − x_a.
    Axial { k: f64 },
    /// SPRING2: DOF `a` of the first node to DOF `b` of the second.
    Dofs { a: u8, b: u8, k: f64 },
    /// SPRING1: DOF `a` of the node to ground.
    Ground { a: u8, k: f64 },
}

pub fn stiffness(x: &[[f64; 3]], law: SpringLaw) -> Result<DMatrix<f64>, ElementError> {
    match law {
        SpringLaw::Ground { a, k } => {
            let mut m = DMatrix::zeros(6, 6);
            m[(a as usize, a as usize)] = k;
            Ok(m)
        }
        SpringLaw::Dofs { a, b, k } => {
            let (i, j) = (a as usize, 6 + b as usize);
            let mut m = DMatrix::zeros(12, 12);
            m[(i, i)] += k;
            m[(j, j)] += k;
            m[(i, j)] -= k;
            m[(j, i)] -= k;
            Ok(m)
        }
        SpringLaw::Axial { k } => {
            let d = [x[1][0] - x[0][0], x[1][1] - x[0][1], x[1][2] - x[0][2]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if !(len > 0.0) {
                return Err(ElementError::Degenerate("SPRINGA with coincident nodes has no direction"));
            }
            let n = d.map(|v| v / len);
            let mut m = DMatrix::zeros(12, 12);
            for (r, c) in (0..3).flat_map(|r| (0..3).map(move |c| (r, c))) {
                let v = k * n[r] * n[c];
                m[(r, c)] = v;
                m[(6 + r, 6 + c)] = v;
                m[(r, 6 + c)] = -v;
                m[(6 + r, c)] = -v;
            }
            Ok(m)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axial_spring_resists_stretch_only() {
        let m = stiffness(&[[0.0; 3], [3.0, 4.0, 0.0]], SpringLaw::Axial { k: 10.0 }).unwrap();
        // stretch along the axis: force k·δ
        let mut u = nalgebra::DVector::zeros(12);
        u[6] = 0.6;
        u[7] = 0.8;
        let f = &m * &u;
        assert!((f[6] - 6.0).abs() < 1e-12 && (f[7] - 8.0).abs() < 1e-12);
        // a turn about the first node: no force
        u[6] = -0.8;
        u[7] = 0.6;
        assert!((&m * &u).norm() < 1e-12);
    }
}
