//! Is every mesh component held against rigid-body motion by a load case? Normal BCs count as
//! far as they restrain; ccx solves a mechanism silently and returns garbage.

use crate::{FeModel, LoadCase, Prescribed};
use nalgebra::{Matrix6, SymmetricEigen, Vector6};
use twinmorph_geom::vec::{cross, norm};

/// Relative eigenvalue below which a rigid-body mode of a component counts as free.
const FREE_MODE_REL: f64 = 1e-10;

/// Refuse a load case that leaves a rigid-body mode of some mesh component free.
///
/// A rigid motion of a component is u(x) = t + ω × x. Each full-vector node constrains
/// eᵢ·u (3 rows), each normal node n·u (1 row, [n, x × n]); the component is held iff these
/// rows have rank 6. Three non-collinear vector nodes always suffice; normal constraints
/// count as far as they really restrain (all-parallel normals of a flat patch leave the
/// in-plane modes free). ccx solves such mechanisms silently and returns garbage, so this
/// runs before every external solve.
/// `coords`: the positions the modes are measured at (one per model node). Components without elements (reference or dummy
/// nodes) are skipped. Internal mechanisms (hinges between patches) are not detected.
pub fn check_restrained(model: &FeModel, coords: &[[f64; 3]], load: &LoadCase) -> Result<(), String> {
    let n = model.node_count();
    let mut prescribed: Vec<Option<Prescribed>> = vec![None; n];
    for (i, p) in &load.prescribed {
        let slot = prescribed.get_mut(*i as usize).ok_or_else(|| format!("load case names node index {i}, model has {n} nodes"))?;
        *slot = Some(*p);
    }
    let in_element = model.nodes_in_elements();
    let held_rotations = held_rotations(model, &prescribed);
    let comps = model.components();
    let total = comps.len();
    let mut problems = Vec::new();
    for (ci, comp) in comps.iter().enumerate() {
        if !comp.iter().any(|&k| in_element[k as usize]) {
            continue;
        }
        let free = free_rigid_modes(coords, comp, &prescribed, &held_rotations);
        if !free.is_empty() {
            let ids: Vec<String> = comp.iter().take(5).map(|&k| model.node_ids[k as usize].to_string()).collect();
            problems.push(format!(
                "mesh component {} of {total} ({} nodes, node ids {}{}) is not held: {} rigid-body \
                 mode(s) free ({}); prescribe full vectors on at least 3 non-collinear nodes of it",
                ci + 1,
                comp.len(),
                ids.join(", "),
                if comp.len() > 5 { ", …" } else { "" },
                free.len(),
                free.join("; ")
            ));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("\n"))
    }
}

/// How firmly a load case holds one component's rigid motions: the 6×6 Gram matrix of its
/// constraint rows over u(x) = t + ω × x̂, with x̂ = (x − centroid) / scale.
pub struct RigidModeGram {
    pub gram: Matrix6<f64>,
    pub centroid: [f64; 3],
    pub scale: f64,
}

impl RigidModeGram {
    /// The motion of mode `v` (t = v[0..3], ω = v[3..6]) at `x`.
    pub fn motion_at(&self, v: &[f64; 6], x: [f64; 3]) -> [f64; 3] {
        let xh = [(x[0] - self.centroid[0]) / self.scale, (x[1] - self.centroid[1]) / self.scale, (x[2] - self.centroid[2]) / self.scale];
        let r = cross([v[3], v[4], v[5]], xh);
        [v[0] + r[0], v[1] + r[1], v[2] + r[2]]
    }

    /// The least-held mode: its eigenvalue over the largest one, and the mode (t, ω).
    pub fn weakest(&self) -> (f64, [f64; 6]) {
        let eig = SymmetricEigen::new(self.gram);
        let lmax = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let k = eig.eigenvalues.imin();
        let v = eig.eigenvectors.column(k);
        let ratio = if lmax > 0.0 { eig.eigenvalues[k] / lmax } else { 0.0 };
        (ratio, [v[0], v[1], v[2], v[3], v[4], v[5]])
    }
}

