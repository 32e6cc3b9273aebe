//! Linear multi-point constraints as exact eliminations: `*EQUATION`, `*MPC` BEAM/TIE and
//! `*TIE` node-to-surface become "dependent DOF = Σ c·independent DOF" rows, cascades resolved.

use crate::couplings;
use crate::error::BuiltinError;
use std::collections::{BTreeMap, HashMap};
use twinmorph_solver_api::{FeModel, Mpc, Tie};

/// A global DOF: (dense node, 0..6 = ux uy uz rx ry rz).
pub type Dof = (u32, u8);

/// Dependent DOF → its expression in independent DOFs (after cascade substitution).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dependencies {
    pub rows: HashMap<Dof, Vec<(Dof, f64)>>,
    /// Slave nodes of `*TIE`s that found no master face within the tolerance.
    pub untied: Vec<u32>,
}

impl Dependencies {
    pub fn is_dependent(&self, d: Dof) -> bool {
        self.rows.contains_key(&d)
    }
}

/// Dependent DOF → its expression, before cascades are resolved.
pub(crate) type RawRows = BTreeMap<Dof, Vec<(Dof, f64)>>;

pub(crate) fn add_row(raw: &mut RawRows, dep: Dof, terms: Vec<(Dof, f64)>, what: &dyn Fn() -> String) -> Result<(), BuiltinError> {
    if raw.contains_key(&dep) {
        return Err(BuiltinError::Constraint {
            what: what(),
            message: format!("DOF {} of node index {} is already eliminated by another constraint", dep.1 + 1, dep.0),
        });
    }
    raw.insert(dep, terms);
    Ok(())
}

/// Shape functions and distance of the closest point of a 3- or 4-node face to `p`.
pub fn project(face: &[[f64; 3]], p: [f64; 3]) -> (Vec<f64>, f64) {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let eval = |n: &[f64]| {
        let mut x = [0.0; 3];
        for (i, w) in n.iter().enumerate() {
            for k in 0..3 {
                x[k] += w * face[i][k];
            }
        }
        x
    };
    let dist = |n: &[f64]| {
        let d = sub(eval(n), p);
        dot(d, d).sqrt()
    };
    if face.len() == 3 {
        // least squares in the plane, then clamp by testing edges if outside
        let (e1, e2, r) = (sub(face[1], face[0]), sub(face[2], face[0]), sub(p, face[0]));
        let (a, b, c) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let det = a * c - b * b;
        let (s, t) = ((c * dot(r, e1) - b * dot(r, e2)) / det, (a * dot(r, e2) - b * dot(r, e1)) / det);
        if s >= 0.0 && t >= 0.0 && s + t <= 1.0 {
            let n = vec![1.0 - s - t, s, t];
            let d = dist(&n);
            return (n, d);
        }
        let mut best = (vec![1.0, 0.0, 0.0], f64::INFINITY);
        for (i, j) in [(0usize, 1usize), (1, 2), (2, 0)] {
            let e = sub(face[j], face[i]);
            let u = (dot(sub(p, face[i]), e) / dot(e, e)).clamp(0.0, 1.0);
            let mut n = vec![0.0; 3];
            n[i] = 1.0 - u;
            n[j] = u;
            let d = dist(&n);
            if d < best.1 {
                best = (n, d);
            }
        }
        return best;
    }
    // bilinear quad: Gauss–Newton on (ξ, η), clamped to the face
    let shape = |xi: f64, eta: f64| {
        vec![
            0.25 * (1.0 - xi) * (1.0 - eta),
            0.25 * (1.0 + xi) * (1.0 - eta),
            0.25 * (1.0 + xi) * (1.0 + eta),
            0.25 * (1.0 - xi) * (1.0 + eta),
        ]
    };
    let (mut xi, mut eta) = (0.0f64, 0.0f64);
    for _ in 0..30 {
        let x = eval(&shape(xi, eta));
        let r = sub(x, p);
        let gxi: [f64; 3] = std::array::from_fn(|k| {
            0.25 * (-(1.0 - eta) * face[0][k] + (1.0 - eta) * face[1][k] + (1.0 + eta) * face[2][k] - (1.0 + eta) * face[3][k])
        });
        let geta: [f64; 3] = std::array::from_fn(|k| {
            0.25 * (-(1.0 - xi) * face[0][k] - (1.0 + xi) * face[1][k] + (1.0 + xi) * face[2][k] + (1.0 - xi) * face[3][k])
        });
        let (a, b, c) = (dot(gxi, gxi), dot(gxi, geta), dot(geta, geta));
        let det = a * c - b * b;
        if det.abs() < 1e-300 {
            break;
        }
        let (f1, f2) = (dot(gxi, r), dot(geta, r));
        let dxi = (c * f1 - b * f2) / det;
        let deta = (a * f2 - b * f1) / det;
        xi = (xi - dxi).clamp(-1.0, 1.0);
        eta = (eta - deta).clamp(-1.0, 1.0);
        if dxi.abs() + deta.abs() < 1e-13 {
            break;
        }
    }
    let n = shape(xi, eta);
    let d = dist(&n);
    (n, d)
}

