//! The solve pipeline: prepare → constraints → layout (cached) → assemble → eliminate BCs →
//! scale → factor (symbolic reused while the layout is unchanged) → solve → recover and check.

use crate::assemble::{apply_dirichlet, assemble, expand, load_vector, Frames};
use crate::case::StaticCase;
use crate::constraints::{self, Dependencies};
use crate::error::BuiltinError;
use crate::factor::{Factor, Numeric};
use crate::layout::Layout;
use crate::prepare::{prepare, Prepared};
use crate::spot_welds::SpotWelds;
use std::hash::{Hash, Hasher};
use std::time::{Duration, Instant};
use twinmorph_solver_api::FeModel;

/// What a solve cost, for logs and the benchmark.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Stats {
    pub ndof: usize,
    pub nnz_a: usize,
    pub nnz_l: usize,
    pub assembly: Duration,
    /// Zero when the symbolic factorisation was reused.
    pub symbolic: Duration,
    pub numeric: Duration,
    pub solve: Duration,
    pub symbolic_reused: bool,
    /// Whether the factorisation ran as two domains on two threads ([`crate::split`]).
    pub two_domain: bool,
    /// Bytes held by pattern, matrix values, factor and workspace.
    pub bytes: usize,
    /// Normwise backward error of the scaled reduced solve (after one refinement step).
    pub residual: f64,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Solution {
    /// Per dense node: ux uy uz rx ry rz in global axes.
    pub u: Vec<[f64; 6]>,
    pub stats: Stats,
}

impl Solution {
    pub fn translations(&self) -> Vec<[f64; 3]> {
        self.u.iter().map(|u| [u[0], u[1], u[2]]).collect()
    }
}

struct Cached {
    key: u64,
    layout: Layout,
    factor: Factor,
}

/// Keeps the layout and the symbolic factorisation between solves of the same topology.
#[derive(Default)]
pub struct Engine {
    threads: usize,
    pool: Option<rayon::ThreadPool>,
    cache: Option<Cached>,
    values: Vec<f64>,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine").field("threads", &self.threads).field("cached", &self.cache.is_some()).finish()
    }
}

fn topology_key(n: usize, prep: &Prepared, deps: &Dependencies) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    n.hash(&mut h);
    for (_, e) in &prep.elements {
        e.nodes().hash(&mut h);
    }
    let mut rows: Vec<(&(u32, u8), Vec<(u32, u8)>)> = deps.rows.iter().map(|(k, r)| (k, r.iter().map(|t| t.0).collect())).collect();
    rows.sort();
    rows.hash(&mut h);
    h.finish()
}

const DOF_NAMES: [&str; 6] = ["ux", "uy", "uz", "rx", "ry", "rz"];

impl Engine {
    /// `threads` bounds the parallelism: assembly; from 2 threads the factorisation runs as two
    /// domains, and from 4 each domain's supernode kernels get half of them (on 2 shared cores
    /// faer's own `Par::rayon(2)` measured slower than one thread).
    pub fn new(threads: usize) -> Engine {
        let threads = threads.max(1);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().ok();
        Engine { threads, pool, cache: None, values: Vec::new() }
    }

