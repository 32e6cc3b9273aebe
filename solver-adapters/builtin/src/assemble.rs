//! Parallel assembly of the reduced stiffness into the fixed pattern: element matrices in
//! global DOFs, expanded through nodal frames and constraint eliminations (u = T·q), then the
//! prescribed DOFs are eliminated in place (row/column zeroed, values moved to the RHS).

use crate::constraints::Dependencies;
use crate::elements::{beam, quad, spring, tri, ElementError};
use crate::error::BuiltinError;
use crate::layout::Layout;
use crate::prepare::ElemKind;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Per-node translational frames (rows = local axes) for nodes prescribed in a rotated frame.
pub type Frames = Vec<Option<[[f64; 3]; 3]>>;

/// Global DOF (node, 0..6) → reduced DOFs with coefficients, appended to `out`.
pub fn expand(layout: &Layout, deps: &Dependencies, frames: &Frames, node: u32, dof: u8, out: &mut Vec<(u32, f64)>) {
    match deps.rows.get(&(node, dof)) {
        Some(row) => {
            for &((m, e), c) in row {
                let start = out.len();
                expand_independent(layout, frames, m, e, out);
                for t in &mut out[start..] {
                    t.1 *= c;
                }
            }
        }
        None => expand_independent(layout, frames, node, dof, out),
    }
}

fn expand_independent(layout: &Layout, frames: &Frames, node: u32, dof: u8, out: &mut Vec<(u32, f64)>) {
    let base = layout.node_start[node as usize];
    let loc = &layout.local[node as usize];
    match (&frames[node as usize], dof < 3) {
        (Some(r), true) => {
            // u_global[d] = Σ_k R[k][d] q_k; the translations of a framed node are never eliminated
            for k in 0..3 {
                if r[k][dof as usize] != 0.0 {
                    out.push((base + loc[k] as u32, r[k][dof as usize]));
                }
            }
        }
        _ => out.push((base + loc[dof as usize] as u32, 1.0)),
    }
}

pub fn element_matrix(kind: &ElemKind, x: &[[f64; 3]]) -> Result<DMatrix<f64>, ElementError> {
    match kind {
        ElemKind::Quad { nodes, sec } => quad::stiffness(&nodes.map(|n| x[n as usize]), sec),
        ElemKind::Tri { nodes, sec } => tri::stiffness(&nodes.map(|n| x[n as usize]), sec),
        ElemKind::Beam { nodes, sec, orientation } => beam::stiffness(&x[nodes[0] as usize], &x[nodes[1] as usize], *orientation, sec),
        ElemKind::Spring { nodes, law } => spring::stiffness(&nodes.iter().map(|&n| x[n as usize]).collect::<Vec<_>>(), *law),
    }
}

/// [`element_matrix`] with a geometry error reported against the element id.
pub fn checked_element_matrix(id: i64, kind: &ElemKind, x: &[[f64; 3]]) -> Result<DMatrix<f64>, BuiltinError> {
    element_matrix(kind, x).map_err(|e| BuiltinError::Element {
        id,
        type_name: match kind {
            ElemKind::Quad { .. } => "S4".into(),
            ElemKind::Tri { .. } => "S3".into(),
            ElemKind::Beam { .. } => "B31".into(),
            ElemKind::Spring { .. } => "SPRING".into(),
        },
        message: e.to_string(),
    })
}

const BATCH: usize = 8192;
const CHUNK: usize = 64;

/// Assembles Σ Tᵀ·K_e·T into `values` (lower CSC of `layout`; zeroed here).
pub fn assemble(
    layout: &Layout,
    deps: &Dependencies,
    frames: &Frames,
    elements: &[(i64, ElemKind)],
    coords: &[[f64; 3]],
    values: &mut Vec<f64>,
) -> Result<(), BuiltinError> {
    values.clear();
    values.resize(layout.nnz(), 0.0);
    // one buffer per chunk, kept across batches: fresh ones cost more in page faults than the
    // element matrices cost to compute
    let mut buffers: Vec<Vec<(u32, f64)>> = Vec::new();
    for batch in elements.chunks(BATCH) {
        let chunks = batch.len().div_ceil(CHUNK);
        if buffers.len() < chunks {
            buffers.resize_with(chunks, || Vec::with_capacity(CHUNK * 600));
        }
        let parts: Vec<Result<(), BuiltinError>> = batch
            .par_chunks(CHUNK)
            .zip(buffers[..chunks].par_iter_mut())
            .map(|(chunk, out)| {
                out.clear();
                let mut exp: Vec<(u32, f64)> = Vec::new();
                let mut ranges: Vec<(usize, usize)> = Vec::new();
                for (id, kind) in chunk {
                    let ke = checked_element_matrix(*id, kind, coords)?;
                    let nodes = kind.nodes();
                    if nodes.iter().all(|&n| layout.node_ndof(n) == 6) {
                        scatter_plain(layout, frames, nodes, ke, out);
                        continue;
                    }
                    exp.clear();
                    ranges.clear();
                    for &n in nodes {
                        for d in 0..6u8 {
                            let s = exp.len();
                            expand(layout, deps, frames, n, d, &mut exp);
                            ranges.push((s, exp.len()));
                        }
                    }
                    for (p, &(ps, pe)) in ranges.iter().enumerate() {
                        for (q, &(qs, qe)) in ranges.iter().enumerate() {
                            let k = ke[(p, q)];
                            if k == 0.0 {
                                continue;
                            }
                            for &(r, a) in &exp[ps..pe] {
                                for &(s, b) in &exp[qs..qe] {
                                    if r >= s {
                                        out.push((layout.pos(r, s) as u32, k * a * b));
                                    }
                                }
                            }
                        }
                    }
                }
                Ok(())
            })
            .collect();
        // the first bad element in element order, whatever the threads did
        for (part, out) in parts.into_iter().zip(&buffers) {
            part?;
            for &(p, v) in out {
                values[p as usize] += v;
            }
        }
    }
    Ok(())
}

