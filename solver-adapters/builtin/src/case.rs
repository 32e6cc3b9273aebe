//! The static load case the engine solves: per-node prescribed DOFs (optionally in a rotated
//! nodal frame, for normal-only displacements) and nodal forces/moments in global axes.

use twinmorph_solver_api::{LoadCase, Prescribed};

/// Prescribed DOFs of one node. With `frame` (rows = local axes, orthonormal) the translational
/// values are components along those axes; rotations are always global.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NodeBc {
    pub frame: Option<[[f64; 3]; 3]>,
    pub fixed: [Option<f64>; 6],
}

impl NodeBc {
    /// u·n = value with the in-plane translations free.
    pub fn normal(n: [f64; 3], value: f64) -> NodeBc {
        NodeBc { frame: Some(normal_frame(n)), fixed: [Some(value), None, None, None, None, None] }
    }

    pub fn translation(u: [f64; 3]) -> NodeBc {
        NodeBc { frame: None, fixed: [Some(u[0]), Some(u[1]), Some(u[2]), None, None, None] }
    }
}

/// An orthonormal frame whose first axis is `n` (normalised by the caller or here).
pub fn normal_frame(n: [f64; 3]) -> [[f64; 3]; 3] {
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let a = [n[0] / len, n[1] / len, n[2] / len];
    // the global axis least aligned with n
    let k = (0..3).min_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs())).unwrap_or(0);
    let mut e = [0.0; 3];
    e[k] = 1.0;
    let d = a[0] * e[0] + a[1] * e[1] + a[2] * e[2];
    let b = [e[0] - d * a[0], e[1] - d * a[1], e[2] - d * a[2]];
    let bl = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    let b = [b[0] / bl, b[1] / bl, b[2] / bl];
    let c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    [a, b, c]
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct StaticCase {
    /// Dense node index → prescribed DOFs (each node at most once).
    pub bcs: Vec<(u32, NodeBc)>,
    /// Dense node index → force and moment in global axes (summed when repeated).
    pub forces: Vec<(u32, [f64; 6])>,
}

impl StaticCase {
    /// The morph load case: displacements only (paper Eq. 2 with f = 0 away from the BCs).
    pub fn from_load_case(lc: &LoadCase) -> StaticCase {
        let bcs = lc
            .prescribed
            .iter()
            .map(|&(n, p)| {
                let bc = match p {
                    Prescribed::Normal { normal, value } => NodeBc::normal(normal, value),
                    Prescribed::Vector(u) => NodeBc::translation(u),
                };
                (n, bc)
            })
            .collect();
        StaticCase { bcs, forces: Vec::new() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_frame_is_orthonormal_with_n_first() {
        for n in [[0.0, 0.0, 1.0], [1.0, 2.0, -3.0], [-1.0, 0.0, 0.0], [0.3, 0.3, 0.3]] {
            let f = normal_frame(n);
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            for k in 0..3 {
                assert!((f[0][k] - n[k] / l).abs() < 1e-15);
            }
            for i in 0..3 {
                for j in 0..3 {
                    let d: f64 = (0..3).map(|k| f[i][k] * f[j][k]).sum();
                    assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
                }
            }
            let c = &f;
            let det = c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1]) - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
                + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0]);
            assert!((det - 1.0).abs() < 1e-14);
        }
    }
}