    pub fn solve(&mut self, model: &FeModel, case: &StaticCase) -> Result<Solution, BuiltinError> {
        let n = model.coords.len();
        if model.node_ids.len() != n {
            return Err(BuiltinError::LoadCase(format!("model has {} node ids for {n} coordinates", model.node_ids.len())));
        }
        if let Some(&(bad, _)) = case.forces.iter().find(|(i, _)| *i as usize >= n) {
            return Err(BuiltinError::LoadCase(format!("force on node index {bad} out of range")));
        }
        let prep = prepare(model)?;
        let deps = constraints::build(model)?;
        let key = topology_key(n, &prep, &deps);
        let mut stats = Stats::default();
        let reuse = self.cache.as_ref().is_some_and(|c| c.key == key);
        if !reuse {
            // said once per model, not once per morph iteration
            for b in &prep.ignored_behaviours {
                tracing::warn!("material behaviour {b} ignored by the linear morph step");
            }
            log_spot_welds(&prep.spot_welds);
            if !deps.untied.is_empty() {
                tracing::warn!(
                    "{} *TIE slave nodes found no master face within the position tolerance and are not tied",
                    deps.untied.len()
                );
            }
            let t0 = Instant::now();
            let refs: Vec<&[u32]> = prep.elements.iter().map(|(_, e)| e.nodes()).collect();
            let layout = Layout::build(n, &refs, &deps)?;
            let factor = Factor::symbolic(&layout, &model.coords, self.threads)?;
            stats.symbolic = t0.elapsed();
            self.cache = Some(Cached { key, layout, factor });
        }
        stats.symbolic_reused = reuse;
        let cached = self.cache.as_mut().ok_or_else(|| BuiltinError::Numeric("no layout".into()))?;
        let layout = &cached.layout;
        let ndof = layout.ndof();

        // frames and prescribed reduced DOFs
        let mut frames: Frames = vec![None; n];
        let mut fixed: Vec<Option<f64>> = vec![None; ndof];
        let mut seen = vec![false; n];
        for &(node, bc) in &case.bcs {
            let id = *model.node_ids.get(node as usize).ok_or_else(|| BuiltinError::LoadCase(format!("node index {node} out of range")))?;
            if std::mem::replace(&mut seen[node as usize], true) {
                return Err(BuiltinError::LoadCase(format!("node {id} is prescribed twice")));
            }
            let loc = &layout.local[node as usize];
            let start = layout.node_start[node as usize];
            for (k, v) in bc.fixed.iter().enumerate() {
                let Some(v) = v else { continue };
                let bad = if bc.frame.is_some() && k < 3 { loc[..3].iter().any(|&l| l < 0) } else { loc[k] < 0 };
                if bad {
                    return Err(BuiltinError::Conflict {
                        node: id,
                        message: format!(
                            "{} is prescribed but also eliminated by a constraint (*EQUATION/*MPC/*TIE dependent)",
                            DOF_NAMES[k]
                        ),
                    });
                }
                if !v.is_finite() {
                    return Err(BuiltinError::LoadCase(format!("node {id}: non-finite prescribed value")));
                }
                fixed[(start + loc[k] as u32) as usize] = Some(*v);
            }
            if bc.frame.is_some_and(|f| f.iter().flatten().any(|v| !v.is_finite())) {
                return Err(BuiltinError::LoadCase(format!("node {id}: the prescribed normal is zero or not finite")));
            }
            frames[node as usize] = bc.frame;
        }
        floating_check(model, &prep, case)?;

        let t0 = Instant::now();
        let values = &mut self.values;
        let mut run = || assemble(layout, &deps, &frames, &prep.elements, &model.coords, values);
        match &self.pool {
            Some(p) => p.install(run)?,
            None => run()?,
        }
        let mut rhs = load_vector(layout, &deps, &frames, &case.forces);
        steady_references(model, case, layout, values);
        // DOFs without any stiffness (e.g. dummy nodes of *EQUATIONs) do not interact: pin them
        for c in 0..ndof {
            if fixed[c].is_none() && values[layout.col_ptr[c] as usize] == 0.0 {
                fixed[c] = Some(0.0);
            }
        }
        apply_dirichlet(layout, values, &mut rhs, &fixed);
        // unit-diagonal scaling: pivots become relative, mechanisms show as tiny pivots
        let mut scale = vec![0.0; ndof];
        for c in 0..ndof {
            let d = values[layout.col_ptr[c] as usize];
            if !(d > 0.0) {
                let node = layout.dof_node[c];
                return Err(BuiltinError::Mechanism {
                    description: format!("node {} has a non-positive diagonal stiffness", model.node_ids[node as usize]),
                    nodes: vec![model.node_ids[node as usize]],
                });
            }
            scale[c] = 1.0 / d.sqrt();
        }
        for c in 0..ndof {
            for p in layout.col_ptr[c] as usize..layout.col_ptr[c + 1] as usize {
                values[p] *= scale[c] * scale[layout.row_idx[p] as usize];
            }
            rhs[c] *= scale[c];
        }
        stats.assembly = t0.elapsed();

        let t0 = Instant::now();
        let factor = &mut cached.factor;
        match factor.numeric(layout, values)? {
            Numeric::Ok => {}
            Numeric::Singular(pinned) => return Err(mechanism_report(model, layout, factor, &scale, &pinned)),
            Numeric::Failed(dof) => {
                let node = model.node_ids[layout.dof_node[dof as usize] as usize];
                return Err(BuiltinError::Mechanism {
                    description: format!(
                        "the factorisation met a non-positive pivot near node {node}: the model can move without strain there"
                    ),
                    nodes: vec![node],
                });
            }
        }
        stats.numeric = t0.elapsed();
        let t0 = Instant::now();
        let b = rhs.clone();
        factor.solve(&mut rhs);
        // one step of iterative refinement, then the normwise backward error as the check
        let (mut r, mut eta) = residual(layout, values, &rhs, &b);
        if eta > 1e-15 {
            factor.solve(&mut r);
            for (y, d) in rhs.iter_mut().zip(&r) {
                *y -= d;
            }
            eta = residual(layout, values, &rhs, &b).1;
        }
        stats.solve = t0.elapsed();
        stats.residual = eta;
        if !(eta < 1e-9) {
            return Err(BuiltinError::Numeric(format!("solution failed the backward-error check ({eta:.2e}): near-singular stiffness")));
        }
        let q: Vec<f64> = rhs.iter().zip(&scale).map(|(y, s)| y * s).collect();
        let mut u = vec![[0.0; 6]; n];
        let mut exp = Vec::new();
        for node in 0..n as u32 {
            for d in 0..6u8 {
                exp.clear();
                expand(layout, &deps, &frames, node, d, &mut exp);
                u[node as usize][d as usize] = exp.iter().map(|&(r, a)| a * q[r as usize]).sum();
            }
        }
        if u.iter().flatten().any(|v| !v.is_finite()) {
            return Err(BuiltinError::Numeric("non-finite displacements".into()));
        }
        stats.ndof = ndof;
        stats.nnz_a = layout.nnz();
        stats.nnz_l = factor.l_len();
        stats.two_domain = factor.is_split();
        stats.bytes = layout.bytes() + 8 * values.capacity() + factor.bytes() + 8 * 4 * ndof;
        Ok(Solution { u, stats })
    }
}

