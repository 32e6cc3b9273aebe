//! The morph loop's pure step (Algorithm 1 lines 13–28): the stage in force, the load case, the
//! quality guard's verdict on a solve, the stage switch, the stop rule and the final report.

use crate::boundary::{self, Boundary, BoundaryInputs, NodeGeometry, NodeRole, ScanMatch};
use crate::mesh_info;
use crate::params::{Condition, MorphParams, StageValues};
use crate::problem::{covered_sample, signed_distances, Matches, Problem, MIN_COVERED_FRACTION};
use crate::report::*;
use crate::scan_to_model::{node_regions, scan_to_model, stride_for, ModelIndex, Region, ScanToModel};
use crate::{fill, two_sided};
use std::collections::HashSet;
use twinmorph_fe::{LoadCase, Prescribed};
use twinmorph_geom::vec::{add, dist, dot, sub};
use twinmorph_geom::{ClosestPoint, QueryOrder};

/// Why a morph cannot start: the scan does not cover the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoverageError {
    #[error("the scan covers none of the measured nodes (closest points are all farther than {search} mm or on the scan's outline): wrong scan, units or alignment?")]
    NoCoverage { search: f64 },
    #[error("the scan covers only {covered} of {measured} measured nodes (within {search} mm, off its outline): the rest would move by the FE solution alone. Wrong scan, units or alignment? If only part of the model was scanned, name its element sets with --measured")]
    LowCoverage { covered: usize, measured: usize, search: f64 },
}

/// Node normals and local element sizes of the surface at some coordinates.
#[derive(Debug, Clone)]
pub struct Geometry {
    pub normals: Vec<[f64; 3]>,
    pub max_edge: Vec<f64>,
    pub mean_edge: Vec<f64>,
    /// A node on each side of the nodes on sharp folds.
    pub folds: Vec<Option<[u32; 2]>>,
}

impl Geometry {
    pub fn of(coords: &[[f64; 3]], faces: &[Vec<u32>]) -> Geometry {
        let (max_edge, mean_edge) = mesh_info::edge_lengths(coords, faces);
        Geometry { normals: mesh_info::node_normals(coords, faces), max_edge, mean_edge, folds: mesh_info::fold_partners(coords, faces) }
    }
}

/// The best iteration so far (lowest RMS; 0 = the nominal model).
#[derive(Debug, Clone, PartialEq)]
pub struct Best {
    pub iteration: usize,
    pub rms: f64,
    pub coords: Vec<[f64; 3]>,
}

/// What is changed for the rest of the morph after an iteration made the fixed set worse:
/// first the perimeter vectors go, then the class (c) normal BCs move by steps of at most the
/// class (b) bound (dropped whole, the far nodes never came in), then, when the fit got worse,
/// the removed rows take BCs too (the free rim of a small covered patch swings it about).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Suspects {
    pub perimeters: bool,
    pub far_normals: bool,
    pub removed_rows: bool,
}

/// What changes from iteration to iteration; a checkpoint saves exactly this.
#[derive(Debug, Clone, PartialEq)]
pub struct MorphState {
    pub coords: Vec<[f64; 3]>,
    pub records: Vec<IterationRecord>,
    /// Relaxing stages switched on (they stay on).
    pub active: Vec<bool>,
    pub best: Best,
    pub suspects: Suspects,
    /// The distance b of each node's normal BC in the last two iterations, newest first.
    pub previous: Vec<[f64; 2]>,
    /// The coordinates where the two-sided fit began (empty before): its tether.
    pub anchor: Vec<[f64; 3]>,
}

/// Share of the fixed set that may lose coverage in one iteration before it is rolled back.
pub const MAX_LOST_SHARE: f64 = 0.1;

/// A converged morph iterates on while its largest node-to-scan distance exceeds this many
/// epsilons (the RMS bound) and still improves.
pub const CONVERGED_MAX_FACTOR: f64 = 5.0;

/// Relative rise of the fixed set's RMS in one iteration that rolls it back.
pub const MAX_RMS_RISE: f64 = 0.02;

/// The moves of the two-sided fit: along the scan for interior nodes (`None` where a node keeps
/// its normal BC, zero where it is held in place), and the perimeter vectors that replace the
/// registered ones of the perimeter nodes that slide.
#[derive(Debug, Clone, Default)]
struct Slides {
    steps: Vec<Option<[f64; 3]>>,
    perimeter: Vec<(u32, [f64; 3])>,
}

/// One iteration's load case and how it was made.
#[derive(Debug, Clone)]
pub struct IterationPlan {
    pub iteration: usize,
    /// Index of the relaxing stage in force (0 = initial values).
    pub stage_index: usize,
    pub stage: StageValues,
    pub boundary: Boundary,
    /// Only the perimeters are prescribed (a large lateral shift still to be made).
    pub perimeters_only: bool,
    /// Normal BCs made full vectors to hold rigid-body modes.
    pub restrained: usize,
    /// Matches kept to their own sheet's scan part ([`Matches::strays`]).
    pub strays: usize,
}

