//! Morph a generated case end to end with any solver, without the deck parser: the case's
//! plain-array model, its scan as a BVH, the loop, and the achieved errors against the truth.

use super::{deck_out, Case};
use crate::morph::{self, MorphError, MorphOutcome, MorphParams, RunOptions};
use twinmorph_geom::{BvhIndex, TriMesh};
use twinmorph_solver_api::{ExternalJobs, Limits, Solver};

/// Where an external solver runs the jobs of a morph of `case` into `out_dir`, and the case's
/// model definition it writes.
pub fn external_jobs(case: &Case, out_dir: &std::path::Path) -> ExternalJobs {
    let parts = case.parts.clone();
    let welds = case.welds.clone();
    let model_deck = move |coords: &[[f64; 3]]| -> Result<String, String> {
        let mut parts = parts.clone();
        let mut k = 0;
        for p in &mut parts {
            for c in &mut p.mesh.coords {
                *c = coords[k];
                k += 1;
            }
        }
        Ok(deck_out::model_definition("morph step model", &parts, &welds))
    };
    ExternalJobs { dir: out_dir.join("solver"), model_deck: std::sync::Arc::new(model_deck) }
}

/// Run the morph of `case` with `solver` (external ones set up with [`external_jobs`]);
/// checkpoints go to `out_dir`.
pub async fn morph_case<S: Solver>(
    case: &Case,
    params: &MorphParams,
    solver: &mut S,
    out_dir: &std::path::Path,
) -> Result<MorphOutcome, MorphError> {
    let model = case.fe_model();
    let raw = TriMesh::new(case.scan_coords.clone(), case.scan_tris.clone())
        .ok_or(MorphError::Coverage(morph::step::CoverageError::NoCoverage { search: params.initial.search_distance }))?;
    let (mesh, debris) = morph::setup::cleaned_scan(&raw);
    drop(raw);
    let bvh = BvhIndex::build(&mesh);
    drop(mesh);
    let mut problem = morph::set_up(&model, &case.measured_elements(), &bvh, &params.perimeters);
    problem.warnings.extend(debris);
    let mut on_iteration = |_: &morph::IterationView<'_>| Ok(());
    let mut opts = RunOptions {
        out_dir,
        resume: false,
        input_hash: "generated".into(),
        on_iteration: &mut on_iteration,
        limits: Limits { threads: 2, ..Limits::default() },
        progress: false,
    };
    morph::run(&problem, params, solver, &mut opts).await
}

/// Max and RMS distance of part `p`'s nodes in `coords` (the whole model's order) to their
/// known deformed positions.
pub fn error_to_truth(case: &Case, coords: &[[f64; 3]], p: usize) -> (f64, f64) {
    let start: usize = case.parts[..p].iter().map(|q| q.mesh.coords.len()).sum();
    let truth = case.target_coords(p);
    let d: Vec<f64> = truth
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let c = coords[start + i];
            ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2) + (c[2] - t[2]).powi(2)).sqrt()
        })
        .collect();
    let max = d.iter().copied().fold(0.0, f64::max);
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt();
    (max, rms)
}
