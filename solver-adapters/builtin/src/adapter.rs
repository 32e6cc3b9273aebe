//! The [`Solver`] implementation: runs the [`Engine`] in `tokio::task::spawn_blocking`, keeps
//! it (and so the symbolic factorisation) and its copy of the model across morph iterations.

use crate::case::StaticCase;
use crate::engine::{Engine, Stats};
use crate::BuiltinError;
use twinmorph_solver_api::{Capabilities, Displacements, FeModel, SolveError, SolveJob, Solver};

/// The built-in solver as the morph loop sees it.
#[derive(Debug, Default)]
pub struct BuiltinSolver {
    engine: Option<Engine>,
    /// The model of the last solve, kept so that a solve at new coordinates copies only them.
    model: Option<FeModel>,
    /// Statistics of the last successful solve.
    pub last_stats: Option<Stats>,
}

impl BuiltinSolver {
    pub fn new() -> BuiltinSolver {
        BuiltinSolver::default()
    }

    /// Whether this solver can model `model`, found before any solve: its sections,
    /// materials and element types, its constraints, and every element's stiffness (a
    /// degenerate element is named by its id).
    pub fn check(model: &FeModel) -> Result<(), BuiltinError> {
        use rayon::prelude::*;
        let prep = crate::prepare::prepare(model)?;
        crate::constraints::build(model)?;
        let bad = prep
            .elements
            .par_iter()
            .find_map_first(|(id, kind)| crate::assemble::element_matrix(kind, &model.coords).err().map(|e| (*id, e.to_string())));
        match bad {
            Some((id, message)) => {
                let type_name = model.elements.iter().find(|e| e.id == id).map(|e| e.type_name.clone()).unwrap_or_default();
                Err(BuiltinError::Element { id, type_name, message })
            }
            None => Ok(()),
        }
    }
}

impl BuiltinSolver {
    /// The job's model at the job's coordinates: the kept copy when only the coordinates
    /// changed, a new copy otherwise.
    fn model_for(&mut self, job: &SolveJob<'_>) -> Result<FeModel, SolveError> {
        if job.coords.len() != job.model.node_count() {
            let message = format!("{} coordinates for {} nodes", job.coords.len(), job.model.node_count());
            return Err(SolveError::ModelRefused(message));
        }
        let mut model = match self.model.take() {
            Some(kept) if kept.same_except_coords(job.model) => kept,
            _ => job.model.clone(),
        };
        model.coords.copy_from_slice(job.coords);
        Ok(model)
    }
}

pub fn version() -> String {
    format!("twinmorph built-in {} (MITC4 quads, DKT+OPT triangles, B31 beams, faer LLT)", env!("CARGO_PKG_VERSION"))
}

impl Solver for BuiltinSolver {
    fn id(&self) -> &'static str {
        "builtin"
    }

    fn probe(&self) -> Result<Capabilities, SolveError> {
        Ok(Capabilities { version: version(), program: None, in_process: true })
    }

    fn release(&mut self) {
        (self.engine, self.model) = (None, None);
    }

    async fn solve(&mut self, job: &SolveJob<'_>) -> Result<Displacements, SolveError> {
        let threads = job.limits.threads.max(1);
        let mut engine = self.engine.take().unwrap_or_else(|| Engine::new(threads));
        let model = self.model_for(job)?;
        let case = StaticCase::from_load_case(job.load);
        let name = job.name.to_string();
        let handle = tokio::task::spawn_blocking(move || {
            let r = engine.solve_case(&model, std::borrow::Cow::Owned(case));
            (engine, model, r)
        });
        let (engine, model, result) = match tokio::time::timeout(job.limits.timeout, handle).await {
            Err(_) => {
                // the blocking task cannot be cancelled; it finishes in the background and its
                // engine is dropped, so the next solve starts with a fresh symbolic analysis
                return Err(SolveError::TimedOut { after: job.limits.timeout, log: Default::default() });
            }
            Ok(Err(join)) => {
                return Err(SolveError::Reported { message: format!("built-in solver task failed: {join}"), log: Default::default() })
            }
            Ok(Ok(v)) => v,
        };
        self.engine = Some(engine);
        self.model = Some(model);
        let sol = result.map_err(SolveError::from)?;
        let s = &sol.stats;
        tracing::info!(
            job = %name,
            ndof = s.ndof,
            nnz_l = s.nnz_l,
            assembly_s = s.assembly.as_secs_f64(),
            symbolic_s = s.symbolic.as_secs_f64(),
            numeric_s = s.numeric.as_secs_f64(),
            solve_s = s.solve.as_secs_f64(),
            symbolic_reused = s.symbolic_reused,
            two_domain = s.two_domain,
            factor_reused = s.factor_reused,
            refinement_steps = s.refinement_steps,
            mem_mb = s.bytes as f64 / 1e6,
            "built-in solve"
        );
        self.last_stats = Some(sol.stats.clone());
        Ok(Displacements { u: sol.translations() })
    }
}
