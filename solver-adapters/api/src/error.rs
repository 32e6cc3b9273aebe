//! Why a solve failed, with enough of the solver's own words to act on.

use std::path::PathBuf;
use std::time::Duration;

/// Lines of a solver log that explain a failure, with the file they came from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolverLogExcerpt {
    pub file: Option<PathBuf>,
    pub lines: Vec<String>,
}

impl std::fmt::Display for SolverLogExcerpt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(file) = &self.file {
            writeln!(f, "  from {}:", file.display())?;
        }
        for l in &self.lines {
            writeln!(f, "  | {l}")?;
        }
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    #[error("solver executable not found: {what}")]
    NotFound { what: String },
    #[error("failed to start {program}: {source}")]
    Spawn {
        program: String,
        #[source]
        source: std::io::Error,
    },
    #[error("solver licence unavailable: {message}\n{log}")]
    Licence { message: String, log: SolverLogExcerpt },
    #[error("solver reported an error: {message}\n{log}")]
    Reported { message: String, log: SolverLogExcerpt },
    #[error("solver timed out after {after:?}\n{log}")]
    TimedOut { after: Duration, log: SolverLogExcerpt },
    #[error("solver was killed ({signal})\n{log}")]
    Killed { signal: String, log: SolverLogExcerpt },
    #[error("solver run was interrupted by a signal to twinmorph")]
    Interrupted,
    #[error("results missing: {path}")]
    ResultsMissing { path: PathBuf },
    #[error("results unreadable: {path}:{line}: {message}")]
    ResultsInvalid { path: PathBuf, line: usize, message: String },
    #[error("model refused before solving: {0}")]
    ModelRefused(String),
    #[error("physics check failed: {0}")]
    PhysicsCheck(String),
    #[error("i/o error on {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl SolveError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SolveError::Io { path: path.into(), source }
    }
}
