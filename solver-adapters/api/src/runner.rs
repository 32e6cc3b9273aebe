//! Runs an external solver as a child process: argv only (never a shell), its own process
//! group, timeout → SIGTERM to the group → grace → SIGKILL, bounded capture of stdout/stderr.

mod capture;
mod interrupt;
mod pgroup;
mod query;

pub use capture::{TailBuffer, CAPTURE_CAP_BYTES, TAIL_LINES};
pub use interrupt::{forward_termination_signals, CancelToken};
pub use pgroup::{group_alive, live_members, terminate as terminate_group};
pub use query::{query, QueryError, QueryOutput};

use crate::{Limits, SolveError};
use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// What to run: a pure value an adapter builds (snapshot-testable).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Invocation {
    pub program: PathBuf,
    pub args: Vec<String>,
    pub env: Vec<(String, String)>,
    pub cwd: PathBuf,
    /// Files to write into `cwd` before the run (name relative to `cwd`, contents).
    pub files: Vec<(PathBuf, String)>,
    /// Where stdout/stderr are captured, relative to `cwd`.
    pub stdout_file: PathBuf,
    pub stderr_file: PathBuf,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Finished {
    /// Exit code, `None` when ended by a signal.
    pub exit_code: Option<i32>,
    pub signal: Option<i32>,
    pub wall: Duration,
    /// Last lines of stdout/stderr (bounded).
    pub stdout_tail: Vec<String>,
    pub stderr_tail: Vec<String>,
    pub timed_out: bool,
}

impl Finished {
    /// Name of the terminating signal (`SIGSEGV` …), if the process died from one.
    pub fn signal_name(&self) -> Option<String> {
        self.signal.map(pgroup::signal_name)
    }
}

/// Extra knobs of one run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Token observed instead of [`CancelToken::global`].
    pub cancel: Option<CancelToken>,
    /// Run this (bounded by the grace period) after a timeout and before the group is
    /// signalled, e.g. `abaqus job=J terminate`.
    pub on_timeout: Option<Invocation>,
}

/// The tokio process runner shared by the external adapters.
#[derive(Debug, Clone, Default)]
pub struct ProcessRunner;

/// Kills the whole group if a run is abandoned (future dropped) before it was cleaned up.
struct GroupGuard {
    pgid: u32,
    armed: bool,
}

impl Drop for GroupGuard {
    fn drop(&mut self) {
        if self.armed {
            pgroup::kill(self.pgid);
        }
    }
}

enum Outcome {
    Exited(std::process::ExitStatus),
    TimedOut,
    Cancelled,
}

impl ProcessRunner {
    /// Run `inv` under `limits`, observing the global [`CancelToken`].
    pub async fn run(&self, inv: &Invocation, limits: &Limits) -> Result<Finished, SolveError> {
        self.run_with(inv, limits, &RunOptions::default()).await
    }

    /// Run `inv`: write its files, spawn it in a new process group, capture its output into
    /// the job directory and wait for it, the timeout or cancellation, whichever comes first.
    /// On return no process of the group is left (as far as SIGKILL can ensure).
    /// Cancellation returns [`SolveError::Interrupted`]; a timeout returns
    /// `Finished { timed_out: true, .. }` so that the adapter can attach its own logs.
    pub async fn run_with(&self, inv: &Invocation, limits: &Limits, opts: &RunOptions) -> Result<Finished, SolveError> {
        let cancel = opts.cancel.clone().unwrap_or_else(|| CancelToken::global().clone());
        if cancel.is_cancelled() {
            return Err(SolveError::Interrupted);
        }
        if !inv.cwd.is_dir() {
            return Err(SolveError::io(&inv.cwd, std::io::Error::new(std::io::ErrorKind::NotFound, "job directory does not exist")));
        }
        for (name, text) in &inv.files {
            let path = inv.cwd.join(name);
            std::fs::write(&path, text).map_err(|e| SolveError::io(&path, e))?;
        }

        let mut cmd = group_command(inv);
        cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
        let started = Instant::now();
        let mut child = cmd.spawn().map_err(|e| spawn_error(&inv.program, e))?;
        let pgid = child.id().ok_or_else(|| SolveError::Spawn {
            program: inv.program.display().to_string(),
            source: std::io::Error::other("child exited before its id was read"),
        })?;
        let mut guard = GroupGuard { pgid, armed: true };
        tracing::debug!(program = %inv.program.display(), pgid, "solver job started");

        let out_task = child.stdout.take().map(|s| {
            let path = inv.cwd.join(&inv.stdout_file);
            tokio::spawn(async move { capture::capture(s, &path, CAPTURE_CAP_BYTES).await })
        });
        let err_task = child.stderr.take().map(|s| {
            let path = inv.cwd.join(&inv.stderr_file);
            tokio::spawn(async move { capture::capture(s, &path, CAPTURE_CAP_BYTES).await })
        });

        let outcome = tokio::select! {
            st = child.wait() => Outcome::Exited(st.map_err(|e| SolveError::io(&inv.program, e))?),
            _ = tokio::time::sleep(limits.timeout) => Outcome::TimedOut,
            _ = cancel.cancelled() => Outcome::Cancelled,
        };

        let status = match outcome {
            Outcome::Exited(st) => {
                if group_alive(pgid) {
                    tracing::warn!(pgid, "solver exited but left processes in its group: stopping them");
                    stop_group(&mut child, pgid, limits.grace).await
                } else {
                    Some(st)
                }
            }
            Outcome::TimedOut => {
                tracing::warn!(pgid, timeout = ?limits.timeout, "solver job timed out");
                if let Some(term) = &opts.on_timeout {
                    run_terminate_helper(term, limits.grace).await;
                }
                stop_group(&mut child, pgid, limits.grace).await
            }
            Outcome::Cancelled => stop_group(&mut child, pgid, limits.grace).await,
        };
        guard.armed = group_alive(pgid);
        let wall = started.elapsed();

        let tail_wait = limits.grace + Duration::from_secs(1);
        let stdout_tail = join_capture(out_task, tail_wait).await;
        let stderr_tail = join_capture(err_task, tail_wait).await;

        match outcome {
            Outcome::Cancelled => Err(SolveError::Interrupted),
            Outcome::TimedOut => Ok(Finished {
                exit_code: status.and_then(|s| s.code()),
                signal: status.and_then(|s| s.signal()),
                wall,
                stdout_tail,
                stderr_tail,
                timed_out: true,
            }),
            Outcome::Exited(st) => {
                Ok(Finished { exit_code: st.code(), signal: st.signal(), wall, stdout_tail, stderr_tail, timed_out: false })
            }
        }
    }
}