/// A solve's displacements applied, and what the quality guard finds in the result.
#[derive(Debug, Clone)]
pub struct Attempt {
    pub coords: Vec<[f64; 3]>,
    /// Faces failing Table 4, and those of them that the nominal model passes.
    pub failures: usize,
    pub new_failures: usize,
    pub inverted: usize,
}

/// The accepted solve of an iteration: its attempt and the damping that led to it.
#[derive(Debug, Clone)]
pub struct Solved {
    pub attempt: Attempt,
    pub retries: usize,
    pub damping: f64,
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

/// The per-node fields of an iteration, owned (the nominal state has no boundary conditions).
pub struct IterationFields {
    pub signed_distance: Vec<f64>,
    pub roles: Vec<NodeRole>,
    pub values: Vec<f64>,
}

impl IterationFields {
    pub fn view<'a>(&'a self, iteration: usize, coords: &'a [[f64; 3]], normals: &'a [[f64; 3]]) -> IterationView<'a> {
        IterationView { iteration, coords, normals, signed_distance: &self.signed_distance, roles: &self.roles, values: &self.values }
    }
}

/// The fixed context of one morph: the problem, its parameters and what follows from them.
pub struct Morph<'p, 'a> {
    pub problem: &'p Problem<'a>,
    pub params: &'p MorphParams,
    /// Median element edge of the nominal surface.
    pub element_size: f64,
    /// Query order of the model's nodes for closest-point batches.
    pub order: QueryOrder,
    /// Nodes farther than this from the scan are not covered (the statistics leave them out);
    /// the initial stage's search distance. Each stage filters by its own `search_distance`.
    pub coverage_distance: f64,
    nominal_failures: HashSet<u32>,
    /// The nodes covered at iteration 0: every iteration is judged on them.
    pub fixed: Vec<bool>,
    regions: Vec<Region>,
    /// The scan vertices that triangles use (scan-to-model is measured on them).
    scan_points: Vec<[f64; 3]>,
    /// The model's closest-point tree at its nominal coordinates, refitted per measure.
    model_index: ModelIndex,
    pub nominal_geometry: Geometry,
    pub nominal: Matches,
    /// The two outline neighbours of each node on the model's outline (where it has two).
    outline_neighbours: Vec<Option<[u32; 2]>>,
}

impl<'p, 'a> Morph<'p, 'a> {
    /// Match the nominal model to the scan; refuse a scan that covers too little of it.
    pub fn new(problem: &'p Problem<'a>, params: &'p MorphParams) -> Result<Self, CoverageError> {
        let coords = &problem.model.coords;
        let faces = &problem.faces;
        let order = QueryOrder::morton(coords);
        let coverage_distance = params.initial.search_distance;
        let nominal_geometry = Geometry::of(coords, faces);
        let nominal = problem.match_scan(coords, &order, &nominal_geometry, coverage_distance);
        let covered = nominal.stats.covered;
        if covered == 0 {
            return Err(CoverageError::NoCoverage { search: coverage_distance });
        }
        let measured = problem.measured.iter().filter(|m| **m).count();
        if (covered as f64) < MIN_COVERED_FRACTION * measured as f64 {
            return Err(CoverageError::LowCoverage { covered, measured, search: coverage_distance });
        }
        let g = &nominal_geometry;
        let fixed = (0..coords.len())
            .map(|i| {
                let m = nominal.matches[i].as_ref();
                m.and_then(|m| covered_sample(m, coords[i], g.normals[i], g.mean_edge[i], coverage_distance)).is_some()
            })
            .collect();
        let mesh = problem.scan.mesh();
        let used = mesh.used_vertices();
        let scan_points: Vec<[f64; 3]> = mesh.vertices.iter().zip(&used).filter(|(_, &u)| u).map(|(p, _)| *p).collect();
        let model_index = ModelIndex::new(coords, faces, scan_points.len());
        Ok(Morph {
            outline_neighbours: outline_neighbours(coords.len(), faces),
            fixed,
            regions: node_regions(coords, faces),
            scan_points,
            model_index,
            problem,
            params,
            element_size: mesh_info::median_edge(coords, faces),
            order,
            coverage_distance,
            nominal_failures: crate::quality::table4_failures(coords, faces).into_iter().collect(),
            nominal_geometry,
            nominal,
        })
    }

    /// The state before the first iteration.
    pub fn start(&self) -> MorphState {
        let coords = self.problem.model.coords.clone();
        let best = Best { iteration: 0, rms: self.nominal.stats.rms, coords: coords.clone() };
        MorphState {
            coords,
            records: Vec::new(),
            active: vec![false; self.params.relax.len()],
            best,
            suspects: Suspects::default(),
            previous: Vec::new(),
            anchor: Vec::new(),
        }
    }

    /// Can `state` (from a checkpoint) continue this morph? Says why not.
    pub fn fits(&self, state: &MorphState) -> Result<(), String> {
        if state.active.len() != self.params.relax.len() || state.best.iteration > state.records.len() {
            return Err("its relax flags or best iteration do not fit its parameters".into());
        }
        if state.coords.len() != self.problem.model.coords.len() || state.best.coords.len() != state.coords.len() {
            return Err("its node count does not fit the model".into());
        }
        Ok(())
    }

