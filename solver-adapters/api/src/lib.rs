//! The contract between the morph loop and the FE solvers: the [`Solver`] trait, the
//! plain-array [`FeModel`], the morph [`LoadCase`], [`Displacements`], [`SolveError`] and the
//! process runner that external adapters share. No dependency on the `twinmorph` root crate.
//!
//! Index convention: everything in this crate refers to nodes by their **dense index** into
//! [`FeModel::node_ids`] / [`FeModel::coords`] (0-based), never by deck id, except where a
//! field is named `*_id`. Adapters translate to deck ids when they write a deck.

pub mod checks;
pub mod inp_step;
pub mod launcher;
pub mod runner;

mod error;

pub use checks::{check_physics, check_restrained, PhysicsTolerance};
pub use error::{SolveError, SolverLogExcerpt};
pub use launcher::{resolve_launcher, Launcher, LauncherSource, LauncherSpec};
pub use runner::{
    forward_termination_signals, query, CancelToken, Finished, Invocation, ProcessRunner, QueryError, QueryOutput, RunOptions,
};
pub use twinmorph_fe::*;

use std::future::Future;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// Resource limits of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Wall-clock limit of the solver process (or in-process solve).
    pub timeout: Duration,
    /// Time between SIGTERM and SIGKILL of the process group.
    pub grace: Duration,
    /// Threads the solver may use (`OMP_NUM_THREADS`, `cpus=`, rayon pool).
    pub threads: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            timeout: Duration::from_secs(3600),
            grace: Duration::from_secs(10),
            threads: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        }
    }
}

/// One solve: everything an adapter needs, nothing it must look up elsewhere.
#[derive(Debug, Clone, Copy)]
pub struct SolveJob<'a> {
    /// Job name, a valid file stem without blanks (e.g. `iter_007`).
    pub name: &'a str,
    /// The flattened model as plain arrays: mesh, sections, materials and constraints. Its
    /// own coordinates are not the job's: solve at [`SolveJob::coords`].
    pub model: &'a FeModel,
    /// The node coordinates to solve at, one per model node.
    pub coords: &'a [[f64; 3]],
    /// The morph load case.
    pub load: &'a LoadCase,
    /// Averaged unit nodal normals (one per node) the driver uses; adapters that support it
    /// write them as `*NORMAL` so that the solver does not create knots at bends.
    pub normals: Option<&'a [[f64; 3]]>,
    pub limits: Limits,
}

/// Writes the model-definition deck text for given node coordinates: no `*STEP`, flat (no
/// `*INCLUDE`, no `*Part`); or says why it cannot.
pub type ModelDeckWriter = Arc<dyn Fn(&[[f64; 3]]) -> Result<String, String> + Send + Sync>;

/// What an external adapter needs besides the job: the directory its job directories go in
/// (one per job name) and the writer of the model definition it appends its morph step to.
#[derive(Clone)]
pub struct ExternalJobs {
    pub dir: PathBuf,
    pub model_deck: ModelDeckWriter,
}

impl std::fmt::Debug for ExternalJobs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExternalJobs").field("dir", &self.dir).finish_non_exhaustive()
    }
}

impl ExternalJobs {
    /// The job's directory (created) and its model-definition text at the job's coordinates.
    pub fn prepare(&self, job: &SolveJob<'_>) -> Result<(PathBuf, String), SolveError> {
        let dir = self.dir.join(job.name);
        std::fs::create_dir_all(&dir).map_err(|e| SolveError::io(&dir, e))?;
        let deck = (self.model_deck)(job.coords).map_err(|e| SolveError::ModelRefused(format!("cannot write the model deck: {e}")))?;
        Ok((dir, deck))
    }

    /// For a single solve of a model deck written beforehand (tests, `twinmorph solve`).
    pub fn fixed(dir: &Path, model_deck: String) -> ExternalJobs {
        ExternalJobs { dir: dir.to_path_buf(), model_deck: Arc::new(move |_: &[[f64; 3]]| Ok(model_deck.clone())) }
    }
}

/// What an adapter reports about itself before the loop starts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Capabilities {
    /// Human-readable version string, e.g. `CalculiX 2.20`.
    pub version: String,
    /// The executable or wrapper that will be run, if any.
    pub program: Option<PathBuf>,
    /// Solves in this process from the job alone (no job directory, no deck text).
    pub in_process: bool,
}

/// An FE solver as the morph loop sees it.
///
/// `solve` takes `&mut self` so that a solver may keep state across iterations (the built-in
/// solver keeps its symbolic factorisation: the mesh topology never changes during a morph).
pub trait Solver: Send {
    /// `"calculix"`, `"abaqus"` or `"builtin"`.
    fn id(&self) -> &'static str;

    /// Is the solver usable here (executable found, licence not checked)?
    fn probe(&self) -> Result<Capabilities, SolveError>;

    /// Solve the load case on the model; displacements for every node of the model.
    fn solve(&mut self, job: &SolveJob<'_>) -> impl Future<Output = Result<Displacements, SolveError>> + Send;

    /// Drops what the solver keeps between solves (the built-in solver's factorisation), so
    /// that the work after the last solve does not add to it; a later solve starts afresh.
    fn release(&mut self) {}
}
