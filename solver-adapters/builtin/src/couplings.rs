//! Couplings, rigid bodies, `*MPC` PIN and rigid connectors as dependency rows: members that
//! follow a reference node rigidly, or a reference node that follows its members' mean motion.

use crate::constraints::{add_row, Dof, RawRows};
use crate::error::BuiltinError;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use twinmorph_solver_api::{Coupling, CouplingKind, ElementFamily, FeModel, Property};

fn skew(d: [f64; 3]) -> [[f64; 3]; 3] {
    // (d ×) as a matrix: (d × θ)_k = Σ_j S[k][j] θ_j
    [[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Node `b` follows node `a` rigidly in `dofs` (0-based): u_b = u_a + θ_a × (x_b − x_a), θ_b = θ_a.
pub(crate) fn rigid_rows(
    model: &FeModel,
    raw: &mut RawRows,
    a: u32,
    b: u32,
    dofs: &[u8],
    what: &dyn Fn() -> String,
) -> Result<(), BuiltinError> {
    let d = sub(model.coords[b as usize], model.coords[a as usize]);
    // θ × d = −(d × θ)
    let s = skew(d);
    for &k in dofs {
        let row: Vec<(Dof, f64)> = if k < 3 {
            let mut r = vec![((a, k), 1.0)];
            r.extend((0..3u8).map(|j| ((a, 3 + j), -s[k as usize][j as usize])).filter(|t| t.1 != 0.0));
            r
        } else {
            vec![((a, k), 1.0)]
        };
        add_row(raw, (b, k), row, what)?;
    }
    Ok(())
}

/// Node `b`'s DOFs `dofs` equal node `a`'s.
pub(crate) fn equal_rows(raw: &mut RawRows, a: u32, b: u32, dofs: &[u8], what: &dyn Fn() -> String) -> Result<(), BuiltinError> {
    for &k in dofs {
        add_row(raw, (b, k), vec![((a, k), 1.0)], what)?;
    }
    Ok(())
}

fn zero_based(dofs: &[u8]) -> Vec<u8> {
    dofs.iter().filter(|d| (1..=6).contains(*d)).map(|d| d - 1).collect()
}

/// The rows of one `*COUPLING` or `*RIGID BODY`.
pub(crate) fn coupling_rows(model: &FeModel, c: &Coupling, raw: &mut RawRows) -> Result<(), BuiltinError> {
    let what = || format!("*COUPLING/*RIGID BODY at {}", c.location);
    let n = model.coords.len() as u32;
    if c.reference >= n || c.nodes.iter().chain(&c.pinned).any(|&m| m >= n) {
        return Err(BuiltinError::Constraint { what: what(), message: "node index out of range".into() });
    }
    let dofs = zero_based(&c.dofs);
    match c.kind {
        CouplingKind::Kinematic => {
            for &m in &c.nodes {
                rigid_rows(model, raw, c.reference, m, &dofs, &what)?;
            }
            let translations: Vec<u8> = dofs.iter().copied().filter(|&k| k < 3).collect();
            for &m in &c.pinned {
                rigid_rows(model, raw, c.reference, m, &translations, &what)?;
            }
            Ok(())
        }
        CouplingKind::Distributing => distributing_rows(model, c, &dofs, raw, &what),
    }
}

/// The reference node takes the least-squares rigid motion of its members' translations,
/// uniformly weighted: about their centroid c, minimise Σ |u_i − a − θ × (x_i − c)|², then
/// u_ref = a + θ × (x_ref − c), θ_ref = θ. A rotation the members cannot tell (about the line
/// of collinear members) is taken as zero.
fn distributing_rows(model: &FeModel, c: &Coupling, dofs: &[u8], raw: &mut RawRows, what: &dyn Fn() -> String) -> Result<(), BuiltinError> {
    let members: Vec<u32> = c.nodes.iter().chain(&c.pinned).copied().collect();
    if members.is_empty() {
        return Err(BuiltinError::Constraint { what: what(), message: "a distributing coupling without member nodes".into() });
    }
    let mut centre = [0.0; 3];
    for &m in &members {
        for k in 0..3 {
            centre[k] += model.coords[m as usize][k] / members.len() as f64;
        }
    }
    // rotation part of the normal matrix: Σ (|d|² I − d dᵀ)
    let arm = |m: u32| sub(model.coords[m as usize], centre);
    let mut inertia = Matrix3::<f64>::zeros();
    for &m in &members {
        let d = Vector3::from(arm(m));
        inertia += Matrix3::identity() * d.norm_squared() - d * d.transpose();
    }
    let eig = SymmetricEigen::new(inertia);
    let top = eig.eigenvalues.iter().fold(0.0f64, |a, &v| a.max(v));
    let inv = eig.eigenvalues.map(|v| if v > 1e-10 * top { 1.0 / v } else { 0.0 });
    let pinv = eig.eigenvectors * Matrix3::from_diagonal(&inv) * eig.eigenvectors.transpose();
    // θ = pinv · Σ d_i × u_i; a = mean u_i; u_ref = a − S(r) θ with r = x_ref − c
    let s_ref = skew(sub(model.coords[c.reference as usize], centre));
    let mut rows: Vec<Vec<(Dof, f64)>> = vec![Vec::new(); 6];
    let inv_n = 1.0 / members.len() as f64;
    for &m in &members {
        let s_m = skew(arm(m));
        // ∂θ/∂u_m = pinv · S(d_m)
        let g = pinv * Matrix3::from_fn(|r, k| s_m[r][k]);
        for k in 0..3usize {
            for r in 0..3usize {
                let turn: f64 = (0..3).map(|j| s_ref[r][j] * g[(j, k)]).sum();
                rows[r].push(((m, k as u8), f64::from(u8::from(r == k)) * inv_n - turn));
                rows[3 + r].push(((m, k as u8), g[(r, k)]));
            }
        }
    }
    for &k in dofs {
        let row = std::mem::take(&mut rows[k as usize]).into_iter().filter(|t| t.1.abs() > 1e-14).collect();
        add_row(raw, (c.reference, k), row, what)?;
    }
    Ok(())
}

/// Connector elements whose section is rigid: BEAM and WELD tie all six DOFs rigidly, JOIN the
/// translations, JOIN + ALIGN all six. Anything with free or elastic components is refused.
pub(crate) fn connector_rows(model: &FeModel, raw: &mut RawRows) -> Result<(), BuiltinError> {
    for el in model.elements.iter().filter(|e| e.family == ElementFamily::Connector) {
        let what = || format!("connector element {}", el.id);
        let types = match el.property.and_then(|p| model.properties.get(p as usize)) {
            Some(Property::Connector { types, .. }) => types,
            _ => {
                return Err(BuiltinError::Element {
                    id: el.id,
                    type_name: el.type_name.clone(),
                    message: "no *CONNECTOR SECTION covers this element".into(),
                })
            }
        };
        let &[a, b] = el.nodes.as_slice() else {
            let message = "a connector to ground (one node) is not modelled".into();
            return Err(BuiltinError::Element { id: el.id, type_name: el.type_name.clone(), message });
        };
        let mut names: Vec<&str> = types.iter().map(String::as_str).collect();
        names.sort_unstable();
        match names.as_slice() {
            ["BEAM"] | ["WELD"] => rigid_rows(model, raw, a, b, &[0, 1, 2, 3, 4, 5], &what)?,
            ["JOIN"] => equal_rows(raw, a, b, &[0, 1, 2], &what)?,
            ["ALIGN", "JOIN"] => equal_rows(raw, a, b, &[0, 1, 2, 3, 4, 5], &what)?,
            other => {
                let message = format!(
                    "connection type {} is not rigid: the built-in solver models BEAM, WELD, JOIN and JOIN + ALIGN, ccx 2.20 has no connector elements; Abaqus models it (--solver abaqus)",
                    other.join(" + ")
                );
                return Err(BuiltinError::Element { id: el.id, type_name: el.type_name.clone(), message });
            }
        }
    }
    Ok(())
}

/// Every node of a rigid element (R3D4 …) must move with a rigid body: it has no stiffness.
pub(crate) fn check_rigid_elements(model: &FeModel, raw: &RawRows) -> Result<(), BuiltinError> {
    let references: std::collections::HashSet<u32> = model.couplings.iter().map(|c| c.reference).collect();
    for el in model.elements.iter().filter(|e| e.family == ElementFamily::Rigid) {
        if let Some(&free) = el.nodes.iter().find(|&&m| !references.contains(&m) && !raw.contains_key(&(m, 0))) {
            let message = format!("node index {free} of this rigid element is in no *RIGID BODY, so nothing moves it");
            return Err(BuiltinError::Element { id: el.id, type_name: el.type_name.clone(), message });
        }
    }
    Ok(())
}