fn spawn_error(program: &std::path::Path, e: std::io::Error) -> SolveError {
    if e.kind() == std::io::ErrorKind::NotFound {
        SolveError::NotFound { what: program.display().to_string() }
    } else {
        SolveError::Spawn { program: program.display().to_string(), source: e }
    }
}

/// SIGTERM to the group, wait up to `grace` for the leader and every member to go, then
/// SIGKILL and reap. Returns the leader's status if it could be reaped.
async fn stop_group(child: &mut tokio::process::Child, pgid: u32, grace: Duration) -> Option<std::process::ExitStatus> {
    let mut status = child.try_wait().ok().flatten();
    pgroup::terminate(pgid);
    let deadline = Instant::now() + grace;
    loop {
        if status.is_none() {
            status = child.try_wait().ok().flatten();
        }
        if status.is_some() && !group_alive(pgid) {
            return status;
        }
        if Instant::now() >= deadline {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    tracing::warn!(pgid, "solver group ignored SIGTERM for {grace:?}: sending SIGKILL");
    pgroup::kill(pgid);
    if status.is_none() {
        status = tokio::time::timeout(Duration::from_secs(5), child.wait()).await.ok().and_then(Result::ok);
    }
    // SIGKILL cannot be ignored, but a process in uninterruptible sleep dies late.
    let deadline = Instant::now() + Duration::from_secs(2);
    while group_alive(pgid) && Instant::now() < deadline {
        pgroup::kill(pgid);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    status
}

/// The command of an invocation: argv only (no shell), its environment and directory, no
/// stdin, in a process group of its own, killed if the handle is dropped.
fn group_command(inv: &Invocation) -> tokio::process::Command {
    let mut cmd = tokio::process::Command::new(&inv.program);
    cmd.args(&inv.args)
        .envs(inv.env.iter().map(|(k, v)| (k, v)))
        .current_dir(&inv.cwd)
        .process_group(0)
        .stdin(Stdio::null())
        .kill_on_drop(true);
    cmd
}

/// Run a helper such as `abaqus job=J terminate`, bounded by `grace`, in its own group.
async fn run_terminate_helper(inv: &Invocation, grace: Duration) {
    let mut cmd = group_command(inv);
    cmd.stdout(Stdio::null()).stderr(Stdio::null());
    match cmd.spawn() {
        Ok(mut c) => {
            let pgid = c.id();
            if tokio::time::timeout(grace, c.wait()).await.is_err() {
                if let Some(p) = pgid {
                    pgroup::kill(p);
                }
                let _ = c.wait().await;
            }
        }
        Err(e) => tracing::warn!(program = %inv.program.display(), "terminate helper failed: {e}"),
    }
}

async fn join_capture(task: Option<tokio::task::JoinHandle<std::io::Result<Vec<String>>>>, wait: Duration) -> Vec<String> {
    let Some(mut task) = task else { return Vec::new() };
    match tokio::time::timeout(wait, &mut task).await {
        Ok(Ok(Ok(tail))) => tail,
        Ok(Ok(Err(e))) => vec![format!("[twinmorph: output capture failed: {e}]")],
        Ok(Err(e)) => vec![format!("[twinmorph: output capture failed: {e}]")],
        Err(_) => {
            // Someone outside the group still holds the pipe open; stop waiting for it.
            task.abort();
            vec!["[twinmorph: output capture abandoned: pipe held open]".into()]
        }
    }
}