    pub fn match_scan(&self, coords: &[[f64; 3]], geometry: &Geometry) -> Matches {
        self.problem.match_scan(coords, &self.order, geometry, self.coverage_distance)
    }

    /// The surface geometry and scan matches at `coords`; at the nominal coordinates, those
    /// [`Morph::new`] found (a fresh morph's first iteration starts there).
    pub fn geometry_and_matches(&self, coords: &[[f64; 3]]) -> (Geometry, Matches) {
        if coords == self.problem.model.coords.as_slice() {
            return (self.nominal_geometry.clone(), self.nominal.clone());
        }
        let geometry = Geometry::of(coords, &self.problem.faces);
        let matches = self.match_scan(coords, &geometry);
        (geometry, matches)
    }

    /// The iteration to run next, or `None` when the morph has stopped.
    pub fn next_iteration(&self, state: &MorphState) -> Option<usize> {
        let p = self.params;
        let settled = self.rms_met(state) && state.records.last().is_none_or(|r| r.after.max <= CONVERGED_MAX_FACTOR * p.epsilon);
        let go =
            state.records.len() < p.max_iterations && !settled && count_stagnant(&state.records, p.min_improvement) < p.patience.max(1);
        go.then_some(state.records.len() + 1)
    }

    /// Is the RMS below epsilon, over the fixed set and the nodes covered now (one that came
    /// under the scan has had no BC yet)? Then the morph has converged; it goes on while the
    /// largest distance can still come down.
    fn rms_met(&self, state: &MorphState) -> bool {
        match state.records.last() {
            Some(r) => r.fixed.rms < self.params.epsilon && r.after.rms < self.params.epsilon,
            None => self.nominal.stats.rms < self.params.epsilon,
        }
    }

    pub fn stop_reason(&self, state: &MorphState) -> StopReason {
        let p = self.params;
        if self.rms_met(state) {
            StopReason::Converged
        } else if count_stagnant(&state.records, p.min_improvement) >= p.patience.max(1) && state.records.len() < p.max_iterations {
            StopReason::Stagnated
        } else {
            StopReason::IterationLimit
        }
    }

    /// The stage values in force after `active` stages switched on.
    pub fn stage(&self, active: &[bool]) -> (usize, StageValues) {
        let mut v = self.params.initial.clone();
        let mut idx = 0;
        for (k, s) in self.params.relax.iter().enumerate() {
            if active[k] {
                s.apply(&mut v);
                idx = k + 1;
            }
        }
        (idx, v)
    }

    /// Build the next iteration's load case (Algorithm 1 lines 16–23) at the state's coordinates.
    pub fn plan(&self, state: &MorphState, geometry: &Geometry, current: &Matches) -> IterationPlan {
        let problem = self.problem;
        let coords = &state.coords;
        let (stage_index, mut stage) = self.stage(&state.active);
        let far_step = state.suspects.far_normals.then(|| stage.class_b.upper.unwrap_or(f64::INFINITY));
        if state.suspects.removed_rows {
            (stage.remove_rows, stage.outline_rows) = (0, 0);
        }
        // the rows next to a perimeter are left to its vector BCs; without them they take BCs
        if state.suspects.perimeters {
            stage.remove_rows = 0;
        }
        let uncovered = self.uncovered(coords, geometry, current, &stage);
        let blocked = self.blocked_rows(&uncovered, &stage);
        let perimeter = if state.suspects.perimeters { Vec::new() } else { self.perimeter_vectors(coords, &stage) };
        let perimeters_only = self.params.perimeters.perimeters_first
            && perimeters_lag(&perimeter, &current.matches, &problem.fe_perimeter, self.element_size);
        let nobody = vec![false; coords.len()];
        let slides = if stage.two_sided && !perimeters_only { self.slides(state, geometry, current) } else { Slides::default() };
        let fill = if stage.fitted_fill && !perimeters_only {
            self.fill_values(coords, geometry, current, &stage, &uncovered)
        } else {
            Vec::new()
        };
        let slid: std::collections::HashMap<u32, [f64; 3]> = slides.perimeter.iter().copied().collect();
        let perimeter: Vec<(u32, [f64; 3])> = perimeter.into_iter().map(|(i, v)| (i, slid.get(&i).copied().unwrap_or(v))).collect();
        let inputs = BoundaryInputs {
            geometry: NodeGeometry { coords, normals: &geometry.normals, max_edge: &geometry.max_edge, mean_edge: &geometry.mean_edge },
            matches: &current.matches,
            folds: &current.folds,
            measured: if perimeters_only { &nobody } else { &problem.measured },
            blocked: &blocked,
            perimeter: &perimeter,
            element_size: self.element_size,
            previous: &state.previous,
            far_step,
            tangential: &slides.steps,
            fill: &fill,
        };
        let mut boundary = boundary::build(&inputs, &stage);
        boundary.sliding += slides.perimeter.len();
        boundary.max_slide = slides.perimeter.iter().map(|p| twinmorph_geom::vec::norm(p.1)).fold(boundary.max_slide, f64::max);
        let restrained = crate::restraint::ensure_restrained(problem.model, coords, &mut boundary.load)
            + crate::restraint::hold_weak_modes(problem.model, coords, &mut boundary.load);
        IterationPlan {
            iteration: state.records.len() + 1,
            stage_index,
            stage,
            boundary,
            perimeters_only,
            restrained,
            strays: current.strays,
        }
    }

