//! Exit codes of the `twinmorph` binary (documented in README.md) and the error type that
//! carries them from a subcommand to `main`.

use std::process::ExitCode;

/// A successful or "finished but not converged" end of a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// 0: the command did its job (a morph converged).
    Ok,
    /// 1: a morph reached its iteration limit without converging (outputs still written).
    NotConverged,
    /// 7: a morph's result is rejected: no iteration improved on the nominal model over the
    /// nodes the scan covered at the start (outputs written, the report names the cause).
    Rejected,
}

impl From<Outcome> for ExitCode {
    fn from(o: Outcome) -> Self {
        match o {
            Outcome::Ok => ExitCode::SUCCESS,
            Outcome::NotConverged => ExitCode::from(1),
            Outcome::Rejected => ExitCode::from(7),
        }
    }
}

/// Errors at the CLI edge: a category that picks the exit code, and an `anyhow` chain.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// 2: bad arguments, parameters or configuration (e.g. the chosen solver is missing).
    #[error("{0:#}")]
    Usage(anyhow::Error),
    /// 3: an input file is unreadable or invalid.
    #[error("{0:#}")]
    Input(anyhow::Error),
    /// 4: the FE solver failed (previous state kept; `--resume` continues).
    #[error("{0:#}")]
    Solver(anyhow::Error),
    /// 5: the solver or the run timed out.
    #[error("{0:#}")]
    Timeout(anyhow::Error),
    /// 6: writing an output failed.
    #[error("{0:#}")]
    Output(anyhow::Error),
    /// 130: interrupted by SIGINT/SIGTERM (state kept, resumable); the message says where.
    #[error("{0}")]
    Interrupted(String),
}

impl CliError {
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Input(_) => 3,
            CliError::Solver(_) => 4,
            CliError::Timeout(_) => 5,
            CliError::Output(_) => 6,
            CliError::Interrupted(_) => 130,
        }
    }
}

/// Writes a command's report to standard output; a full disk or closed descriptor is an output
/// error (exit 6), a reader that went away (broken pipe, e.g. `| head`) is not.
pub fn print_stdout(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::Output(anyhow::anyhow!("cannot write to standard output: {e}")))
        }
        _ => Ok(()),
    }
}