/// The Gram matrix of the rows `prescribed` puts on `comp` (sorted node indices).
pub fn rigid_mode_gram(
    coords: &[[f64; 3]],
    comp: &[u32],
    prescribed: &[Option<Prescribed>],
    held_rotations: &[(u32, usize)],
) -> RigidModeGram {
    let m = comp.len() as f64;
    let mut c = [0.0; 3];
    for &k in comp {
        for (cd, xd) in c.iter_mut().zip(coords[k as usize]) {
            *cd += xd / m;
        }
    }
    let scale = comp
        .iter()
        .map(|&k| {
            let x = coords[k as usize];
            norm([x[0] - c[0], x[1] - c[1], x[2] - c[2]])
        })
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let mut g = Matrix6::<f64>::zeros();
    let mut add_row = |dir: [f64; 3], x: [f64; 3]| {
        let r = cross(x, dir);
        let row = Vector6::new(dir[0], dir[1], dir[2], r[0], r[1], r[2]);
        g += row * row.transpose();
    };
    for &k in comp {
        let Some(p) = prescribed[k as usize] else { continue };
        let x0 = coords[k as usize];
        let x = [(x0[0] - c[0]) / scale, (x0[1] - c[1]) / scale, (x0[2] - c[2]) / scale];
        match p {
            Prescribed::Vector(_) => {
                for e in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
                    add_row(e, x);
                }
            }
            Prescribed::Normal { normal, .. } => {
                let l = norm(normal);
                if l > 0.0 && l.is_finite() {
                    add_row([normal[0] / l, normal[1] / l, normal[2] / l], x);
                }
            }
        }
    }
    for &(k, axis) in held_rotations {
        if comp.binary_search(&k).is_ok() {
            // a held rotation holds ω·eₐ of the whole rigid motion
            g[(3 + axis, 3 + axis)] += 1.0;
        }
    }
    RigidModeGram { gram: g, centroid: c, scale }
}

/// Descriptions of the free rigid modes of one component (empty when held).
fn free_rigid_modes(coords: &[[f64; 3]], comp: &[u32], prescribed: &[Option<Prescribed>], held_rotations: &[(u32, usize)]) -> Vec<String> {
    let g = rigid_mode_gram(coords, comp, prescribed, held_rotations).gram;
    let eig = SymmetricEigen::new(g);
    let lmax = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let mut out = Vec::new();
    for (i, &l) in eig.eigenvalues.iter().enumerate() {
        if lmax > 0.0 && l > FREE_MODE_REL * lmax {
            continue;
        }
        let v = eig.eigenvectors.column(i);
        let t = [v[0], v[1], v[2]];
        let w = [v[3], v[4], v[5]];
        // Unit direction, sign fixed so that its largest component is positive.
        let fmt = |a: [f64; 3]| {
            let big = a.iter().cloned().fold(0.0f64, |m, c| if c.abs() > m.abs() { c } else { m });
            let l = norm(a).max(f64::MIN_POSITIVE) * if big < 0.0 { -1.0 } else { 1.0 };
            let c = |x: f64| if (x / l).abs() < 5e-4 { 0.0 } else { x / l };
            format!("({:.3}, {:.3}, {:.3})", c(a[0]), c(a[1]), c(a[2]))
        };
        if norm(w) < 1e-6 {
            out.push(format!("translation along {}", fmt(t)));
        } else {
            out.push(format!("rotation about axis {}", fmt(w)));
        }
    }
    out
}

/// Rotation DOFs carried by another node's translations (a `ROT NODE`: equations
/// θₐ(reference) = u_b(rotation node)), as (reference, axis 0..3, rotation node).
pub fn rotation_links(model: &FeModel) -> Vec<(u32, usize, u32)> {
    model
        .equations
        .iter()
        .filter_map(|eq| {
            let [(p, dp, _), (q, dq, _)] = eq.terms.as_slice() else { return None };
            let ((a, da), (b, db)) = if *dp >= 4 { ((*p, *dp), (*q, *dq)) } else { ((*q, *dq), (*p, *dp)) };
            (matches!(da, 4..=6) && da - 3 == db).then_some((a, (da - 4) as usize, b))
        })
        .collect()
}

/// Rotations held because the node carrying them is prescribed in full.
pub fn held_rotations(model: &FeModel, prescribed: &[Option<Prescribed>]) -> Vec<(u32, usize)> {
    rotation_links(model)
        .into_iter()
        .filter(|&(_, _, b)| matches!(prescribed.get(b as usize), Some(Some(Prescribed::Vector(_)))))
        .map(|(a, axis, _)| (a, axis))
        .collect()
}