    /// The fitted fill's normal BC values (along each node's normal now) for the uncovered
    /// measured nodes, from the offsets of the covered nodes' matches from the nominal surface
    /// (sliding nodes included: a node's offset is measured as the fill's is applied).
    fn fill_values(
        &self,
        coords: &[[f64; 3]],
        geometry: &Geometry,
        current: &Matches,
        stage: &StageValues,
        uncovered: &[bool],
    ) -> Vec<Option<f64>> {
        let (nominal, n0) = (&self.problem.model.coords, &self.nominal_geometry.normals);
        let uncovered: Vec<usize> = (0..coords.len()).filter(|&i| uncovered[i]).collect();
        if uncovered.is_empty() {
            return Vec::new();
        }
        let on_scan =
            |i: usize| current.matches[i].filter(|m| self.problem.measured[i] && m.distance <= stage.search_distance && !m.on_boundary);
        let samples: Vec<fill::Sample> = (0..coords.len())
            .filter_map(|i| on_scan(i).map(|m| (i, m)))
            .map(|(i, m)| fill::Sample { at: nominal[i], normal: n0[i], offset: dot(sub(m.point, nominal[i]), n0[i]) })
            .collect();
        let queries: Vec<_> = uncovered.iter().map(|&i| (nominal[i], n0[i])).collect();
        let predicted = fill::predicted_offsets(&samples, &queries, self.element_size);
        let mut values = vec![None; coords.len()];
        for (&i, offset) in uncovered.iter().zip(predicted) {
            let along = dot(geometry.normals[i], n0[i]);
            values[i] = offset.filter(|_| along.abs() >= 0.5).map(|o| (o - dot(sub(coords[i], nominal[i]), n0[i])) / along);
        }
        values
    }

    /// The measured nodes the scan does not cover in this stage: no match within its search
    /// distance, or one beside the scan's outline.
    fn uncovered(&self, coords: &[[f64; 3]], geometry: &Geometry, current: &Matches, stage: &StageValues) -> Vec<bool> {
        (0..coords.len())
            .map(|i| {
                self.problem.measured[i]
                    && match &current.matches[i] {
                        None => true,
                        Some(m) => m.distance > stage.search_distance || boundary::is_uncovered(m, coords[i], geometry.mean_edge[i]),
                    }
            })
            .collect()
    }

    /// Rows near FE perimeters and near the scan's coverage outline get no normal BCs.
    fn blocked_rows(&self, uncovered: &[bool], stage: &StageValues) -> Vec<bool> {
        let problem = self.problem;
        let faces = &problem.faces;
        let n = uncovered.len();
        let near_outline =
            if stage.outline_rows > 0 { mesh_info::within_rows(uncovered, stage.outline_rows, faces) } else { vec![false; n] };
        let open: Vec<bool> = (0..n).map(|i| problem.measured[i] && !uncovered[i] && !near_outline[i]).collect();
        let near_perimeter = self.perimeter_rows(&open, stage.remove_rows);
        (0..n).map(|i| near_perimeter[i] || near_outline[i]).collect()
    }

    /// The nodes within `rows` of an FE perimeter, with fewer rows in a part where `rows`
    /// would leave none of its `open` nodes (a strip four elements wide): it gets some BCs.
    fn perimeter_rows(&self, open: &[bool], rows: usize) -> Vec<bool> {
        let faces = &self.problem.faces;
        let n = open.len();
        // no rows removed: a perimeter node under the scan takes a BC like any other
        let within = |r: usize| if r == 0 { vec![false; n] } else { mesh_info::within_rows(&self.problem.fe_perimeter, r, faces) };
        let mut blocked = within(rows);
        let (face_part, parts) = twinmorph_geom::topo::face_components(faces, n);
        let mut part = vec![usize::MAX; n];
        for (f, &c) in faces.iter().zip(&face_part) {
            f.iter().for_each(|&v| part[v as usize] = c as usize);
        }
        for fewer in (0..rows).rev() {
            let mut held = vec![false; parts];
            (0..n).filter(|&i| open[i] && !blocked[i] && part[i] < parts).for_each(|i| held[part[i]] = true);
            let starved: Vec<bool> = (0..parts).map(|c| !held[c]).collect();
            if !starved.contains(&true) {
                break;
            }
            let mask = within(fewer);
            (0..n).filter(|&i| part[i] < parts && starved[part[i]]).for_each(|i| blocked[i] = mask[i]);
        }
        blocked
    }

    /// The registered perimeter moves still to be made, weighted by the stage's weight function.
    fn perimeter_vectors(&self, coords: &[[f64; 3]], stage: &StageValues) -> Vec<(u32, [f64; 3])> {
        let weighted = self.params.perimeters.weighted;
        self.problem
            .perimeter_targets
            .iter()
            .map(|&(i, target)| {
                let r = sub(target, coords[i as usize]);
                let w = if weighted { stage.weight.weight(dot(r, r).sqrt(), self.element_size) } else { 1.0 };
                (i, [r[0] * w, r[1] * w, r[2] * w])
            })
            .collect()
    }