fn tie_rows(model: &FeModel, tie: &Tie, raw: &mut BTreeMap<Dof, Vec<(Dof, f64)>>, untied: &mut Vec<u32>) -> Result<(), BuiltinError> {
    let what = || format!("*TIE {}", tie.name);
    let xs = &model.coords;
    let n = xs.len();
    let faces: Vec<&Vec<u32>> = tie.master_faces.iter().filter(|f| f.len() == 3 || f.len() == 4).collect();
    if faces.len() != tie.master_faces.len() || faces.iter().any(|f| f.iter().any(|&i| i as usize >= n)) {
        return Err(BuiltinError::Constraint { what: what(), message: "master faces must have 3 or 4 valid nodes".into() });
    }
    let diag = |f: &Vec<u32>| {
        let (a, b) = (xs[f[0] as usize], xs[f[f.len() / 2] as usize]);
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let typical = faces.iter().map(|f| diag(f)).sum::<f64>() / faces.len().max(1) as f64;
    // Abaqus' default position tolerance: 5 % of the typical master facet diagonal
    let tol = tie.position_tolerance.unwrap_or(0.05 * typical);
    let master_nodes: std::collections::HashSet<u32> = faces.iter().flat_map(|f| f.iter().copied()).collect();
    for &s in &tie.slave_nodes {
        if s as usize >= n {
            return Err(BuiltinError::Constraint { what: what(), message: format!("slave node index {s} out of range") });
        }
        if master_nodes.contains(&s) {
            continue;
        }
        let p = xs[s as usize];
        let mut best: Option<(usize, Vec<f64>, f64)> = None;
        for (fi, f) in faces.iter().enumerate() {
            let pts: Vec<[f64; 3]> = f.iter().map(|&i| xs[i as usize]).collect();
            // cheap reject by bounding box
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for q in &pts {
                for k in 0..3 {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
            if (0..3).any(|k| p[k] < lo[k] - tol || p[k] > hi[k] + tol) {
                continue;
            }
            let (w, d) = project(&pts, p);
            if d <= tol && best.as_ref().is_none_or(|b| d < b.2) {
                best = Some((fi, w, d));
            }
        }
        match best {
            None => untied.push(s),
            Some((fi, w, _)) => {
                let dofs = if tie.no_rotation { 3u8 } else { 6 };
                for dof in 0..dofs {
                    let terms = faces[fi].iter().zip(&w).filter(|(_, &c)| c != 0.0).map(|(&m, &c)| ((m, dof), c)).collect();
                    add_row(raw, (s, dof), terms, &what)?;
                }
            }
        }
    }
    Ok(())
}

/// Builds the dependency rows of all constraints of the model (current coordinates).
pub fn build(model: &FeModel) -> Result<Dependencies, BuiltinError> {
    let n = model.coords.len() as u32;
    let mut raw: BTreeMap<Dof, Vec<(Dof, f64)>> = BTreeMap::new();
    for (k, eq) in model.equations.iter().enumerate() {
        let what = || format!("*EQUATION #{}", k + 1);
        let mut terms: Vec<(Dof, f64)> = Vec::new();
        for &(node, dof, c) in &eq.terms {
            if node >= n || !(1..=6).contains(&dof) {
                return Err(BuiltinError::Constraint { what: what(), message: format!("invalid term (node index {node}, DOF {dof})") });
            }
            let d = (node, dof - 1);
            match terms.iter_mut().find(|t| t.0 == d) {
                Some(t) => t.1 += c,
                None => terms.push((d, c)),
            }
        }
        terms.retain(|t| t.1 != 0.0);
        // the first term is the eliminated one (ccx/Abaqus convention); fall back to the next
        let pos = terms.iter().position(|t| !raw.contains_key(&t.0));
        let Some(pos) = pos else {
            return Err(BuiltinError::Constraint {
                what: what(),
                message: "all its DOFs are already eliminated or it has no non-zero term".into(),
            });
        };
        let (dep, c0) = terms.remove(pos);
        let row = terms.into_iter().map(|(d, c)| (d, -c / c0)).collect();
        add_row(&mut raw, dep, row, &what)?;
    }
    for (k, m) in model.mpcs.iter().enumerate() {
        let what = || format!("*MPC #{}", k + 1);
        match m {
            Mpc::Beam { nodes: [a, b] } | Mpc::Pin { nodes: [a, b] } => {
                if *a >= n || *b >= n {
                    return Err(BuiltinError::Constraint { what: what(), message: "node index out of range".into() });
                }
                if matches!(m, Mpc::Pin { .. }) {
                    couplings::equal_rows(&mut raw, *a, *b, &[0, 1, 2], &what)?;
                } else {
                    couplings::rigid_rows(model, &mut raw, *a, *b, &[0, 1, 2, 3, 4, 5], &what)?;
                }
            }
            Mpc::Tie { nodes } => {
                if nodes.iter().any(|&i| i >= n) {
                    return Err(BuiltinError::Constraint { what: what(), message: "node index out of range".into() });
                }
                if let Some((&first, rest)) = nodes.split_first() {
                    for &s in rest.iter().filter(|&&s| s != first) {
                        for k in 0..6u8 {
                            add_row(&mut raw, (s, k), vec![((first, k), 1.0)], &what)?;
                        }
                    }
                }
            }
            Mpc::Other { kind, .. } => {
                return Err(BuiltinError::Unsupported { what: format!("*MPC type {kind}") });
            }
        }
    }
    for c in &model.couplings {
        couplings::coupling_rows(model, c, &mut raw)?;
    }
    couplings::connector_rows(model, &mut raw)?;
    couplings::check_rigid_elements(model, &raw)?;
    let mut untied = Vec::new();
    for t in &model.ties {
        tie_rows(model, t, &mut raw, &mut untied)?;
    }
    // cascade: substitute dependent DOFs on right-hand sides until none remain
    let mut rows: HashMap<Dof, Vec<(Dof, f64)>> = HashMap::with_capacity(raw.len());
    let keys: Vec<Dof> = raw.keys().copied().collect();
    for dep in keys {
        let mut expr: BTreeMap<Dof, f64> = BTreeMap::new();
        let mut stack: Vec<(Dof, f64, usize)> = raw[&dep].iter().map(|&(d, c)| (d, c, 0)).collect();
        while let Some((d, c, depth)) = stack.pop() {
            if d == dep || depth > 64 {
                return Err(BuiltinError::Constraint {
                    what: format!("DOF {} of node index {}", dep.1 + 1, dep.0),
                    message: "circular constraint chain".into(),
                });
            }
            match raw.get(&d) {
                Some(sub) => stack.extend(sub.iter().map(|&(d2, c2)| (d2, c * c2, depth + 1))),
                None => *expr.entry(d).or_insert(0.0) += c,
            }
        }
        rows.insert(dep, expr.into_iter().filter(|t| t.1 != 0.0).collect());
    }
    Ok(Dependencies { rows, untied })
}

#[cfg(test)]
mod tests {
    use super::*;
    use twinmorph_solver_api::LinearConstraint;

    #[test]
    fn cascades_resolve_and_cycles_are_refused() {
        let mut m = FeModel { coords: vec![[0.0; 3]; 3], node_ids: vec![1, 2, 3], ..Default::default() };
        m.equations = vec![
            LinearConstraint { terms: vec![(0, 1, 1.0), (1, 1, -2.0)] }, // u0 = 2 u1
            LinearConstraint { terms: vec![(1, 1, 1.0), (2, 3, -0.5)] }, // u1 = 0.5 w2
        ];
        let d = build(&m).unwrap();
        assert_eq!(d.rows[&(0, 0)], vec![((2, 2), 1.0)]);
        m.equations.push(LinearConstraint { terms: vec![(2, 3, 1.0), (0, 1, -1.0)] });
        // third equation's first DOF is free, so it closes a cycle
        assert!(build(&m).is_err());
    }

    #[test]
    fn projection_on_quad_and_triangle() {
        let q = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let (w, d) = project(&q, [1.5, 0.25, 0.1]);
        assert!((d - 0.1).abs() < 1e-12);
        let x: f64 = w.iter().zip(&q).map(|(w, p)| w * p[0]).sum();
        assert!((x - 1.5).abs() < 1e-12);
        let (w, d) = project(&q[..3], [3.0, 0.0, 0.0]);
        assert!((d - 1.0).abs() < 1e-12 && (w[1] - 1.0).abs() < 1e-12);
    }
}