/// A coupling's unloaded reference node can keep a motion its members do not see (a turn
/// about the line of collinear members coupled in translation only): a stiffness of 10⁻⁶ of
/// its own diagonal holds it still without moving anything else measurably.
fn steady_references(model: &FeModel, case: &StaticCase, layout: &Layout, values: &mut [f64]) {
    let loaded: std::collections::HashSet<u32> = case.forces.iter().map(|f| f.0).collect();
    for c in model.couplings.iter().filter(|c| !loaded.contains(&c.reference)) {
        let r = c.reference as usize;
        for dof in layout.node_start[r]..layout.node_start[r + 1] {
            values[layout.col_ptr[dof as usize] as usize] *= 1.0 + 1e-6;
        }
    }
}

fn log_spot_welds(w: &SpotWelds) {
    if w.spread > 0 {
        tracing::info!("{} B31 spot welds spread over their nugget: {} arms to the shell nodes under the section", w.spread, w.arms);
    }
    if w.point > 0 {
        tracing::info!("{} B31 spot welds join single nodes: the shell mesh is coarser than their section", w.point);
    }
}

/// Every connected part with elements must be held by at least one prescribed DOF.
fn floating_check(model: &FeModel, prep: &Prepared, case: &StaticCase) -> Result<(), BuiltinError> {
    let mut has_el = vec![false; model.coords.len()];
    for (_, e) in &prep.elements {
        for &a in e.nodes() {
            has_el[a as usize] = true;
        }
    }
    let mut held = vec![false; model.coords.len()];
    for (n, bc) in &case.bcs {
        if bc.fixed.iter().any(|v| v.is_some()) {
            held[*n as usize] = true;
        }
    }
    for comp in model.components() {
        if comp.iter().any(|&i| has_el[i as usize]) && !comp.iter().any(|&i| held[i as usize]) {
            let ids: Vec<i64> = comp.iter().take(12).map(|&i| model.node_ids[i as usize]).collect();
            return Err(BuiltinError::Mechanism {
                description: format!(
                    "a part of {} nodes (node ids {:?}{}) has no prescribed displacement and can move freely",
                    comp.len(),
                    ids,
                    if comp.len() > 12 { ", …" } else { "" }
                ),
                nodes: comp.iter().map(|&i| model.node_ids[i as usize]).collect(),
            });
        }
    }
    Ok(())
}

