//! The main loop of Algorithm 1 (lines 13–28) with twinmorph's additions: relaxing stages,
//! a mesh-quality guard with damped retries, best-iteration keeping, checkpoints and resume.
//! Solver-agnostic (any [`Solver`]); files only under the caller's output directory.

use super::boundary::{self, BoundaryInputs, NodeGeometry, NodeRole, ScanMatch};
use super::checkpoint::{Checkpoint, CheckpointError};
use super::mesh_info;
use super::params::{Condition, MorphParams, StageValues};
use super::report::*;
use std::path::{Path, PathBuf};
use std::time::Instant;
use twinmorph_geom::vec::{dot, sub};
use twinmorph_geom::{BvhIndex, ClosestPoint, QueryOptions, QueryOrder};
use twinmorph_solver_api::{FeModel, Limits, LoadCase, Prescribed, SolveError, SolveJob, Solver};

/// Below this fraction of covered measured nodes a morph is refused as an input problem: the
/// scan is of something else, or in another frame or unit, or of a small part of the model.
pub const MIN_COVERED_FRACTION: f64 = 0.2;

/// Everything fixed for the whole morph.
pub struct Problem<'a> {
    /// The nominal model (its coordinates are the start unless resuming).
    pub model: &'a FeModel,
    /// Shell faces of the morphable surface (dense node indices).
    pub faces: Vec<Vec<u32>>,
    /// Nodes of the measured sets.
    pub measured: Vec<bool>,
    /// Nodes on FE perimeters (seeds of "remove rows").
    pub fe_perimeter: Vec<bool>,
    pub scan: &'a BvhIndex,
    /// Scan vertices and edges on the scan's outline.
    pub scan_boundary_vertices: Vec<bool>,
    pub scan_boundary_edges: std::collections::HashSet<(u32, u32)>,
    /// Registered target positions of matched FE perimeter nodes.
    pub perimeter_targets: Vec<(u32, [f64; 3])>,
    pub perimeter_summary: PerimeterSummary,
    /// Findings of the setup, carried into the report's warnings.
    pub warnings: Vec<String>,
}

/// Writes the model-definition deck text for the given coordinates, or says why it cannot.
pub type ModelDeckFn<'a> = dyn Fn(&[[f64; 3]]) -> Result<String, String> + Sync + 'a;

/// I/O the loop needs from its caller.
pub struct RunOptions<'a> {
    pub out_dir: &'a Path,
    pub resume: bool,
    /// Hash of all inputs (model files, scan, parameters, solver); a resume must match it.
    pub input_hash: String,
    /// Model-definition deck text for the given coordinates (external solvers only).
    pub model_deck: &'a ModelDeckFn<'a>,
    /// The solver runs in this process: no job directories, no deck text.
    pub in_process: bool,
    /// Per-iteration hook (VTU output), called after each finished iteration.
    pub on_iteration: &'a mut (dyn FnMut(&IterationView<'_>) -> std::io::Result<()> + Send),
    pub limits: Limits,
    pub progress: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum MorphError {
    #[error("the scan covers none of the measured nodes (closest points are all farther than {search} mm or on the scan's outline): wrong scan, units or alignment?")]
    NoCoverage { search: f64 },
    #[error("the scan covers only {covered} of {measured} measured nodes (within {search} mm, off its outline): the rest would move by the FE solution alone. Wrong scan, units or alignment? If only part of the model was scanned, name its element sets with --measured")]
    LowCoverage { covered: usize, measured: usize, search: f64 },
    #[error("solver failed in iteration {iteration} (iteration {} is kept; rerun with --resume): {source}", iteration - 1)]
    Solver {
        iteration: usize,
        #[source]
        source: SolveError,
    },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("interrupted after iteration {after} (state kept; rerun with --resume)")]
    Interrupted { after: usize },
    #[error("cannot write the model deck for the solver: {0}")]
    ModelDeck(String),
}

impl MorphError {
    pub fn is_timeout(&self) -> bool {
        matches!(self, MorphError::Solver { source: SolveError::TimedOut { .. }, .. })
    }
    pub fn is_interrupted(&self) -> bool {
        matches!(self, MorphError::Interrupted { .. } | MorphError::Solver { source: SolveError::Interrupted, .. })
    }
}

