//! Nodal forces of a solution as ccx prints them for `*NODE PRINT … RF`: the element internal
//! forces Σ K_e·u_e summed per node in global axes — the reactions at prescribed DOFs, the
//! applied loads at loaded ones and (to round-off) zero elsewhere.

use crate::assemble::checked_element_matrix;
use crate::error::BuiltinError;
use crate::prepare::prepare;
use nalgebra::DVector;
use twinmorph_solver_api::FeModel;

/// Per dense node: fx fy fz mx my mz of the elements on the nodes, for displacements `u`
/// (per dense node ux uy uz rx ry rz, global axes).
pub fn internal_forces(model: &FeModel, u: &[[f64; 6]]) -> Result<Vec<[f64; 6]>, BuiltinError> {
    if u.len() != model.coords.len() {
        return Err(BuiltinError::LoadCase(format!("{} displacement rows for {} nodes", u.len(), model.coords.len())));
    }
    let prep = prepare(model)?;
    let mut f = vec![[0.0; 6]; model.coords.len()];
    for (id, kind) in &prep.elements {
        let ke = checked_element_matrix(*id, kind, &model.coords)?;
        let nodes = kind.nodes();
        let ue = DVector::from_iterator(6 * nodes.len(), nodes.iter().flat_map(|&n| u[n as usize]));
        let fe = ke * ue;
        for (a, &n) in nodes.iter().enumerate() {
            for d in 0..6 {
                f[n as usize][d] += fe[6 * a + d];
            }
        }
    }
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{NodeBc, StaticCase};
    use crate::engine::Engine;
    use crate::meshgen::{grid, node, regular, GridSpec};

    #[test]
    fn reactions_balance_the_load_and_free_nodes_carry_none() {
        let spec = GridSpec { nx: 6, ny: 3, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
        let m = grid(&spec, |u, v| [60.0 * u, 30.0 * v, 2.0 * u * v], regular);
        let clamp: Vec<(u32, NodeBc)> = (0..=3).map(|j| (node(&spec, 0, j), NodeBc { frame: None, fixed: [Some(0.0); 6] })).collect();
        let tip = node(&spec, 6, 3);
        let case = StaticCase { bcs: clamp.clone(), forces: vec![(tip, [0.0, 1.0, 2.0, 0.0, 0.0, 0.0])] };
        let sol = Engine::new(1).solve(&m, &case).unwrap();
        let f = internal_forces(&m, &sol.u).unwrap();
        let tol = 1e-9;
        for (n, fv) in f.iter().enumerate() {
            let n = n as u32;
            if n == tip {
                assert!((fv[1] - 1.0).abs() < tol && (fv[2] - 2.0).abs() < tol, "{fv:?}");
            } else if !clamp.iter().any(|(c, _)| *c == n) {
                assert!(fv.iter().all(|v| v.abs() < tol), "node {n}: {fv:?}");
            }
        }
        // the clamp's reactions balance the tip load
        let sum: Vec<f64> = (0..3).map(|d| clamp.iter().map(|(c, _)| f[*c as usize][d]).sum()).collect();
        assert!(sum[0].abs() < tol && (sum[1] + 1.0).abs() < tol && (sum[2] + 2.0).abs() < tol, "{sum:?}");
    }
}