    /// The two-sided fit's moves for the measured nodes where the facets turn, from the scan
    /// points near them, with the covered nodes at their matches (where this iteration's
    /// normal BCs take them). An interior node's move goes from its match to the scan point
    /// nearest its step; a perimeter node that has reached its target slides along the outline.
    fn slides(&self, state: &MorphState, geometry: &Geometry, current: &Matches) -> Slides {
        let problem = self.problem;
        let on_scan =
            |i: usize| current.matches[i].filter(|m| problem.measured[i] && m.distance <= self.coverage_distance && !m.on_boundary);
        let projected: Vec<[f64; 3]> = (0..state.coords.len()).map(|i| on_scan(i).map_or(state.coords[i], |m| m.point)).collect();
        let targets: std::collections::HashMap<u32, [f64; 3]> = problem.perimeter_targets.iter().copied().collect();
        // reached when the fit began (its slides move the node off the target on purpose), and
        // not at a sharp corner of the outline or the end of a fold, which stay where they are
        let slides_along = |i: usize| {
            let at = state.anchor.get(i).unwrap_or(&state.coords[i]);
            let Some([a, b]) = self.outline_neighbours[i] else { return false };
            let (x, pa, pb) = (state.coords[i], state.coords[a as usize], state.coords[b as usize]);
            let corner = twinmorph_geom::vec::angle(sub(x, pa), sub(pb, x)) > two_sided::FOLD_TURN.to_radians();
            !corner
                && geometry.folds[i].is_none()
                && targets.get(&(i as u32)).is_some_and(|t| dist(*t, *at) <= two_sided::REACHED_SHARE * geometry.mean_edge[i])
        };
        let tris = self.model_index.triangles();
        let turning = two_sided::turning_nodes(&projected, tris, &geometry.normals);
        let perimeters = !state.suspects.perimeters;
        let held = |i: usize| on_scan(i).is_some() || (perimeters && targets.contains_key(&(i as u32)));
        let free: Vec<bool> = (0..projected.len()).map(|i| !held(i)).collect();
        let near_free = mesh_info::within_rows(&free, two_sided::FREE_ROWS, &problem.faces);
        let take: Vec<bool> = (0..projected.len())
            .map(|i| {
                let eligible = if problem.fe_perimeter[i] { perimeters && slides_along(i) } else { on_scan(i).is_some() };
                turning[i] && problem.measured[i] && !near_free[i] && eligible
            })
            .collect();
        let taken: Vec<[f64; 3]> = projected.iter().zip(&take).filter(|(_, t)| **t).map(|(x, _)| *x).collect();
        let Some((lo, hi)) = twinmorph_geom::vec::bbox(&taken) else { return Slides::default() };
        let reach = 2.0 * self.element_size;
        let near = |p: &[f64; 3]| (0..3).all(|k| p[k] >= lo[k] - reach && p[k] <= hi[k] + reach);
        let points: Vec<[f64; 3]> = self.scan_points.iter().filter(|p| near(p)).copied().collect();
        let Some(hits) = self.model_index.inner_hits(&points, &projected) else { return Slides::default() };
        let inputs = two_sided::Inputs {
            coords: &projected,
            tris,
            normals: &geometry.normals,
            mean_edge: &geometry.mean_edge,
            anchor: &state.anchor,
        };
        let steps = two_sided::tangential_steps(&points, &hits, &inputs, &take);
        let holdable: Vec<bool> = (0..projected.len()).map(|i| on_scan(i).is_some() && !near_free[i]).collect();
        self.onto_scan(&steps, &projected, &state.coords, &holdable)
    }

    /// The fit's `steps` (taken at `projected`) made moves onto the scan: an interior node's from
    /// its match, a perimeter node's along its outline edges; the `holdable` nodes next to a
    /// moving one hold their place along the surface (dragged along by the FE, they would leave
    /// a curved scan).
    fn onto_scan(&self, steps: &[[f64; 3]], projected: &[[f64; 3]], coords: &[[f64; 3]], holdable: &[bool]) -> Slides {
        let problem = self.problem;
        let opts = twinmorph_geom::QueryOptions::default();
        let onto = |p: [f64; 3]| problem.scan.closest(p, &opts, None).map(|h| h.point);
        let moving: Vec<bool> = steps.iter().map(|s| *s != [0.0; 3]).collect();
        let ring = mesh_info::within_rows(&moving, 1, &problem.faces);
        let mut moves = vec![None; steps.len()];
        let mut perimeter = Vec::new();
        for i in 0..steps.len() {
            let from = projected[i];
            if !moving[i] {
                moves[i] = (ring[i] && holdable[i]).then_some([0.0; 3]);
            } else if let Some([a, b]) = self.outline_neighbours[i].filter(|_| problem.fe_perimeter[i]) {
                // toward the outline neighbour the step points to
                let Some(d) = twinmorph_geom::vec::normalize(sub(projected[b as usize], projected[a as usize])) else { continue };
                let s = dot(steps[i], d);
                let Some(u) = twinmorph_geom::vec::normalize(sub(projected[if s > 0.0 { b } else { a } as usize], from)) else { continue };
                let to = add(from, u.map(|c| c * s.abs()));
                perimeter.push((i as u32, sub(onto(to).unwrap_or(to), coords[i])));
            } else {
                moves[i] = onto(add(from, steps[i])).map(|p| sub(p, from));
            }
        }
        Slides { steps: moves, perimeter }
    }