/// What the per-iteration hook sees.
pub struct IterationView<'a> {
    pub iteration: usize,
    /// Coordinates after the iteration.
    pub coords: &'a [[f64; 3]],
    pub normals: &'a [[f64; 3]],
    /// Signed distance to the scan along the node normal after the iteration (NaN where
    /// the node is not covered or not measured).
    pub signed_distance: &'a [f64],
    /// Why each node was or was not driven in this iteration, and its prescribed normal value.
    pub roles: &'a [NodeRole],
    pub values: &'a [f64],
}

/// The outcome: the report and the coordinates of the best iteration.
pub struct MorphOutcome {
    pub report: MorphReport,
    pub coords: Vec<[f64; 3]>,
}

struct Matches {
    matches: Vec<Option<ScanMatch>>,
    stats: DistanceStats,
    seconds: f64,
}

impl Problem<'_> {
    fn match_scan(&self, coords: &[[f64; 3]], order: &QueryOrder, normals: &[[f64; 3]], mean_edge: &[f64], cover: f64) -> Matches {
        let t = Instant::now();
        let pts: Vec<[f64; 3]> = coords.to_vec();
        let hits = self.scan.closest_batch(&pts, order, &QueryOptions::default(), None, true);
        let faces = &self.scan.mesh().faces;
        let matches: Vec<Option<ScanMatch>> = hits
            .iter()
            .enumerate()
            .map(|(i, h)| {
                if !self.measured[i] {
                    return None;
                }
                h.map(|h| {
                    let f = faces[h.tri as usize];
                    let tiny = 1e-9;
                    let zero: Vec<usize> = (0..3).filter(|&k| h.bary[k] <= tiny).collect();
                    let on_boundary = match zero.len() {
                        0 => false,
                        1 => {
                            let (a, b) = (f[(zero[0] + 1) % 3], f[(zero[0] + 2) % 3]);
                            self.scan_boundary_edges.contains(&(a.min(b), a.max(b)))
                        }
                        _ => {
                            let v = (0..3).find(|k| !zero.contains(k)).unwrap_or(0);
                            self.scan_boundary_vertices[f[v] as usize]
                        }
                    };
                    ScanMatch { point: h.point, normal: h.normal, distance: h.distance, on_boundary }
                })
            })
            .collect();
        let samples: Vec<(f64, f64)> = matches
            .iter()
            .enumerate()
            .filter_map(|(i, m)| {
                let m = m.as_ref()?;
                if m.distance > cover || boundary::is_uncovered(m, coords[i], mean_edge[i]) {
                    return None;
                }
                Some((m.distance, dot(sub(m.point, coords[i]), normals[i])))
            })
            .collect();
        Matches { stats: DistanceStats::from_samples(&samples), matches, seconds: t.elapsed().as_secs_f64() }
    }
}

fn stage_values(params: &MorphParams, active: &[bool]) -> (usize, StageValues) {
    let mut v = params.initial.clone();
    let mut idx = 0;
    for (k, s) in params.relax.iter().enumerate() {
        if active[k] {
            s.apply(&mut v);
            idx = k + 1;
        }
    }
    (idx, v)
}

fn scaled(load: &LoadCase, f: f64) -> LoadCase {
    LoadCase {
        prescribed: load
            .prescribed
            .iter()
            .map(|&(i, p)| {
                let p = match p {
                    Prescribed::Normal { normal, value } => Prescribed::Normal { normal, value: value * f },
                    Prescribed::Vector(v) => Prescribed::Vector([v[0] * f, v[1] * f, v[2] * f]),
                };
                (i, p)
            })
            .collect(),
    }
}

