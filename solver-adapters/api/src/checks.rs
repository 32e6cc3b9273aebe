//! Checks around a solve that the solvers do not make themselves: before, every connected
//! component must be held against rigid-body motion; after, the result must honour the BCs.

use crate::{Displacements, FeModel, LoadCase, Prescribed, SolveError};
use twinmorph_geom::vec::norm;

/// Refuse a load case that leaves a rigid-body mode of some mesh component free at `coords`
/// (see [`twinmorph_fe::restraint::check_restrained`]).
pub fn check_restrained(model: &FeModel, coords: &[[f64; 3]], load: &LoadCase) -> Result<(), SolveError> {
    twinmorph_fe::restraint::check_restrained(model, coords, load).map_err(SolveError::ModelRefused)
}

/// Bounds of [`check_physics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsTolerance {
    /// Absolute tolerance on every prescribed component (model length unit).
    pub abs: f64,
    /// Extra tolerance relative to the largest prescribed value: ccx prints 7 significant
    /// digits, so a 100 mm BC is only known to ~1e-5 mm.
    pub rel: f64,
    /// max |u| must not exceed `growth` × the largest prescribed magnitude.
    pub growth: f64,
}

impl Default for PhysicsTolerance {
    fn default() -> Self {
        PhysicsTolerance { abs: 1e-5, rel: 2e-6, growth: 10.0 }
    }
}

/// How far a motion fixed on the prescribed nodes can carry the rest of the model: the
/// model's extent over the spread of those nodes (at least 1). A scan that covers the middle
/// of a part turns its unmeasured flanges about it, and their ends move by that lever.
fn lever(load: &LoadCase, coords: &[[f64; 3]]) -> f64 {
    let pts: Vec<[f64; 3]> = load.prescribed.iter().filter_map(|(i, _)| coords.get(*i as usize).copied()).collect();
    let (Some((lo, hi)), false) = (twinmorph_geom::vec::bbox(coords), pts.is_empty()) else {
        return 1.0;
    };
    let centre = pts.iter().fold([0.0; 3], |a, p| std::array::from_fn(|k| a[k] + p[k] / pts.len() as f64));
    let spread =
        (pts.iter().map(|p| twinmorph_geom::vec::norm2(twinmorph_geom::vec::sub(*p, centre))).sum::<f64>() / pts.len() as f64).sqrt();
    let extent = twinmorph_geom::vec::dist(lo, hi);
    if spread > 0.0 {
        (extent / spread).max(1.0)
    } else {
        1.0
    }
}