    /// Apply a solve's displacements `u` to `coords` and judge the result.
    pub fn attempt(&self, coords: &[[f64; 3]], u: &[[f64; 3]]) -> Attempt {
        let faces = &self.problem.faces;
        let moved: Vec<[f64; 3]> = coords.iter().zip(u).map(|(x, d)| [x[0] + d[0], x[1] + d[1], x[2] + d[2]]).collect();
        let failures = crate::quality::table4_failures(&moved, faces);
        let new_failures = failures.iter().filter(|f| !self.nominal_failures.contains(f)).count();
        let inverted = twinmorph_geom::inverted_elements(coords, &moved, faces).len();
        Attempt { coords: moved, failures: failures.len(), new_failures, inverted }
    }

    /// Does the quality guard send this attempt back, to be redone with damped values?
    pub fn redo(&self, attempt: &Attempt, retries: usize) -> bool {
        let g = &self.params.quality_guard;
        g.enabled && (attempt.new_failures > 0 || attempt.inverted > 0) && retries < g.max_retries
    }

    /// The record of an iteration (timings zero; the caller measures them).
    pub fn record(&self, plan: &IterationPlan, solved: &Solved, geometry: &Geometry, after: &Matches) -> IterationRecord {
        let (fixed, fixed_lost) = self.fixed_stats(&solved.attempt.coords, geometry, after);
        let stride = stride_for(self.scan_points.len(), ITERATION_SCAN_SAMPLE);
        let scan_to_model = self.scan_to_model(&solved.attempt.coords, stride).over_model;
        IterationRecord {
            iteration: plan.iteration,
            stage: plan.stage_index,
            after: after.stats,
            fixed,
            fixed_lost,
            rolled_back: Vec::new(),
            scan_to_model,
            roles: RoleCounts::of(&plan.boundary.roles),
            quality_failures: solved.attempt.failures,
            inverted: solved.attempt.inverted,
            damped_retries: solved.retries,
            oscillating: plan.boundary.oscillating,
            sliding: plan.boundary.sliding,
            max_slide: plan.boundary.max_slide * solved.damping,
            strays: plan.strays,
            damping_factor: solved.damping,
            perimeters_only: plan.perimeters_only,
            max_prescribed: plan.boundary.load.max_magnitude() * solved.damping,
            solver_seconds: 0.0,
            closest_point_seconds: 0.0,
            load_case_seconds: 0.0,
            output_seconds: 0.0,
            total_seconds: 0.0,
        }
    }

    /// Distances over the nodes of the fixed set still covered at `coords`, and how many of it
    /// lost coverage: those lie beside the scan's outline now, where no distance to the scan
    /// measures their fit.
    pub fn fixed_stats(&self, coords: &[[f64; 3]], geometry: &Geometry, matches: &Matches) -> (DistanceStats, usize) {
        let kept: Vec<(f64, f64)> = (0..coords.len())
            .filter(|&i| self.fixed[i])
            .filter_map(|i| {
                let m = matches.matches[i].as_ref()?;
                covered_sample(m, coords[i], geometry.normals[i], geometry.mean_edge[i], self.coverage_distance)
            })
            .collect();
        let lost = self.fixed.iter().filter(|f| **f).count() - kept.len();
        // a set lost whole is at the coverage distance, never a perfect fit
        let samples = if kept.is_empty() { vec![(self.coverage_distance, 0.0); lost] } else { kept };
        (DistanceStats::from_samples(&samples), lost)
    }

    /// Is this attempt to be rolled back, and redone how ([`Suspects`])? `None`: keep it. The
    /// fixed set's RMS must not rise and no more than [`MAX_LOST_SHARE`] of it lose coverage.
    pub fn suspect(&self, state: &MorphState, plan: &IterationPlan, record: &IterationRecord) -> Option<(Suspects, String)> {
        let before = state.records.last().map_or(self.nominal.stats.rms, |r| r.fixed.rms);
        let fixed = self.fixed.iter().filter(|f| **f).count();
        let rose = record.fixed.rms > before * (1.0 + MAX_RMS_RISE);
        let why = if rose {
            format!("RMS over the fixed set rose from {before:.4} to {:.4} mm", record.fixed.rms)
        } else if record.fixed_lost as f64 > MAX_LOST_SHARE * fixed as f64 {
            format!("{} of the {fixed} nodes covered at the start lost coverage", record.fixed_lost)
        } else {
            return None;
        };
        let mut next = state.suspects;
        let had_perimeters = plan.boundary.roles.contains(&NodeRole::PerimeterVector);
        let had_far = plan.boundary.roles.contains(&NodeRole::NormalClassC);
        // a free rim swings about and spoils the fit; it does not slide off the scan
        let had_rows = rose && plan.boundary.roles.contains(&NodeRole::FilteredRows);
        let redo = if had_perimeters && !next.perimeters {
            next.perimeters = true;
            "without the perimeter vector BCs".to_string()
        } else if had_far && !next.far_normals {
            next.far_normals = true;
            let step = plan.stage.class_b.upper.unwrap_or(f64::INFINITY);
            format!("with the class (c) normal BCs limited to {step} mm steps")
        } else if had_rows && !next.removed_rows {
            next.removed_rows = true;
            "with BCs in the removed rows too".to_string()
        } else {
            return None;
        };
        Some((next, format!("{why}: redone {redo}")))
    }