/// Run the morph. Writes checkpoints under `out_dir/checkpoint/`; the caller writes the
/// morphed deck and the report from the outcome.
pub async fn run<S: Solver>(
    problem: &Problem<'_>,
    params: &MorphParams,
    solver: &mut S,
    opts: &mut RunOptions<'_>,
) -> Result<MorphOutcome, MorphError> {
    let started = Instant::now();
    let model = problem.model;
    let n = model.coords.len();
    let faces = &problem.faces;
    let element_size = mesh_info::median_edge(&model.coords, faces);
    let order = QueryOrder::morton(&model.coords);
    let cover = params.initial.search_distance;
    let nominal_failures: std::collections::HashSet<u32> = super::quality::table4_failures(&model.coords, faces).into_iter().collect();

    let ckpt_dir = opts.out_dir.join("checkpoint");
    let mut coords = model.coords.clone();
    let mut records: Vec<IterationRecord> = Vec::new();
    let mut active = vec![false; params.relax.len()];
    let mut best = (0usize, f64::INFINITY, coords.clone());
    if opts.resume {
        if let Some(ck) = Checkpoint::load(&ckpt_dir, &opts.input_hash, n)? {
            if ck.active.len() != params.relax.len() || ck.best_iteration > ck.records.len() {
                let message = "its relax flags or best iteration do not fit its parameters".to_string();
                return Err(CheckpointError::Corrupt { path: ckpt_dir.join("state.json"), message }.into());
            }
            coords = ck.coords;
            records = ck.records;
            active = ck.active;
            best = (ck.best_iteration, ck.best_rms, ck.best_coords);
            tracing::info!("resuming after iteration {}", records.len());
        }
    }
    let normals0 = mesh_info::node_normals(&model.coords, faces);
    let (_, mean0) = mesh_info::edge_lengths(&model.coords, faces);
    let nominal = problem.match_scan(&model.coords, &order, &normals0, &mean0, cover);
    let initial = nominal.stats;
    if initial.covered == 0 {
        return Err(MorphError::NoCoverage { search: cover });
    }
    let measured = problem.measured.iter().filter(|m| **m).count();
    if (initial.covered as f64) < MIN_COVERED_FRACTION * measured as f64 {
        return Err(MorphError::LowCoverage { covered: initial.covered, measured, search: cover });
    }
    if records.is_empty() {
        best = (0, initial.rms, model.coords.clone());
    }
    let pb = progress_bar(opts.progress, params.max_iterations as u64);
    pb.set_position(records.len() as u64);

    let mut stop = StopReason::IterationLimit;
    let mut normals = mesh_info::node_normals(&coords, faces);
    let (mut max_edge, mut mean_edge) = mesh_info::edge_lengths(&coords, faces);
    let mut current = problem.match_scan(&coords, &order, &normals, &mean_edge, cover);
    if let Some(last) = records.last() {
        if last.after.rms < params.epsilon {
            stop = StopReason::Converged;
        }
    }
    if records.is_empty() {
        let view = nominal_view(problem, &model.coords, &normals0, &mean0, &nominal, cover);
        (opts.on_iteration)(&view.as_view()).map_err(|e| MorphError::Io { path: opts.out_dir.join("iterations"), source: e })?;
    }
    let mut solve_model = model.clone();
    let mut stagnant = count_stagnant(&records, params.min_improvement);
    while records.len() < params.max_iterations && stop != StopReason::Converged && stagnant < params.patience.max(1) {
        let iteration = records.len() + 1;
        if twinmorph_solver_api::CancelToken::global().is_cancelled() {
            return Err(MorphError::Interrupted { after: records.len() });
        }
        let t_iter = Instant::now();
        let (stage_idx, stage) = stage_values(params, &active);

        // Rows near FE perimeters and near the scan's coverage outline get no normal BCs.
        let uncovered: Vec<bool> = (0..n)
            .map(|i| {
                problem.measured[i]
                    && match &current.matches[i] {
                        None => true,
                        Some(m) => m.distance > stage.search_distance || boundary::is_uncovered(m, coords[i], mean_edge[i]),
                    }
            })
            .collect();
        let near_perimeter = mesh_info::within_rows(&problem.fe_perimeter, stage.remove_rows, faces);
        let near_outline =
            if stage.outline_rows > 0 { mesh_info::within_rows(&uncovered, stage.outline_rows, faces) } else { vec![false; n] };
        let blocked: Vec<bool> = (0..n).map(|i| near_perimeter[i] || near_outline[i]).collect();

        let perimeter: Vec<(u32, [f64; 3])> = problem
            .perimeter_targets
            .iter()
            .map(|&(i, target)| {
                let r = sub(target, coords[i as usize]);
                let w = if params.perimeters.weighted { stage.weight.weight(dot(r, r).sqrt(), element_size) } else { 1.0 };
                (i, [r[0] * w, r[1] * w, r[2] * w])
            })
            .collect();
        let perimeters_only =
            params.perimeters.perimeters_first && perimeters_lag(&perimeter, &current.matches, &problem.fe_perimeter, element_size);
        let nobody = vec![false; n];
        let inputs = BoundaryInputs {
            geometry: NodeGeometry { coords: &coords, normals: &normals, max_edge: &max_edge, mean_edge: &mean_edge },
            matches: &current.matches,
            measured: if perimeters_only { &nobody } else { &problem.measured },
            blocked: &blocked,
            perimeter: &perimeter,
            element_size,
        };
        let mut bc = boundary::build(&inputs, &stage);
        let restrained = super::restraint::ensure_restrained(model, &coords, &mut bc.load);
        if restrained > 0 {
            tracing::debug!("iteration {iteration}: {restrained} normal BCs made full vectors to hold rigid-body modes");
        }

        let load_case_seconds = t_iter.elapsed().as_secs_f64();
        // Solve; on new quality failures or inverted elements, redo with damped values.
        let mut damping = 1.0;
        let mut retries = 0;
        let mut solver_seconds = 0.0;
        let job_name = format!("iter_{iteration:03}");
        let workdir = opts.out_dir.join("solver").join(&job_name);
        let deck = if opts.in_process { String::new() } else { (opts.model_deck)(&coords).map_err(MorphError::ModelDeck)? };
        solve_model.coords.clone_from(&coords);
        let (new_coords, failures, inverted) = loop {
            let load = scaled(&bc.load, damping);
            if !opts.in_process {
                std::fs::create_dir_all(&workdir).map_err(|e| MorphError::Io { path: workdir.clone(), source: e })?;
            }
            let job = SolveJob {
                name: &job_name,
                workdir: &workdir,
                model: &solve_model,
                model_deck: &deck,
                load: &load,
                normals: Some(&normals),
                limits: opts.limits,
            };
            let t = Instant::now();
            let u = solver.solve(&job).await.map_err(|source| MorphError::Solver { iteration, source })?;
            solver_seconds += t.elapsed().as_secs_f64();
            let moved: Vec<[f64; 3]> = coords.iter().zip(&u.u).map(|(x, d)| [x[0] + d[0], x[1] + d[1], x[2] + d[2]]).collect();
            let failures = super::quality::table4_failures(&moved, faces);
            let new_failures = failures.iter().filter(|f| !nominal_failures.contains(f)).count();
            let inverted = twinmorph_geom::inverted_elements(&coords, &moved, faces);
            let bad = params.quality_guard.enabled && (new_failures > 0 || !inverted.is_empty());
            if bad && retries < params.quality_guard.max_retries {
                tracing::warn!(
                    "iteration {iteration}: {new_failures} new Table-4 failures, {} inverted elements; redoing with boundary values × {}",
                    inverted.len(),
                    damping * params.quality_guard.damping
                );
                damping *= params.quality_guard.damping;
                retries += 1;
                continue;
            }
            break (moved, failures.len(), inverted.len());
        };
        coords = new_coords;
        normals = mesh_info::node_normals(&coords, faces);
        (max_edge, mean_edge) = mesh_info::edge_lengths(&coords, faces);
        current = problem.match_scan(&coords, &order, &normals, &mean_edge, cover);

        let record = IterationRecord {
            iteration,
            stage: stage_idx,
            after: current.stats,
            roles: RoleCounts::of(&bc.roles),
            quality_failures: failures,
            inverted,
            damped_retries: retries,
            damping_factor: damping,
            perimeters_only,
            max_prescribed: bc.load.max_magnitude() * damping,
            solver_seconds,
            closest_point_seconds: current.seconds,
            load_case_seconds,
            output_seconds: 0.0,
            total_seconds: 0.0,
        };
        tracing::info!(
            "iteration {iteration}: rms {:.5} max {:.5} mm, {} normal + {} vector BCs, solver {:.2}s",
            record.after.rms,
            record.after.max,
            record.roles.normal_bcs(),
            record.roles.perimeter_vector,
            solver_seconds
        );
        pb.set_message(format!("rms {:.4} mm, max {:.4} mm", record.after.rms, record.after.max));
        pb.inc(1);
        if record.after.rms < best.1 {
            best = (iteration, record.after.rms, coords.clone());
        }
        // Relaxing stages switch on by this iteration's result and stay on.
        let perimeters_reached = problem.perimeter_targets.iter().all(|&(i, t)| {
            let r = sub(t, coords[i as usize]);
            dot(r, r).sqrt() <= 0.05f64.max(0.1 * record.max_prescribed)
        });
        for (k, s) in params.relax.iter().enumerate() {
            active[k] = active[k]
                || match s.when {
                    Condition::MaxDistanceBelow(x) => record.after.max < x,
                    Condition::RmsBelow(x) => record.after.rms < x,
                    Condition::IterationAtLeast(it) => iteration + 1 >= it,
                    Condition::PerimetersReached => perimeters_reached,
                };
        }
        let signed = signed_distances(&current.matches, &coords, &normals, &mean_edge, cover);
        let view =
            IterationView { iteration, coords: &coords, normals: &normals, signed_distance: &signed, roles: &bc.roles, values: &bc.values };
        let t_out = Instant::now();
        (opts.on_iteration)(&view).map_err(|e| MorphError::Io { path: opts.out_dir.join("iterations"), source: e })?;
        let mut record = record;
        record.output_seconds = t_out.elapsed().as_secs_f64();
        record.total_seconds = t_iter.elapsed().as_secs_f64();
        records.push(record);
        Checkpoint {
            input_hash: opts.input_hash.clone(),
            coords: coords.clone(),
            records: records.clone(),
            active: active.clone(),
            best_iteration: best.0,
            best_rms: best.1,
            best_coords: best.2.clone(),
        }
        .save(&ckpt_dir)?;
        if current.stats.rms < params.epsilon {
            stop = StopReason::Converged;
        }
        stagnant = count_stagnant(&records, params.min_improvement);
    }
    if stop != StopReason::Converged && stagnant >= params.patience.max(1) && records.len() < params.max_iterations {
        stop = StopReason::Stagnated;
    }
    pb.finish_and_clear();
    let scan_to_model = scan_to_model(problem.scan.mesh(), &best.2, faces, cover);
    let node_max = records.get(best.0.max(1) - 1).map(|r| r.after.max).unwrap_or(initial.max);
    let mut warnings = problem.warnings.clone();
    if scan_to_model.max > 0.05 && scan_to_model.max > 5.0 * node_max {
        warnings.push(format!(
            "the scan deviates from the morphed surface by up to {:.3} mm between nodes (node distances are at most {:.4} mm): features smaller than the mesh resolution ({element_size:.2} mm) are not represented",
            scan_to_model.max, node_max
        ));
    }
    let report = MorphReport {
        solver: solver.id().to_string(),
        nodes: n,
        shell_elements: faces.len(),
        measured_nodes: problem.measured.iter().filter(|m| **m).count(),
        element_size,
        initial,
        initial_quality_failures: nominal_failures.len(),
        perimeters: problem.perimeter_summary.clone(),
        iterations: records,
        scan_to_model,
        warnings,
        best_iteration: best.0,
        stop,
        total_seconds: started.elapsed().as_secs_f64(),
    };
    Ok(MorphOutcome { report, coords: best.2 })
}