/// The fast path for elements whose nodes keep all six DOFs (no constraint eliminates any):
/// the reduced DOFs are the nodal ones, rotated into the node frame where there is one, and
/// every 6×6 block lands contiguously in the pattern.
fn scatter_plain(layout: &Layout, frames: &Frames, nodes: &[u32], mut ke: DMatrix<f64>, out: &mut Vec<(u32, f64)>) {
    // u_global = Rᵀ·q on a framed node's translations: K ← Tᵀ·K·T
    for (a, &n) in nodes.iter().enumerate() {
        let Some(r) = &frames[n as usize] else { continue };
        let rm = nalgebra::Matrix3::from_fn(|i, j| r[i][j]);
        let rows = rm * ke.rows(6 * a, 3);
        ke.rows_mut(6 * a, 3).copy_from(&rows);
        let cols = ke.columns(6 * a, 3) * rm.transpose();
        ke.columns_mut(6 * a, 3).copy_from(&cols);
    }
    for (b, &j) in nodes.iter().enumerate() {
        for (a, &i) in nodes.iter().enumerate() {
            if i < j {
                continue;
            }
            for lj in 0..6u32 {
                let col = ke.column(6 * b + lj as usize);
                if i == j {
                    let base = layout.col_ptr[(layout.node_start[j as usize] + lj) as usize] as usize;
                    for li in lj..6 {
                        out.push(((base + (li - lj) as usize) as u32, col[6 * a + li as usize]));
                    }
                } else {
                    let base = layout.block_pos(i, j, lj);
                    for li in 0..6 {
                        out.push(((base + li) as u32, col[6 * a + li]));
                    }
                }
            }
        }
    }
}

/// Reduced load vector Tᵀ·f from global nodal forces/moments.
pub fn load_vector(layout: &Layout, deps: &Dependencies, frames: &Frames, forces: &[(u32, [f64; 6])]) -> Vec<f64> {
    let mut f = vec![0.0; layout.ndof()];
    let mut exp = Vec::new();
    for &(n, fv) in forces {
        for d in 0..6u8 {
            if fv[d as usize] != 0.0 {
                exp.clear();
                expand(layout, deps, frames, n, d, &mut exp);
                for &(r, a) in &exp {
                    f[r as usize] += a * fv[d as usize];
                }
            }
        }
    }
    f
}

/// Eliminates prescribed reduced DOFs exactly: K_fp·v moves to the RHS, rows and columns are
/// zeroed and the diagonal keeps its value (identity row scaled) so the pattern is unchanged.
pub fn apply_dirichlet(layout: &Layout, values: &mut [f64], rhs: &mut [f64], fixed: &[Option<f64>]) {
    for c in 0..layout.ndof() {
        let (a, b) = (layout.col_ptr[c] as usize, layout.col_ptr[c + 1] as usize);
        for p in a..b {
            let r = layout.row_idx[p] as usize;
            if r == c {
                continue;
            }
            match (fixed[r], fixed[c]) {
                (None, None) => {}
                (None, Some(vc)) => {
                    rhs[r] -= values[p] * vc;
                    values[p] = 0.0;
                }
                (Some(vr), None) => {
                    rhs[c] -= values[p] * vr;
                    values[p] = 0.0;
                }
                (Some(_), Some(_)) => values[p] = 0.0,
            }
        }
    }
    for c in 0..layout.ndof() {
        if let Some(v) = fixed[c] {
            let d = layout.col_ptr[c] as usize; // the diagonal is the first entry of its column
            if !(values[d] > 0.0) {
                values[d] = 1.0;
            }
            rhs[c] = values[d] * v;
        }
    }
}
