//! What a morph reports: distance statistics per iteration (Eq. 1 RMS, max, p99), the BC
//! counts by kind and role, quality failures and timings; serialised as `report.json`.

use crate::boundary::NodeRole;
use serde::{Deserialize, Serialize};

/// Distance statistics over the covered measured nodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct DistanceStats {
    pub covered: usize,
    pub rms: f64,
    pub max: f64,
    pub p99: f64,
    /// Mean signed distance along the node normal.
    pub signed_mean: f64,
    pub over_0_05: usize,
}

impl DistanceStats {
    /// `samples`: (distance, signed distance along the node normal) of covered nodes.
    pub fn from_samples(samples: &[(f64, f64)]) -> DistanceStats {
        if samples.is_empty() {
            return DistanceStats::default();
        }
        let n = samples.len() as f64;
        let rms = (samples.iter().map(|s| s.0 * s.0).sum::<f64>() / n).sqrt();
        let max = samples.iter().map(|s| s.0).fold(0.0, f64::max);
        let mut d: Vec<f64> = samples.iter().map(|s| s.0).collect();
        d.sort_by(f64::total_cmp);
        let p99 = d[((d.len() as f64 * 0.99).ceil() as usize).clamp(1, d.len()) - 1];
        DistanceStats {
            covered: samples.len(),
            rms,
            max,
            p99,
            signed_mean: samples.iter().map(|s| s.1).sum::<f64>() / n,
            over_0_05: samples.iter().filter(|s| s.0 > 0.05).count(),
        }
    }
}

/// Counts of nodes by role in one iteration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RoleCounts {
    pub perimeter_vector: usize,
    pub normal_class_a: usize,
    pub normal_class_b: usize,
    pub normal_class_c: usize,
    pub coarsened: usize,
    pub filtered_angle: usize,
    pub filtered_search_distance: usize,
    pub filtered_rows: usize,
    pub uncovered: usize,
    pub not_measured: usize,
    /// Nodes on sharp folds moved onto the scan's fold.
    #[serde(default)]
    pub fold_vector: usize,
    /// Uncovered nodes held to the fitted fill's prediction.
    #[serde(default)]
    pub filled: usize,
}

impl RoleCounts {
    pub fn of(roles: &[NodeRole]) -> RoleCounts {
        let mut c = RoleCounts::default();
        for r in roles {
            match r {
                NodeRole::PerimeterVector => c.perimeter_vector += 1,
                NodeRole::NormalClassA => c.normal_class_a += 1,
                NodeRole::NormalClassB => c.normal_class_b += 1,
                NodeRole::NormalClassC => c.normal_class_c += 1,
                NodeRole::Coarsened => c.coarsened += 1,
                NodeRole::FilteredAngle => c.filtered_angle += 1,
                NodeRole::FilteredSearchDistance => c.filtered_search_distance += 1,
                NodeRole::FilteredRows => c.filtered_rows += 1,
                NodeRole::Uncovered => c.uncovered += 1,
                NodeRole::NotMeasured => c.not_measured += 1,
                NodeRole::FoldVector => c.fold_vector += 1,
                NodeRole::Filled => c.filled += 1,
                NodeRole::Unassigned => {}
            }
        }
        c
    }