/// The iteration-0 view: the nominal model, no boundary conditions yet.
struct NominalView<'a> {
    coords: &'a [[f64; 3]],
    normals: &'a [[f64; 3]],
    signed: Vec<f64>,
    roles: Vec<NodeRole>,
    values: Vec<f64>,
}

impl NominalView<'_> {
    fn as_view(&self) -> IterationView<'_> {
        IterationView {
            iteration: 0,
            coords: self.coords,
            normals: self.normals,
            signed_distance: &self.signed,
            roles: &self.roles,
            values: &self.values,
        }
    }
}

fn nominal_view<'a>(
    problem: &Problem<'_>,
    coords: &'a [[f64; 3]],
    normals: &'a [[f64; 3]],
    mean_edge: &[f64],
    m: &Matches,
    cover: f64,
) -> NominalView<'a> {
    let signed = signed_distances(&m.matches, coords, normals, mean_edge, cover);
    let roles = (0..coords.len())
        .map(|i| match (problem.measured[i], signed[i].is_finite()) {
            (false, _) => NodeRole::NotMeasured,
            (true, false) => NodeRole::Uncovered,
            (true, true) => NodeRole::Unassigned,
        })
        .collect();
    NominalView { coords, normals, signed, roles, values: vec![0.0; coords.len()] }
}

