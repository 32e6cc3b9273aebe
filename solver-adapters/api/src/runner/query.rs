//! Short probes of a launcher (`ccx -v`, `abaqus information=release`): run to the end or
//! for at most a given time, in a process group of its own that is killed on timeout.

use super::pgroup;
use crate::Launcher;
use std::io::Read;
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Bytes kept of each stream: a probe that prints more is not a probe.
const QUERY_CAP_BYTES: u64 = 256 * 1024;

/// What a finished probe printed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueryOutput {
    /// `None` when a signal ended it.
    pub exit_code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl QueryOutput {
    /// The last non-blank line of stderr, else of stdout (what a failed probe said).
    pub fn last_words(&self) -> Option<&str> {
        [self.stderr.as_str(), self.stdout.as_str()].into_iter().find_map(|t| t.lines().rev().map(str::trim).find(|l| !l.is_empty()))
    }
}

/// Why a probe gave no output to read.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum QueryError {
    #[error("cannot start {program}: {message}")]
    Spawn { program: String, message: String },
    #[error("{program} gave no answer within {after:?}")]
    TimedOut { program: String, after: Duration },
}

/// Run `launcher` with `args` appended, stdin closed, for at most `timeout`.
pub fn query(launcher: &Launcher, args: &[&str], timeout: Duration) -> Result<QueryOutput, QueryError> {
    let program = launcher.program.display().to_string();
    let mut child = Command::new(&launcher.program)
        .args(&launcher.args)
        .args(args)
        .process_group(0)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| QueryError::Spawn { program: program.clone(), message: e.to_string() })?;
    let pgid = child.id();
    let readers = [child.stdout.take().map(read_bounded), child.stderr.take().map(read_bounded)];
    let started = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if started.elapsed() < timeout => std::thread::sleep(Duration::from_millis(10)),
            _ => break None,
        }
    };
    // The group goes either way: a launcher script may leave helpers holding the pipes.
    pgroup::kill(pgid);
    let Some(status) = status else {
        let _ = child.kill();
        let _ = child.wait();
        return Err(QueryError::TimedOut { program, after: timeout });
    };
    let [stdout, stderr] = readers.map(|r| r.and_then(|h| h.join().ok()).unwrap_or_default());
    Ok(QueryOutput { exit_code: status.code(), stdout, stderr })
}

fn read_bounded(stream: impl Read + Send + 'static) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut bytes = Vec::new();
        let _ = stream.take(QUERY_CAP_BYTES).read_to_end(&mut bytes);
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::LauncherSource;
    use std::path::PathBuf;

    fn sh(script: &str) -> Launcher {
        Launcher {
            program: PathBuf::from("/bin/sh"),
            args: vec!["-c".into(), script.into(), "sh".into()],
            source: LauncherSource::Configured,
        }
    }

    #[test]
    fn output_and_exit_code_are_returned() {
        let out = query(&sh("echo \"version $1\"; echo oops >&2; exit 3"), &["2.20"], Duration::from_secs(10)).unwrap();
        assert_eq!((out.exit_code, out.stdout.as_str(), out.stderr.as_str()), (Some(3), "version 2.20\n", "oops\n"));
        assert_eq!(out.last_words(), Some("oops"));
    }

    #[test]
    fn a_probe_that_hangs_is_killed_with_its_children() {
        let t0 = Instant::now();
        let e = query(&sh("sleep 30 & sleep 30"), &[], Duration::from_millis(300)).unwrap_err();
        assert!(matches!(e, QueryError::TimedOut { .. }), "{e:?}");
        assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    }

    #[test]
    fn a_missing_program_is_a_spawn_error() {
        let l = Launcher { program: PathBuf::from("/nonexistent/ccx"), args: vec![], source: LauncherSource::SearchPath };
        assert!(matches!(query(&l, &["-v"], Duration::from_secs(1)), Err(QueryError::Spawn { .. })));
    }
}