    pub fn normal_bcs(&self) -> usize {
        self.normal_class_a + self.normal_class_b + self.normal_class_c
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    pub iteration: usize,
    /// Index of the relaxing stage in force (0 = initial values).
    pub stage: usize,
    /// Distances after this iteration's solve, over the nodes covered now.
    pub after: DistanceStats,
    /// Distances over the fixed set (the nodes covered at iteration 0) still covered, which
    /// judge the iteration: best iteration, convergence, stagnation and roll-backs. The lost
    /// ones are counted apart: a few lie over holes or past the outline now, and more than
    /// [`crate::step::MAX_LOST_SHARE`] of the set lost rolls the iteration back.
    #[serde(default)]
    pub fixed: DistanceStats,
    /// Nodes of the fixed set that are not covered after this iteration.
    #[serde(default)]
    pub fixed_lost: usize,
    /// Attempts of this iteration rolled back, and why (the fixed set got worse).
    #[serde(default)]
    pub rolled_back: Vec<String>,
    /// Scan-to-model after this iteration, on a fixed subsample of the scan vertices.
    #[serde(default)]
    pub scan_to_model: DistanceStats,
    pub roles: RoleCounts,
    pub quality_failures: usize,
    pub inverted: usize,
    /// Times the boundary values were damped because the solve hurt element quality.
    pub damped_retries: usize,
    pub damping_factor: f64,
    /// Normal BCs halved because their node oscillated about the scan over the last iterations.
    #[serde(default)]
    pub oscillating: usize,
    /// Nodes where the facets turn that also slid along the surface or the outline (the
    /// two-sided fit), and the largest such move (mm).
    #[serde(default)]
    pub sliding: usize,
    #[serde(default)]
    pub max_slide: f64,
    /// Matches that lay on another sheet's scan part and were taken on their own sheet's.
    #[serde(default)]
    pub strays: usize,
    /// Only the perimeters were prescribed (large lateral shift still to be made).
    #[serde(default)]
    pub perimeters_only: bool,
    pub max_prescribed: f64,
    pub solver_seconds: f64,
    pub closest_point_seconds: f64,
    /// Normals, rows, filters, classes and coarsening (building the load case).
    #[serde(default)]
    pub load_case_seconds: f64,
    /// Checkpoint and per-iteration files.
    #[serde(default)]
    pub output_seconds: f64,
    pub total_seconds: f64,
}

/// Node moves of the written result against the nominal model (mm).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Moves {
    pub covered_nodes: usize,
    pub covered_max: f64,
    pub covered_rms: f64,
    /// Measured nodes the scan did not cover at the start.
    pub uncovered_nodes: usize,
    pub uncovered_max: f64,
    pub uncovered_rms: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Converged,
    IterationLimit,
    Stagnated,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerimeterSummary {
    pub fe_perimeters: usize,
    pub scan_perimeters: usize,
    pub matched: usize,
    pub nodes_with_vectors: usize,
    pub details: Vec<String>,
    /// Wall time of extraction, matching and registration (Algorithm 1 lines 10–12).
    #[serde(default)]
    pub seconds: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MorphReport {
    pub solver: String,
    pub nodes: usize,
    pub shell_elements: usize,
    pub measured_nodes: usize,
    pub element_size: f64,
    pub initial: DistanceStats,
    pub initial_quality_failures: usize,
    pub perimeters: PerimeterSummary,
    pub iterations: Vec<IterationRecord>,
    /// How far the best iteration moved the measured nodes, apart for those the scan covered at
    /// the start (the fixed set) and those it did not (filled by the FE solution alone).
    #[serde(default)]
    pub moves: Moves,
    /// The other way round, after the best iteration: distance of every scan vertex that lies
    /// over the model to the morphed FE surface. Features of the scan smaller than the mesh
    /// resolution (a dent between nodes) show here and not in the node distances.
    #[serde(default)]
    pub scan_to_model: DistanceStats,
    /// Where scan-to-model peaks, and the scan vertices beside the model's outline.
    #[serde(default)]
    pub scan_to_model_regions: crate::scan_to_model::ScanToModel,
    /// Plain-language findings (unresolved features …).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The findings that have a place on the part, with that place (model coordinates).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub located: Vec<LocatedWarning>,
    /// The iteration whose coordinates were written (the best RMS over the fixed set).
    pub best_iteration: usize,
    /// Why the result is rejected: no iteration came closer to the scan than the nominal
    /// model over the fixed set (`morphed.inp` is then the nominal model).
    #[serde(default)]
    pub rejected: Option<String>,
    pub stop: StopReason,
    pub total_seconds: f64,
    /// The scan's best fit into the model's frame (`--align bestfit`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alignment: Option<crate::alignment::AlignmentReport>,
    /// The 3-2-1 move of the result into the reference frame (`--rps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rps: Option<crate::alignment::RpsReport>,
    /// How the solver of the run was chosen.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver_choice: Option<SolverChoiceReport>,
    /// The scheduler job the run was part of, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<RunEnvironment>,
}

/// The SLURM job (and array task) a run ran in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEnvironment {
    pub slurm_job_id: Option<String>,
    pub slurm_array_job_id: Option<String>,
    pub slurm_array_task_id: Option<String>,
}

/// A warning with a place: `kind` is `uncovered` (measured nodes the scan does not cover,
/// at the one that moved most) or `sub_resolution` (the scan between nodes, at its peak).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocatedWarning {
    pub kind: String,
    pub message: String,
    pub at: [f64; 3],
}

/// How a run's solver was chosen: by name, or by `auto` down a preference order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverChoiceReport {
    /// `auto`, or the solver named with `--solver`.
    pub asked: String,
    /// The order `auto` tried the solvers in, and where that order came from.
    pub order: Vec<String>,
    pub order_from: String,
    pub chosen: String,
    /// Each solver tried, in order, up to the chosen one.
    pub candidates: Vec<SolverStatus>,
}

/// One solver on this machine, and for a run whether it could model the deck.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverStatus {
    pub solver: String,
    /// Found, answering, licensed and recent enough here.
    pub usable: bool,
    pub version: Option<String>,
    pub program: Option<String>,
    /// Where the launcher was found, licence tokens and similar facts.
    pub detail: Option<String>,
    /// Why it is not usable here.
    pub reason: Option<String>,
    /// Usable, but it cannot model this deck: why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skipped: Option<String>,
}