/// Signed node-to-scan distance along the node normal; NaN where not measured or not covered.
fn signed_distances(matches: &[Option<ScanMatch>], coords: &[[f64; 3]], normals: &[[f64; 3]], mean_edge: &[f64], cover: f64) -> Vec<f64> {
    (0..coords.len())
        .map(|i| match &matches[i] {
            Some(m) if m.distance <= cover && !boundary::is_uncovered(m, coords[i], mean_edge[i]) => {
                dot(sub(m.point, coords[i]), normals[i])
            }
            _ => f64::NAN,
        })
        .collect()
}

/// Distances of the scan vertices within `cover` to the FE surface (quads split in two).
fn scan_to_model(scan: &twinmorph_geom::TriMesh, coords: &[[f64; 3]], faces: &[Vec<u32>], cover: f64) -> DistanceStats {
    let mut tris = Vec::with_capacity(faces.len() * 2);
    for f in faces {
        tris.push([f[0], f[1], f[2]]);
        if f.len() == 4 {
            tris.push([f[0], f[2], f[3]]);
        }
    }
    let Some(fe) = twinmorph_geom::TriMesh::new(coords.to_vec(), tris) else {
        return DistanceStats::default();
    };
    let bvh = BvhIndex::build(&fe);
    let order = QueryOrder::morton(&scan.vertices);
    let hits = bvh.closest_batch(&scan.vertices, &order, &QueryOptions { max_dist: cover }, None, true);
    let samples: Vec<(f64, f64)> = hits.iter().flatten().map(|h| (h.distance, 0.0)).collect();
    DistanceStats::from_samples(&samples)
}

