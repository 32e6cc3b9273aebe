//! The shell of the morph loop around the pure step of `twinmorph-morph`: solver calls with
//! the quality guard's damped retries, checkpoints and resume, progress, cancellation, timings.

use super::checkpoint::{Checkpoint, CheckpointError};
use std::path::{Path, PathBuf};
use std::time::Instant;
use twinmorph_morph::report::{IterationRecord, MorphReport};
use twinmorph_morph::step::{damped, Attempt, CoverageError, Geometry, IterationPlan, Morph, MorphState, Solved};
use twinmorph_morph::{IterationView, MorphParams, Problem};
use twinmorph_solver_api::{Limits, SolveError, SolveJob, Solver};

/// I/O the loop needs from its caller.
pub struct RunOptions<'a> {
    pub out_dir: &'a Path,
    pub resume: bool,
    /// Hash of all inputs (model files, scan, parameters, solver); a resume must match it.
    pub input_hash: String,
    /// Per-iteration hook (VTU output), called after each finished iteration.
    pub on_iteration: &'a mut (dyn FnMut(&IterationView<'_>) -> std::io::Result<()> + Send),
    pub limits: Limits,
    pub progress: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum MorphError {
    #[error(transparent)]
    Coverage(#[from] CoverageError),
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
}

impl MorphError {
    pub fn is_timeout(&self) -> bool {
        matches!(self, MorphError::Solver { source: SolveError::TimedOut { .. }, .. })
    }
    pub fn is_interrupted(&self) -> bool {
        matches!(self, MorphError::Interrupted { .. } | MorphError::Solver { source: SolveError::Interrupted, .. })
    }
}

/// The outcome: the report and the coordinates of the best iteration.
pub struct MorphOutcome {
    pub report: MorphReport,
    pub coords: Vec<[f64; 3]>,
}

/// The problem of a morph (setup::problem), with the setup's wall time in its perimeter summary.
pub fn set_up<'a>(
    model: &'a twinmorph_solver_api::FeModel,
    measured_elements: &[bool],
    scan: &'a twinmorph_geom::BvhIndex,
    perimeters: &twinmorph_morph::params::PerimeterParams,
) -> Problem<'a> {
    let t = Instant::now();
    let mut problem = twinmorph_morph::setup::problem(model, measured_elements, scan, perimeters);
    problem.perimeter_summary.seconds = t.elapsed().as_secs_f64();
    problem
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
    for note in &problem.notes {
        tracing::info!("{note}");
    }
    let morph = Morph::new(problem, params)?;
    let ckpt_dir = opts.out_dir.join("checkpoint");
    let mut state = start_or_resume(&morph, opts, &ckpt_dir)?;
    if state.records.is_empty() {
        let fields = morph.nominal_fields();
        on_iteration(opts, &fields.view(0, &problem.model.coords, &morph.nominal_geometry.normals))?;
    }
    let pb = progress_bar(opts.progress, params.max_iterations as u64);
    pb.set_position(state.records.len() as u64);
    let (mut geometry, mut current) = morph.geometry_and_matches(&state.coords);
    while let Some(iteration) = morph.next_iteration(&state) {
        if twinmorph_solver_api::CancelToken::global().is_cancelled() {
            return Err(MorphError::Interrupted { after: state.records.len() });
        }
        let t_iter = Instant::now();
        let mut rolled_back = Vec::new();
        let (plan, solved, mut record, timings) = loop {
            let t_plan = Instant::now();
            let plan = morph.plan(&state, &geometry, &current);
            if plan.restrained > 0 {
                tracing::debug!("iteration {iteration}: {} normal BCs made full vectors to hold rigid-body modes", plan.restrained);
            }
            let load_case_seconds = t_plan.elapsed().as_secs_f64();
            let (solved, solver_seconds) = solve_guarded(&morph, &plan, &state.coords, &geometry, solver, opts.limits).await?;
            let t_match = Instant::now();
            let after_geometry = Geometry::of(&solved.attempt.coords, &problem.faces);
            let after = morph.match_scan(&solved.attempt.coords, &after_geometry);
            let trial = morph.record(&plan, &solved, &after_geometry, &after);
            let timings = (load_case_seconds, solver_seconds, t_match.elapsed().as_secs_f64());
            match morph.suspect(&state, &plan, &trial) {
                Some((suspects, why)) => {
                    tracing::warn!("iteration {iteration} rolled back: {why}");
                    rolled_back.push(why);
                    state.suspects = suspects;
                }
                None => {
                    (geometry, current) = (after_geometry, after);
                    break (plan, solved, trial, timings);
                }
            }
        };
        let coords = solved.attempt.coords.clone();
        record.rolled_back = rolled_back;
        (record.load_case_seconds, record.solver_seconds, record.closest_point_seconds) = timings;
        log_iteration(&record, &pb);
        let t_out = Instant::now();
        on_iteration(opts, &morph.fields(&plan, &coords, &geometry, &current).view(iteration, &coords, &geometry.normals))?;
        record.output_seconds = t_out.elapsed().as_secs_f64();
        record.total_seconds = t_iter.elapsed().as_secs_f64();
        morph.advance(&mut state, &plan, coords, record);
        Checkpoint::save(&ckpt_dir, &opts.input_hash, &state)?;
    }
    pb.finish_and_clear();
    solver.release();
    let mut report = morph.report(&state, solver.id());
    report.total_seconds = started.elapsed().as_secs_f64();
    Ok(MorphOutcome { report, coords: state.best.coords })
}