    /// The per-node fields after an iteration.
    pub fn fields(&self, plan: &IterationPlan, coords: &[[f64; 3]], geometry: &Geometry, after: &Matches) -> IterationFields {
        IterationFields {
            signed_distance: signed_distances(&after.matches, coords, &geometry.normals, &geometry.mean_edge, self.coverage_distance),
            roles: plan.boundary.roles.clone(),
            values: plan.boundary.values.clone(),
        }
    }

    /// The per-node fields of the nominal model (iteration 0).
    pub fn nominal_fields(&self) -> IterationFields {
        let coords = &self.problem.model.coords;
        let g = &self.nominal_geometry;
        let signed = signed_distances(&self.nominal.matches, coords, &g.normals, &g.mean_edge, self.coverage_distance);
        let roles = (0..coords.len())
            .map(|i| match (self.problem.measured[i], signed[i].is_finite()) {
                (false, _) => NodeRole::NotMeasured,
                (true, false) => NodeRole::Uncovered,
                (true, true) => NodeRole::Unassigned,
            })
            .collect();
        IterationFields { signed_distance: signed, roles, values: vec![0.0; coords.len()] }
    }

    /// Take a finished iteration into the state: its coordinates, the best iteration, the
    /// relaxing stages that its result switches on (they stay on), and its BCs' distances.
    pub fn advance(&self, state: &mut MorphState, plan: &IterationPlan, coords: Vec<[f64; 3]>, record: IterationRecord) {
        state.coords = coords;
        let older = |i: usize| state.previous.get(i).map_or(0.0, |p| p[0]);
        let previous = plan.boundary.distances.iter().enumerate().map(|(i, &b)| [b, older(i)]).collect();
        state.previous = previous;
        if record.fixed.rms < state.best.rms {
            state.best = Best { iteration: record.iteration, rms: record.fixed.rms, coords: state.coords.clone() };
        }
        let perimeters_reached = self.problem.perimeter_targets.iter().all(|&(i, t)| {
            let r = sub(t, state.coords[i as usize]);
            dot(r, r).sqrt() <= 0.05f64.max(0.1 * record.max_prescribed)
        });
        for (k, s) in self.params.relax.iter().enumerate() {
            state.active[k] = state.active[k]
                || match s.when {
                    Condition::MaxDistanceBelow(x) => record.after.max < x,
                    Condition::RmsBelow(x) => record.after.rms < x,
                    Condition::IterationAtLeast(it) => record.iteration + 1 >= it,
                    Condition::PerimetersReached => perimeters_reached,
                };
        }
        if state.anchor.is_empty() && self.stage(&state.active).1.two_sided {
            state.anchor = state.coords.clone();
        }
        state.records.push(record);
    }

    /// The report of a stopped morph (`total_seconds` zero; the caller measures it).
    pub fn report(&self, state: &MorphState, solver: &str) -> MorphReport {
        let problem = self.problem;
        let initial = self.nominal.stats;
        let regions = self.scan_to_model(&state.best.coords, 1);
        let scan_to_model = regions.over_model;
        let node_max = state.records.get(state.best.iteration.max(1) - 1).map(|r| r.after.max).unwrap_or(initial.max);
        let moves = self.moves(&state.best.coords);
        let mut warnings = problem.warnings.clone();
        let mut located = Vec::new();
        if moves.uncovered_nodes > 0 {
            let message = format!(
                "{} measured nodes were not covered by the scan at the start and were filled by the FE solution alone: moved up to {:.3} mm (RMS {:.3}), the covered ones up to {:.3} mm",
                moves.uncovered_nodes, moves.uncovered_max, moves.uncovered_rms, moves.covered_max
            );
            let nominal = &problem.model.coords;
            let moved = (0..nominal.len()).filter(|&i| problem.measured[i] && !self.fixed[i]);
            let farthest = moved.max_by(|&a, &b| dist(state.best.coords[a], nominal[a]).total_cmp(&dist(state.best.coords[b], nominal[b])));
            located.extend(farthest.map(|i| LocatedWarning {
                kind: "uncovered".into(),
                message: message.clone(),
                at: state.best.coords[i],
            }));
            warnings.push(message);
        }
        if let Some(most) = state.records.iter().map(|r| r.strays).max().filter(|&n| n > 0) {
            warnings.push(format!(
                "up to {most} measured nodes an iteration had their closest scan point on the scan part another sheet of the model matches; they were matched on their own sheet's part"
            ));
        }
        if scan_to_model.max > 0.05 && scan_to_model.max > 5.0 * node_max {
            let message = format!(
                "the scan deviates from the morphed surface by up to {:.3} mm between nodes (node distances are at most {:.4} mm): features smaller than the mesh resolution ({:.2} mm) are not represented",
                scan_to_model.max, node_max, self.element_size
            );
            located.extend(regions.peak_at.map(|at| LocatedWarning { kind: "sub_resolution".into(), message: message.clone(), at }));
            warnings.push(message);
        }
        MorphReport {
            solver: solver.to_string(),
            nodes: problem.model.coords.len(),
            shell_elements: problem.model.elements.iter().filter(|e| e.family.is_shell()).count(),
            measured_nodes: problem.measured.iter().filter(|m| **m).count(),
            element_size: self.element_size,
            initial,
            initial_quality_failures: self.nominal_failures.len(),
            perimeters: problem.perimeter_summary.clone(),
            moves,
            iterations: state.records.clone(),
            scan_to_model,
            scan_to_model_regions: regions,
            warnings,
            located,
            best_iteration: state.best.iteration,
            rejected: (state.best.iteration == 0 && !state.records.is_empty()).then(|| {
                format!(
                    "no iteration came closer to the scan than the nominal model over the {} nodes covered at the start (RMS {:.4} mm): morphed.inp is the nominal model",
                    initial.covered, initial.rms
                )
            }),
            stop: self.stop_reason(state),
            total_seconds: 0.0,
            alignment: None,
            rps: None,
            solver_choice: None,
            environment: None,
        }
    }
}