/// Do the perimeters still have to move much farther than the interior (a large lateral
/// shift)? Max perimeter move > element size and > 2 × the median node-to-scan distance.
fn perimeters_lag(perimeter: &[(u32, [f64; 3])], matches: &[Option<ScanMatch>], on_perimeter: &[bool], h: f64) -> bool {
    let max_move = perimeter.iter().map(|(_, v)| dot(*v, *v).sqrt()).fold(0.0, f64::max);
    let mut d: Vec<f64> =
        matches.iter().enumerate().filter(|(i, _)| !on_perimeter[*i]).filter_map(|(_, m)| m.map(|m| m.distance)).collect();
    if d.is_empty() || max_move <= h {
        return false;
    }
    let mid = d.len() / 2;
    let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    max_move > 2.0 * median
}

/// Trailing iterations whose RMS improved by less than `min_improvement` (relative) on the best before them.
fn count_stagnant(records: &[IterationRecord], min_improvement: f64) -> usize {
    let mut best = f64::INFINITY;
    let mut stagnant = 0;
    for r in records {
        if r.after.rms < best * (1.0 - min_improvement) {
            stagnant = 0;
        } else {
            stagnant += 1;
        }
        best = best.min(r.after.rms);
    }
    stagnant
}

fn progress_bar(show: bool, len: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template("morph {bar:30} {pos}/{len} iterations  {msg}") {
        pb.set_style(style);
    }
    pb
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(rms: f64) -> IterationRecord {
        IterationRecord {
            iteration: 0,
            stage: 0,
            after: DistanceStats { rms, ..Default::default() },
            roles: RoleCounts::default(),
            quality_failures: 0,
            inverted: 0,
            damped_retries: 0,
            damping_factor: 1.0,
            perimeters_only: false,
            max_prescribed: 0.0,
            solver_seconds: 0.0,
            closest_point_seconds: 0.0,
            load_case_seconds: 0.0,
            output_seconds: 0.0,
            total_seconds: 0.0,
        }
    }

    #[test]
    fn stagnation_counts_trailing_non_improving_iterations() {
        let r: Vec<_> = [1.0, 0.5, 0.49, 0.6].iter().map(|&x| rec(x)).collect();
        assert_eq!(count_stagnant(&r, 0.05), 2);
        assert_eq!(count_stagnant(&r[..2], 0.05), 0);
    }
}
