//! Abaqus success and failure rules (docs/SOLVERS.md §4.3): success only from the `.sta`, `.msg`
//! and `.log` contents (exit codes are a hint); licence trouble (FlexNet, queueing) is its own class.

use std::path::PathBuf;
use std::time::Duration;
use twinmorph_solver_api::{Finished, SolveError, SolverLogExcerpt};

/// The texts of one job's files; `None` when a file does not exist.
#[derive(Debug, Clone, Default)]
pub struct AbaqusLogs {
    pub dir: PathBuf,
    pub job: String,
    pub stdout: String,
    pub stderr: String,
    pub log: Option<String>,
    pub sta: Option<String>,
    pub msg: Option<String>,
    pub dat: Option<String>,
}

/// Phrases of FlexNet / Abaqus licensing trouble (compared case-insensitively).
const LICENCE_FAILED: [&str; 7] = [
    "licensed number of users already reached",
    "flexnet licensing error",
    "number of available licenses: 0",
    "license server system does not support this feature",
    "cannot connect to license server",
    "no such feature exists",
    "license checkout failed",
];
/// Phrases of a job waiting in a licence queue.
const LICENCE_QUEUED: [&str; 3] = ["queued for", "waiting for license", "waiting for tokens"];

fn last_nonempty(text: &str) -> Option<&str> {
    text.lines().rev().map(str::trim).find(|l| !l.is_empty())
}

fn lines_matching(text: &str, pred: impl Fn(&str) -> bool, max: usize) -> Vec<String> {
    text.lines().filter(|l| pred(l)).take(max).map(|l| l.trim_end().to_string()).collect()
}

fn tail(text: &str, n: usize) -> Vec<String> {
    let v: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    v[v.len().saturating_sub(n)..].iter().map(|l| l.to_string()).collect()
}

impl AbaqusLogs {
    fn file(&self, ext: &str) -> Option<PathBuf> {
        Some(self.dir.join(format!("{}.{ext}", self.job)))
    }

    /// stdout + stderr + `.log`, where the driver and FlexNet speak.
    fn driver_text(&self) -> String {
        format!("{}\n{}\n{}", self.stdout, self.stderr, self.log.as_deref().unwrap_or(""))
    }
}

/// Licence failure or queueing, if the driver said so.
pub fn licence_problem(logs: &AbaqusLogs) -> Option<SolveError> {
    let text = logs.driver_text();
    let low_has = |l: &str, set: &[&str]| {
        let low = l.to_ascii_lowercase();
        set.iter().any(|p| low.contains(p))
    };
    let failed = lines_matching(&text, |l| low_has(l, &LICENCE_FAILED), 10);
    if let Some(first) = failed.first() {
        return Some(SolveError::Licence {
            message: first.trim().to_string(),
            log: SolverLogExcerpt { file: logs.file("log"), lines: failed.clone() },
        });
    }
    let queued = lines_matching(&text, |l| low_has(l, &LICENCE_QUEUED) && l.to_ascii_lowercase().contains("licen"), 5);
    queued.first().map(|first| SolveError::Licence {
        message: format!("queued for licence tokens: {}", first.trim()),
        log: SolverLogExcerpt { file: logs.file("log"), lines: queued.clone() },
    })
}

/// Number before `ERROR MESSAGES` in the `.msg` analysis summary (`0  ERROR MESSAGES`).
pub fn error_message_count(msg: &str) -> Option<u64> {
    msg.lines().rev().filter(|l| l.trim_end().ends_with("ERROR MESSAGES")).find_map(|l| l.split_whitespace().next()?.parse().ok())
}

/// Apply the rules; `Ok` only when every success marker is present and no error marker is.
pub fn check_abaqus(fin: &Finished, logs: &AbaqusLogs, timeout: Duration) -> Result<(), SolveError> {
    // Licence first: a queued job times out, and that is a licence problem, not a hang.
    if let Some(e) = licence_problem(logs) {
        return Err(e);
    }
    let mut tail_lines = tail(&logs.driver_text(), 15);
    if let Some(sta) = &logs.sta {
        tail_lines.extend(tail(sta, 3));
    }
    if fin.timed_out {
        return Err(SolveError::TimedOut { after: timeout, log: SolverLogExcerpt { file: logs.file("log"), lines: tail_lines } });
    }
    if let Some(signal) = fin.signal_name() {
        return Err(SolveError::Killed { signal, log: SolverLogExcerpt { file: logs.file("log"), lines: tail_lines } });
    }
    for (ext, text) in [("dat", &logs.dat), ("msg", &logs.msg)] {
        if let Some(text) = text {
            let errs = lines_matching(text, |l| l.contains("***ERROR"), 20);
            if let Some(first) = errs.first() {
                return Err(SolveError::Reported {
                    message: first.trim().to_string(),
                    log: SolverLogExcerpt { file: logs.file(ext), lines: errs.clone() },
                });
            }
        }
    }
    let driver_errs = lines_matching(&logs.driver_text(), |l| l.contains("Abaqus Error") || l.contains("exited with error"), 10);
    if let Some(first) = driver_errs.first() {
        return Err(SolveError::Reported {
            message: first.trim().to_string(),
            log: SolverLogExcerpt { file: logs.file("log"), lines: driver_errs.clone() },
        });
    }
    let missing = |what: String, ext: &str| SolveError::Reported {
        message: what,
        log: SolverLogExcerpt { file: logs.file(ext), lines: tail_lines.clone() },
    };
    let sta_ok = logs.sta.as_deref().and_then(last_nonempty).is_some_and(|l| l.contains("THE ANALYSIS HAS COMPLETED SUCCESSFULLY"));
    if !sta_ok {
        return Err(missing(".sta does not end with THE ANALYSIS HAS COMPLETED SUCCESSFULLY".into(), "sta"));
    }
    let msg = logs.msg.as_deref().unwrap_or("");
    if !msg.contains("THE ANALYSIS HAS BEEN COMPLETED") {
        return Err(missing(".msg does not say THE ANALYSIS HAS BEEN COMPLETED".into(), "msg"));
    }
    match error_message_count(msg) {
        Some(0) => {}
        Some(n) => return Err(missing(format!(".msg reports {n} error messages"), "msg")),
        None => return Err(missing(".msg has no analysis summary (ERROR MESSAGES count)".into(), "msg")),
    }
    let want = format!("Abaqus JOB {} COMPLETED", logs.job);
    let log_ok = logs.log.as_deref().and_then(last_nonempty).is_some_and(|l| l.eq_ignore_ascii_case(&want));
    if !log_ok {
        return Err(missing(format!(".log does not end with {want:?}"), "log"));
    }
    if fin.exit_code != Some(0) {
        tracing::warn!(code = ?fin.exit_code, "abaqus exited non-zero although its files report success");
    }
    Ok(())
}
