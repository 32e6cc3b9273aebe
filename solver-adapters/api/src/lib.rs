//! The contract between the morph loop and the FE solvers: the [`Solver`] trait, the
//! plain-array [`FeModel`], the morph [`LoadCase`], [`Displacements`], [`SolveError`] and the
//! process runner that external adapters share. No dependency on the `twinmorph` root crate.
//!
//! Index convention: everything in this crate refers to nodes by their **dense index** into
//! [`FeModel::node_ids`] / [`FeModel::coords`] (0-based), never by deck id, except where a
//! field is named `*_id`. Adapters translate to deck ids when they write a deck.

pub mod checks;
pub mod launcher;
pub mod runner;

mod error;

pub use checks::{check_physics, check_restrained, PhysicsTolerance};
pub use error::{SolveError, SolverLogExcerpt};
pub use launcher::{resolve_launcher, Launcher, LauncherSource, LauncherSpec};
pub use runner::{forward_termination_signals, CancelToken, Finished, Invocation, ProcessRunner, RunOptions};
pub use twinmorph_fe::*;

use std::future::Future;
use std::path::PathBuf;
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
    /// The job's own directory, created by the caller unless the solver is
    /// [`Capabilities::in_process`]; the adapter may write anything there.
    pub workdir: &'a std::path::Path,
    /// The flattened model as plain arrays, with the current coordinates.
    pub model: &'a FeModel,
    /// Model-definition deck text (no `*STEP`), flat (no `*INCLUDE`, no `*Part`), with the
    /// current coordinates (empty for an [`Capabilities::in_process`] solver). External
    /// adapters append their own morph step to it.
    pub model_deck: &'a str,
    /// The morph load case.
    pub load: &'a LoadCase,
    /// Averaged unit nodal normals (one per node) the driver uses; adapters that support it
    /// write them as `*NORMAL` so that the solver does not create knots at bends.
    pub normals: Option<&'a [[f64; 3]]>,
    pub limits: Limits,
}

/// What an adapter reports about itself before the loop starts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Capabilities {
    /// Human-readable version string, e.g. `CalculiX 2.20`.
    pub version: String,
    /// The executable or wrapper that will be run, if any.
    pub program: Option<PathBuf>,
    /// Solves in this process from [`SolveJob::model`] alone: the caller need not create a
    /// job directory nor write the model deck text.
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
}