/// Residual r = A·y − b of the symmetric lower-stored A, and the backward error
/// ‖r‖∞ / (‖|A|·|y|‖∞ + ‖b‖∞).
fn residual(layout: &Layout, values: &[f64], y: &[f64], b: &[f64]) -> (Vec<f64>, f64) {
    let mut r: Vec<f64> = b.iter().map(|v| -v).collect();
    let mut ay = vec![0.0f64; b.len()];
    for c in 0..layout.ndof() {
        for p in layout.col_ptr[c] as usize..layout.col_ptr[c + 1] as usize {
            let i = layout.row_idx[p] as usize;
            r[i] += values[p] * y[c];
            ay[i] += (values[p] * y[c]).abs();
            if i != c {
                r[c] += values[p] * y[i];
                ay[c] += (values[p] * y[i]).abs();
            }
        }
    }
    let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let den = inf(&ay) + inf(b);
    let eta = if den == 0.0 { 0.0 } else { inf(&r) / den };
    (r, eta)
}

/// The free motion behind a pinned pivot: solve with the pinned DOF's unit vector.
fn mechanism_report(model: &FeModel, layout: &Layout, factor: &mut Factor, scale: &[f64], pinned: &[u32]) -> BuiltinError {
    let mut x = vec![0.0; layout.ndof()];
    x[pinned[0] as usize] = 1.0;
    factor.solve(&mut x);
    let mut per_node = vec![0.0f64; model.coords.len()];
    for (c, v) in x.iter().enumerate() {
        let node = layout.dof_node[c] as usize;
        per_node[node] = per_node[node].max((v * scale[c]).abs());
    }
    let max = per_node.iter().cloned().fold(0.0, f64::max);
    let mut moving: Vec<(usize, f64)> = per_node.iter().enumerate().filter(|(_, &m)| m > 1e-2 * max).map(|(i, &m)| (i, m)).collect();
    moving.sort_by(|a, b| b.1.total_cmp(&a.1));
    let p = pinned[0] as usize;
    let node = layout.dof_node[p] as usize;
    let d = layout.local[node].iter().position(|&l| l >= 0 && layout.node_start[node] + l as u32 == p as u32).unwrap_or(0);
    let ids: Vec<i64> = moving.iter().take(12).map(|&(i, _)| model.node_ids[i]).collect();
    BuiltinError::Mechanism {
        description: format!(
            "{} free DOF(s), first at node {} {}; the free motion involves {} nodes, largest at node ids {:?}. Add boundary conditions or connections that hold this part",
            pinned.len(),
            model.node_ids[node],
            DOF_NAMES[d],
            moving.len(),
            ids
        ),
        nodes: moving.iter().map(|&(i, _)| model.node_ids[i]).collect(),
    }
}