/// Scan vertices a per-iteration scan-to-model is measured on (a fixed subsample).
pub const ITERATION_SCAN_SAMPLE: usize = 20_000;

impl Morph<'_, '_> {
    /// Scan-to-model of every `stride`-th used scan vertex against the model at `coords`.
    pub fn scan_to_model(&self, coords: &[[f64; 3]], stride: usize) -> ScanToModel {
        scan_to_model(&self.scan_points, stride, coords, &self.model_index, &self.regions, self.element_size)
    }

    /// How far `coords` moved the measured nodes from the nominal model, covered and not.
    pub fn moves(&self, coords: &[[f64; 3]]) -> Moves {
        let nominal = &self.problem.model.coords;
        let (mut c, mut u) = (Vec::new(), Vec::new());
        for i in (0..coords.len()).filter(|&i| self.problem.measured[i]) {
            let d = twinmorph_geom::vec::dist(coords[i], nominal[i]);
            if self.fixed[i] {
                c.push(d);
            } else {
                u.push(d);
            }
        }
        let rms = |v: &[f64]| if v.is_empty() { 0.0 } else { (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() };
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        Moves {
            covered_nodes: c.len(),
            covered_max: max(&c),
            covered_rms: rms(&c),
            uncovered_nodes: u.len(),
            uncovered_max: max(&u),
            uncovered_rms: rms(&u),
        }
    }
}

/// The load case with every prescribed value times `f` (the quality guard's damping).
pub fn damped(load: &LoadCase, f: f64) -> LoadCase {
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
/// The two outline neighbours of every node with exactly two outline edges.
fn outline_neighbours(n: usize, faces: &[Vec<u32>]) -> Vec<Option<[u32; 2]>> {
    let mut seen: Vec<Vec<u32>> = vec![Vec::new(); n];
    for [a, b] in twinmorph_geom::topo::EdgeTable::new(faces).boundary_edges() {
        seen[a as usize].push(b);
        seen[b as usize].push(a);
    }
    seen.into_iter().map(|v| (v.len() == 2).then(|| [v[0], v[1]])).collect()
}

pub fn count_stagnant(records: &[IterationRecord], min_improvement: f64) -> usize {
    let mut best = f64::INFINITY;
    let mut stagnant = 0;
    for r in records {
        if r.fixed.rms < best * (1.0 - min_improvement) {
            stagnant = 0;
        } else {
            stagnant += 1;
        }
        best = best.min(r.fixed.rms);
    }
    stagnant
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(rms: f64) -> IterationRecord {
        IterationRecord {
            iteration: 0,
            stage: 0,
            after: DistanceStats { rms, ..Default::default() },
            fixed: DistanceStats { rms, ..Default::default() },
            fixed_lost: 0,
            rolled_back: Vec::new(),
            scan_to_model: DistanceStats::default(),
            roles: RoleCounts::default(),
            quality_failures: 0,
            inverted: 0,
            damped_retries: 0,
            oscillating: 0,
            sliding: 0,
            max_slide: 0.0,
            strays: 0,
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

    #[test]
    fn damping_scales_both_kinds() {
        let lc = LoadCase {
            prescribed: vec![(0, Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: 2.0 }), (1, Prescribed::Vector([1.0, -2.0, 4.0]))],
        };
        let d = damped(&lc, 0.5);
        assert_eq!(d.prescribed[0].1, Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: 1.0 });
        assert_eq!(d.prescribed[1].1, Prescribed::Vector([0.5, -1.0, 2.0]));
    }
}
