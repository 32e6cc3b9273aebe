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
    /// Normwise backward error of the scaled reduced solve (after refinement).
    pub residual: f64,
    /// Refinement steps (preconditioned conjugate gradients) after the direct solve.
    pub refinement_steps: usize,
    /// Whether the matrix was unchanged since the last solve, so its factor was reused.
    pub factor_reused: bool,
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
    /// Hash of the scaled matrix the factor holds: an unchanged matrix is not factored again.
    factored: Option<u64>,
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
        self.solve_case(model, std::borrow::Cow::Borrowed(case))
    }

    /// [`Engine::solve`]; a case handed over is dropped once assembled, before the
    /// factorisation's peak (a morph's is 67 MB at 367k prescribed nodes).
    pub fn solve_case(&mut self, model: &FeModel, owned: std::borrow::Cow<'_, StaticCase>) -> Result<Solution, BuiltinError> {
        let case: &StaticCase = &owned;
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
            self.cache = Some(Cached { key, layout, factor, factored: None });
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
        // what assembly alone needed goes before the factorisation's peak
        drop((prep, fixed, owned));

        let factored = &mut cached.factored;
        let system = Scaled { layout, values, threads: self.threads };
        let rhs = factor_and_solve(&system, (&mut cached.factor, factored), model, &scale, &rhs, &mut stats)?;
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
        let cached = self.cache.as_ref().ok_or_else(|| BuiltinError::Numeric("no layout".into()))?;
        stats.ndof = ndof;
        stats.nnz_a = cached.layout.nnz();
        stats.nnz_l = cached.factor.l_len();
        stats.two_domain = cached.factor.is_split();
        stats.bytes = cached.layout.bytes() + 8 * self.values.capacity() + cached.factor.bytes() + 8 * 6 * ndof;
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

/// Backward error at which refinement stops; a double-precision factor meets it at once.
const REFINED: f64 = 1e-14;
/// Backward error a single-precision factor must reach, or a double-precision one replaces it.
const ACCEPTED: f64 = 1e-12;
/// Refinement steps before the factor counts as not good enough.
const MAX_REFINEMENT: usize = 60;

/// Single-precision pivots (l²) below this are checked for a mechanism: rounding lifts a
/// mechanism's pivot to 10⁻⁴ and more, while sound shell models measured pivots from 6·10⁻⁴.
const SUSPECT_PIVOT: f64 = 1e-2;
/// Rayleigh quotient (of the unit-diagonal matrix) below which a direction counts as free.
const NULL_QUOTIENT: f64 = 1e-10;
/// Refinement steps of the inverse iteration behind [`near_null`].
const NULL_STEPS: usize = 6;

/// Numeric factorisation unless the matrix is the one factored last, then the solve refined
/// to [`REFINED`]; a single-precision factor that cannot reach [`ACCEPTED`] is replaced.
fn factor_and_solve(
    a: &Scaled,
    (factor, factored): (&mut Factor, &mut Option<u64>),
    model: &FeModel,
    scale: &[f64],
    b: &[f64],
    stats: &mut Stats,
) -> Result<Vec<f64>, BuiltinError> {
    let (layout, values) = (a.layout, a.values);
    let t0 = Instant::now();
    let hash = values_hash(values);
    stats.factor_reused = *factored == Some(hash);
    if !stats.factor_reused {
        *factored = None;
        let outcome = factor.numeric(layout, values)?;
        numeric_outcome(model, layout, factor, scale, outcome)?;
        if factor.weakest().is_some_and(|(pivot, dof)| pivot < SUSPECT_PIVOT && near_null(a, factor, dof)) {
            tracing::debug!("a single-precision pivot may hide a mechanism: double-precision factorisation");
            let outcome = factor.numeric_exact(layout, values)?;
            numeric_outcome(model, layout, factor, scale, outcome)?;
        }
        *factored = Some(hash);
    }
    stats.numeric = t0.elapsed();
    let t0 = Instant::now();
    let (mut x, mut eta, mut steps) = pcg(a, factor, b, MAX_REFINEMENT);
    if !(eta < ACCEPTED) && !factor.is_exact() {
        tracing::debug!(eta, steps, "single-precision refinement stalled: double-precision factorisation");
        *factored = None;
        let outcome = factor.numeric_exact(layout, values)?;
        numeric_outcome(model, layout, factor, scale, outcome)?;
        *factored = Some(hash);
        (x, eta, steps) = pcg(a, factor, b, MAX_REFINEMENT);
    }
    stats.solve = t0.elapsed();
    stats.residual = eta;
    stats.refinement_steps = steps;
    if !(eta < 1e-9) {
        return Err(BuiltinError::Numeric(format!("solution failed the backward-error check ({eta:.2e}): near-singular stiffness")));
    }
    Ok(x)
}

fn numeric_outcome(model: &FeModel, layout: &Layout, factor: &mut Factor, scale: &[f64], outcome: Numeric) -> Result<(), BuiltinError> {
    match outcome {
        Numeric::Ok => Ok(()),
        Numeric::Singular(pinned) => Err(mechanism_report(model, layout, factor, scale, &pinned)),
        Numeric::Failed(dof) => {
            let node = model.node_ids[layout.dof_node[dof as usize] as usize];
            Err(BuiltinError::Mechanism {
                description: format!(
                    "the factorisation met a non-positive pivot near node {node}: the model can move without strain there"
                ),
                nodes: vec![node],
            })
        }
    }
}

/// Whether the matrix nearly annihilates the direction the factor's weakest pivot points to:
/// inverse iteration from that DOF, refined in double precision, then vᵀAv/vᵀv of its result.
fn near_null(a: &Scaled, factor: &mut Factor, dof: u32) -> bool {
    let n = a.layout.ndof();
    let mut e = vec![0.0; n];
    e[dof as usize] = 1.0;
    let (mut v, _, _) = pcg(a, factor, &e, NULL_STEPS);
    let norm = dot(&v, &v).sqrt();
    if !(norm.is_finite() && norm > 0.0) {
        return true;
    }
    v.iter_mut().for_each(|x| *x /= norm);
    let av = products(a, &v, false).0;
    let quotient = dot(&v, &av);
    tracing::debug!(quotient, "direction of the weakest single-precision pivot");
    quotient < NULL_QUOTIENT
}

/// A fast hash of the matrix values' bits (FxHash's mixing).
fn values_hash(values: &[f64]) -> u64 {
    values.iter().fold(values.len() as u64, |h, v| (h.rotate_left(5) ^ v.to_bits()).wrapping_mul(0x517c_c1b7_2722_0a95))
}

/// Conjugate gradients on the scaled system preconditioned by the factorisation, from its
/// direct solve; returns the solution, its backward error and the steps taken.
fn pcg(a: &Scaled, factor: &mut Factor, b: &[f64], max_steps: usize) -> (Vec<f64>, f64, usize) {
    let mut x = b.to_vec();
    factor.solve(&mut x);
    let (mut r, eta, den) = backward_error(a, &x, b);
    if eta <= REFINED || den == 0.0 {
        return (x, eta, 0);
    }
    let mut z = r.clone();
    factor.solve(&mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut steps = 0;
    while steps < max_steps {
        let q = products(a, &p, false).0;
        let pq = dot(&p, &q);
        if !(pq > 0.0) {
            break;
        }
        let alpha = rz / pq;
        for i in 0..x.len() {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        steps += 1;
        if inf_norm(&r) <= REFINED * den {
            break;
        }
        z.copy_from_slice(&r);
        factor.solve(&mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for (p, z) in p.iter_mut().zip(&z) {
            *p = z + beta * *p;
        }
    }
    let eta = backward_error(a, &x, b).1;
    (x, eta, steps)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The scaled, reduced system: A's lower triangle in the layout's pattern.
struct Scaled<'a> {
    layout: &'a Layout,
    values: &'a [f64],
    threads: usize,
}

/// A·x and, when asked, |A|·|x| of the symmetric lower-stored A; two threads on two column
/// ranges of equal entry count, each into its own vectors, for systems the split would take.
fn products(a: &Scaled, x: &[f64], with_abs: bool) -> (Vec<f64>, Vec<f64>) {
    let (layout, values) = (a.layout, a.values);
    let n = layout.ndof();
    let part = |cols: std::ops::Range<usize>| {
        let mut ax = vec![0.0f64; n];
        let mut abs = if with_abs { vec![0.0f64; n] } else { Vec::new() };
        for c in cols {
            let mut acc = (0.0, 0.0);
            for p in layout.col_ptr[c] as usize..layout.col_ptr[c + 1] as usize {
                let i = layout.row_idx[p] as usize;
                let (down, across) = (values[p] * x[c], values[p] * x[i]);
                ax[i] += down;
                if with_abs {
                    abs[i] += down.abs();
                }
                if i != c {
                    acc = (acc.0 + across, acc.1 + across.abs());
                }
            }
            ax[c] += acc.0;
            if with_abs {
                abs[c] += acc.1;
            }
        }
        (ax, abs)
    };
    if n < crate::split::MIN_DOF || a.threads < 2 {
        return part(0..n);
    }
    let half = layout.col_ptr[n] / 2;
    let mid = layout.col_ptr.partition_point(|&p| p < half).min(n);
    let (mut first, second) = std::thread::scope(|sc| {
        let h = sc.spawn(|| part(mid..n));
        (part(0..mid), h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
    });
    for (v, w) in first.0.iter_mut().zip(&second.0) {
        *v += w;
    }
    for (v, w) in first.1.iter_mut().zip(&second.1) {
        *v += w;
    }
    first
}

/// The residual b − A·y of the symmetric lower-stored A, the normwise backward error
/// ‖r‖∞ / (‖|A|·|y|‖∞ + ‖b‖∞) and that denominator.
fn backward_error(a: &Scaled, y: &[f64], b: &[f64]) -> (Vec<f64>, f64, f64) {
    let (ay, abs) = products(a, y, true);
    let r: Vec<f64> = b.iter().zip(&ay).map(|(b, a)| b - a).collect();
    let den = inf_norm(&abs) + inf_norm(b);
    let eta = if den == 0.0 { 0.0 } else { inf_norm(&r) / den };
    (r, eta, den)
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