/// The state of a fresh morph, or of the checkpoint in `dir` when resuming.
fn start_or_resume(morph: &Morph<'_, '_>, opts: &RunOptions<'_>, dir: &Path) -> Result<MorphState, MorphError> {
    if opts.resume {
        if let Some(ck) = Checkpoint::load(dir, &opts.input_hash, morph.problem.model.coords.len())? {
            morph.fits(&ck.state).map_err(|message| CheckpointError::Corrupt { path: dir.join("state.json"), message })?;
            tracing::info!("resuming after iteration {}", ck.state.records.len());
            return Ok(ck.state);
        }
    }
    Ok(morph.start())
}

fn on_iteration(opts: &mut RunOptions<'_>, view: &IterationView<'_>) -> Result<(), MorphError> {
    (opts.on_iteration)(view).map_err(|e| MorphError::Io { path: opts.out_dir.join("iterations"), source: e })
}

/// Solve the plan's load case at `coords`; on new quality failures or inverted elements, redo
/// it with damped values (the quality guard). Returns the accepted solve and the solver time.
async fn solve_guarded<S: Solver>(
    morph: &Morph<'_, '_>,
    plan: &IterationPlan,
    coords: &[[f64; 3]],
    geometry: &Geometry,
    solver: &mut S,
    limits: Limits,
) -> Result<(Solved, f64), MorphError> {
    let iteration = plan.iteration;
    let name = format!("iter_{iteration:03}");
    let (mut damping, mut retries, mut seconds) = (1.0, 0, 0.0);
    loop {
        let load = damped(&plan.boundary.load, damping);
        let model = morph.problem.model;
        let job = SolveJob { name: &name, model, coords, load: &load, normals: Some(&geometry.normals), limits };
        let t = Instant::now();
        let u = solver.solve(&job).await.map_err(|source| MorphError::Solver { iteration, source })?;
        seconds += t.elapsed().as_secs_f64();
        let attempt: Attempt = morph.attempt(coords, &u.u);
        if !morph.redo(&attempt, retries) {
            return Ok((Solved { attempt, retries, damping }, seconds));
        }
        let next = damping * morph.params.quality_guard.damping;
        tracing::warn!(
            "iteration {iteration}: {} new Table-4 failures, {} inverted elements; redoing with boundary values × {next}",
            attempt.new_failures,
            attempt.inverted
        );
        damping = next;
        retries += 1;
    }
}

fn log_iteration(record: &IterationRecord, pb: &indicatif::ProgressBar) {
    tracing::info!(
        "iteration {}: rms {:.5} max {:.5} mm, scan-to-model max {:.4} mm, {} normal + {} vector BCs, solver {:.2}s",
        record.iteration,
        record.after.rms,
        record.after.max,
        record.scan_to_model.max,
        record.roles.normal_bcs(),
        record.roles.perimeter_vector,
        record.solver_seconds
    );
    pb.set_message(format!("rms {:.4} mm, max {:.4} mm", record.after.rms, record.after.max));
    pb.inc(1);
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