/// Verify a solver's displacements against the load case at `coords`: finite everywhere,
/// |u·n − d| and |u − v| within tolerance on prescribed nodes, and max |u| bounded by
/// `growth` × the largest prescribed value × the lever of the model about the prescribed
/// nodes (a near-singular system solved by SPOOLES shows up as huge displacements, not as an
/// error; a well-posed one moves a node no farther than its lever carries the BCs).
pub fn check_physics(load: &LoadCase, coords: &[[f64; 3]], u: &Displacements, tol: &PhysicsTolerance) -> Result<(), SolveError> {
    let maxp = load.max_magnitude();
    let t = tol.abs.max(tol.rel * maxp);
    if let Some(i) = u.u.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
        return Err(SolveError::PhysicsCheck(format!("non-finite displacement at node index {i}")));
    }
    let mut worst = (0.0f64, 0u32);
    for (i, p) in &load.prescribed {
        let ui = *u.u.get(*i as usize).ok_or_else(|| SolveError::PhysicsCheck(format!("no displacement for prescribed node index {i}")))?;
        let err = match p {
            Prescribed::Normal { normal, value } => {
                let l = norm(*normal);
                ((ui[0] * normal[0] + ui[1] * normal[1] + ui[2] * normal[2]) / l - value).abs()
            }
            Prescribed::Vector(v) => norm([ui[0] - v[0], ui[1] - v[1], ui[2] - v[2]]),
        };
        if err > worst.0 || err.is_nan() {
            worst = (err, *i);
        }
    }
    if worst.0 > t {
        return Err(SolveError::PhysicsCheck(format!(
            "prescribed displacement not met at node index {}: error {:.3e} > {:.1e}",
            worst.1, worst.0, t
        )));
    }
    let (umax, imax) = u.u.iter().enumerate().map(|(i, v)| (norm(*v), i)).fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
    let lever = lever(load, coords);
    let bound = tol.growth * lever * maxp.max(t);
    if umax > bound {
        return Err(SolveError::PhysicsCheck(format!(
            "max |u| = {umax:.4e} at node index {imax} exceeds {} × max prescribed {maxp:.4e} × the model's lever {lever:.2} \
             about the prescribed nodes: the system is probably (near-)singular",
            tol.growth
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Element, ElementFamily};

    /// A flat n×n grid of S4 in the xy-plane, node ids 1.., element ids 1.., dense = id - 1.
    fn plate(n: usize) -> FeModel {
        let mut m = FeModel::default();
        for j in 0..=n {
            for i in 0..=n {
                m.node_ids.push((j * (n + 1) + i + 1) as i64);
                m.coords.push([i as f64, j as f64, 0.0]);
            }
        }
        for j in 0..n {
            for i in 0..n {
                let a = (j * (n + 1) + i) as u32;
                m.elements.push(Element {
                    id: m.elements.len() as i64 + 1,
                    type_name: "S4".into(),
                    family: ElementFamily::Shell4,
                    nodes: vec![a, a + 1, a + n as u32 + 2, a + n as u32 + 1],
                    property: None,
                });
            }
        }
        m
    }

    fn normal_z(m: &FeModel) -> LoadCase {
        LoadCase {
            prescribed: (0..m.node_count() as u32).map(|i| (i, Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: 0.0 })).collect(),
        }
    }

    #[test]
    fn three_non_collinear_vector_nodes_hold_a_plate() {
        let m = plate(3);
        let lc = LoadCase { prescribed: [0u32, 3, 12].map(|i| (i, Prescribed::Vector([0.0; 3]))).to_vec() };
        check_restrained(&m, &m.coords, &lc).unwrap();
    }

    #[test]
    fn collinear_vector_nodes_leave_the_rotation_about_their_line() {
        let m = plate(3);
        let lc = LoadCase { prescribed: [0u32, 1, 3].map(|i| (i, Prescribed::Vector([0.0; 3]))).to_vec() };
        let e = check_restrained(&m, &m.coords, &lc).unwrap_err().to_string();
        assert!(e.contains("1 rigid-body mode(s) free"), "{e}");
        assert!(e.contains("rotation about axis (1.000, 0.000, 0.000)"), "{e}");
    }

    #[test]
    fn normal_only_flat_plate_has_three_in_plane_modes() {
        let m = plate(3);
        let e = check_restrained(&m, &m.coords, &normal_z(&m)).unwrap_err().to_string();
        assert!(e.contains("3 rigid-body mode(s) free"), "{e}");
        assert!(e.contains("component 1 of 1"), "{e}");
    }

    #[test]
    fn second_free_component_is_named() {
        let mut m = plate(2);
        let k = m.node_count() as u32;
        let mut extra = plate(1);
        for x in &mut extra.coords {
            x[2] = 5.0;
        }
        m.node_ids.extend(extra.node_ids.iter().map(|i| i + 100));
        m.coords.extend(extra.coords);
        for mut e in extra.elements {
            e.nodes.iter_mut().for_each(|n| *n += k);
            m.elements.push(e);
        }
        let lc = LoadCase { prescribed: [0u32, 2, 6].map(|i| (i, Prescribed::Vector([0.0; 3]))).to_vec() };
        let e = check_restrained(&m, &m.coords, &lc).unwrap_err().to_string();
        assert!(e.contains("component 2 of 2") && e.contains("node ids 101, 102"), "{e}");
        assert!(e.contains("6 rigid-body mode(s)"), "{e}");
    }

    #[test]
    fn curved_normals_hold_what_flat_ones_cannot() {
        // Nodes on a sphere with radial normals: only the three rotations stay free.
        let mut m = plate(3);
        for x in &mut m.coords {
            let (u, v) = (x[0] * 0.3, x[1] * 0.3);
            *x = [u.sin() * v.cos(), v.sin(), u.cos() * v.cos()];
        }
        let lc = LoadCase {
            prescribed: m.coords.iter().enumerate().map(|(i, &x)| (i as u32, Prescribed::Normal { normal: x, value: 0.0 })).collect(),
        };
        let e = check_restrained(&m, &m.coords, &lc).unwrap_err().to_string();
        assert!(e.contains("3 rigid-body mode(s)") && !e.contains("translation"), "{e}");
        // On a cylinder (normals in xz-plane) plus one fully fixed node: axial translation and
        // rotation about the axis are removed by that node; held.
        let mut lc2 = lc.clone();
        lc2.prescribed[0].1 = Prescribed::Vector([0.0; 3]);
        lc2.prescribed[15].1 = Prescribed::Vector([0.0; 3]);
        check_restrained(&m, &m.coords, &lc2).unwrap();
    }

    #[test]
    fn physics_check_accepts_exact_and_rejects_violations() {
        let lc = LoadCase {
            prescribed: vec![(0, Prescribed::Normal { normal: [0.0, 0.6, 0.8], value: 1.0 }), (1, Prescribed::Vector([0.5, 0.0, 0.0]))],
        };
        let tol = PhysicsTolerance::default();
        let coords = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [20.0, 0.0, 0.0]];
        let good = Displacements { u: vec![[3.0, 0.6, 0.8], [0.5, 0.0, 0.0], [1.0, 1.0, 1.0]] };
        check_physics(&lc, &coords, &good, &tol).unwrap();
        let mut bad = good.clone();
        bad.u[0][2] += 1e-4;
        assert!(check_physics(&lc, &coords, &bad, &tol).unwrap_err().to_string().contains("node index 0"));
        let mut huge = good.clone();
        huge.u[2] = [1e3, 0.0, 0.0];
        assert!(check_physics(&lc, &coords, &huge, &tol).unwrap_err().to_string().contains("singular"));
        let mut nan = good;
        nan.u[2][1] = f64::NAN;
        assert!(check_physics(&lc, &coords, &nan, &tol).unwrap_err().to_string().contains("non-finite"));
    }

    #[test]
    fn a_flange_far_from_the_prescribed_nodes_may_swing_by_its_lever() {
        // BCs on two nodes 1 mm apart; a node 100 mm away swings by 20 × the BC
        let lc = LoadCase { prescribed: vec![(0, Prescribed::Vector([0.0, 0.0, 0.1])), (1, Prescribed::Vector([0.0, 0.0, -0.1]))] };
        let coords = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [100.0, 0.0, 0.0]];
        let swing = Displacements { u: vec![[0.0, 0.0, 0.1], [0.0, 0.0, -0.1], [0.0, 0.0, -19.9]] };
        check_physics(&lc, &coords, &swing, &PhysicsTolerance::default()).unwrap();
        let garbage = Displacements { u: vec![[0.0, 0.0, 0.1], [0.0, 0.0, -0.1], [0.0, 0.0, -1e3]] };
        assert!(check_physics(&lc, &coords, &garbage, &PhysicsTolerance::default()).is_err());
    }
}
