//! The ccx success rule of docs/SOLVERS.md §3.1: exit 0 is not enough. Reads what ccx
//! printed (stdout, stderr, `spooles.out`, `.sta`) and names the lines that explain a failure.

use std::path::PathBuf;
use std::time::Duration;
use twinmorph_solver_api::{Finished, SolveError, SolverLogExcerpt};

/// Texts of one run; `None` when the file does not exist.
#[derive(Debug, Clone, Default)]
pub struct RunLogs {
    pub stdout_path: PathBuf,
    pub stdout: String,
    pub stderr: String,
    pub spooles: Option<String>,
    pub sta: Option<String>,
}

/// Warnings that mean the deck was not read as written (treated as fatal), compared with all
/// blanks removed: ccx 2.20 prints "Card image cannot be inter    preted".
const FATAL_WARNINGS: [&str; 2] = ["cardimagecannotbeinterpreted", "doesnotexist"];

fn excerpt(logs: &RunLogs, lines: Vec<String>) -> SolverLogExcerpt {
    SolverLogExcerpt { file: Some(logs.stdout_path.clone()), lines }
}

/// Each matching line plus its continuation lines (ccx prints the card image below).
fn matching_with_context(text: &str, pred: impl Fn(&str) -> bool, max: usize) -> Vec<String> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() && out.len() < max {
        if pred(lines[i]) {
            out.push(lines[i].trim_end().to_string());
            let mut j = i + 1;
            while j < lines.len() && j <= i + 2 && !lines[j].trim().is_empty() && !pred(lines[j]) {
                out.push(lines[j].trim_end().to_string());
                j += 1;
            }
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn tail(text: &str, n: usize) -> Vec<String> {
    let v: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    v[v.len().saturating_sub(n)..].iter().map(|l| l.to_string()).collect()
}

/// Does the `.sta` have a data row after its `STEP INC ATT ITRS` header?
pub fn sta_has_increment(sta: &str) -> bool {
    let mut after_header = false;
    for l in sta.lines() {
        if l.contains("STEP") && l.contains("INC") && l.contains("ATT") {
            after_header = true;
        } else if after_header {
            let f: Vec<&str> = l.split_whitespace().collect();
            if f.len() >= 4 && f[..4].iter().all(|t| t.parse::<i64>().is_ok()) {
                return true;
            }
        }
    }
    false
}

/// ccx's "nonpositive jacobian" on a shell deck: the solid it expanded a shell into is
/// inverted, which no rerun mends. Names the elements and what helps.
fn inverted_expansion(stdout: &str) -> Option<String> {
    if !stdout.contains("nonpositive jacobian") {
        return None;
    }
    let mut elements: Vec<String> =
        stdout.lines().filter_map(|l| l.trim().strip_prefix("determinant in element")).map(|e| e.trim().to_string()).collect();
    elements.dedup();
    Some(inverted_solids(&elements, "is inverted (nonpositive jacobian)"))
}

/// The message for shells whose expanded solid `is` inverted, naming up to 8 of them.
pub fn inverted_solids(elements: &[String], is: &str) -> String {
    let shown = elements.iter().take(8).cloned().collect::<Vec<_>>().join(", ");
    let more = if elements.len() > 8 { format!(" and {} more", elements.len() - 8) } else { String::new() };
    format!(
        "ccx expands each shell into a solid, and that solid {is} in element(s) {shown}{more}: the shell is thick for its element size, or warped, there; --solver builtin does not expand shells"
    )
}

/// Apply rules 1–5 of the success rule (rule 6, the `.dat` contents, is checked by the reader).
pub fn check_run(fin: &Finished, logs: &RunLogs, timeout: Duration) -> Result<(), SolveError> {
    let mut tail_lines = tail(&logs.stdout, 15);
    tail_lines.extend(tail(&logs.stderr, 10));
    if fin.timed_out {
        return Err(SolveError::TimedOut { after: timeout, log: excerpt(logs, tail_lines) });
    }
    if let Some(sig) = fin.signal_name() {
        return Err(SolveError::Killed { signal: sig, log: excerpt(logs, tail_lines) });
    }
    let errors = matching_with_context(&logs.stdout, |l| l.contains("*ERROR"), 20);
    if let Some(first) = errors.first() {
        let message = inverted_expansion(&logs.stdout).unwrap_or_else(|| first.trim().to_string());
        return Err(SolveError::Reported { message, log: excerpt(logs, errors) });
    }
    let fatal = |l: &str| {
        let low: String = l.to_ascii_lowercase().chars().filter(|c| !c.is_whitespace()).collect();
        low.contains("*warning") && FATAL_WARNINGS.iter().any(|w| low.contains(w))
    };
    let warnings = matching_with_context(&logs.stdout, fatal, 20);
    if let Some(first) = warnings.first() {
        return Err(SolveError::Reported { message: format!("deck not read as written: {}", first.trim()), log: excerpt(logs, warnings) });
    }
    if fin.exit_code != Some(0) {
        let mut lines = tail_lines;
        if let Some(sp) = &logs.spooles {
            lines.extend(matching_with_context(sp, |l| l.to_ascii_lowercase().contains("singular"), 5));
        }
        let singular = lines.iter().any(|l| l.contains("singular"));
        let message = match fin.exit_code {
            Some(c) if singular => format!("ccx exited with status {c}: the system matrix is singular"),
            Some(c) => format!("ccx exited with status {c}"),
            None => "ccx ended without an exit status".into(),
        };
        return Err(SolveError::Reported { message, log: excerpt(logs, lines) });
    }
    if !logs.stdout.contains("Job finished") {
        return Err(SolveError::Reported {
            message: "ccx exited 0 but did not print 'Job finished'".into(),
            log: excerpt(logs, tail_lines),
        });
    }
    match &logs.sta {
        Some(sta) if sta_has_increment(sta) => Ok(()),
        _ => Err(SolveError::Reported {
            message: "ccx finished but its .sta has no completed increment".into(),
            log: excerpt(logs, tail_lines),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fin(code: Option<i32>) -> Finished {
        Finished { exit_code: code, signal: None, wall: Duration::ZERO, stdout_tail: vec![], stderr_tail: vec![], timed_out: false }
    }

    const STA_OK: &str = include_str!("../tests/data/tiny.sta");
    const STDOUT_OK: &str = include_str!("../tests/data/tiny.stdout");

    fn logs(stdout: &str, sta: Option<&str>) -> RunLogs {
        RunLogs { stdout: stdout.into(), sta: sta.map(String::from), ..Default::default() }
    }

    #[test]
    fn an_inverted_expansion_names_its_elements_and_the_way_out() {
        let out = format!("{STDOUT_OK}\n *ERROR in e_c3d: nonpositive jacobian\n        determinant in element       18715\n *ERROR in e_c3d: nonpositive jacobian\n        determinant in element       18715\n *ERROR in e_c3d: nonpositive jacobian\n        determinant in element       29676\n");
        let e = check_run(&fin(Some(0)), &logs(&out, Some(STA_OK)), Duration::ZERO).unwrap_err().to_string();
        assert!(e.contains("inverted (nonpositive jacobian) in element(s) 18715, 29676:") && e.contains("--solver builtin"), "{e}");
    }

    #[test]
    fn real_successful_run_passes() {
        // tiny.stdout has a non-fatal "parameter not recognized" warning (OP=MOD).
        check_run(&fin(Some(0)), &logs(STDOUT_OK, Some(STA_OK)), Duration::ZERO).unwrap();
    }

    #[test]
    fn each_rule_fails_on_its_own() {
        let no_sta = logs(STDOUT_OK, Some("SUMMARY OF JOB INFORMATION\n  STEP      INC     ATT  ITRS     TOT TIME\n"));
        assert!(check_run(&fin(Some(0)), &no_sta, Duration::ZERO).is_err());
        let unfinished = logs(&STDOUT_OK.replace("Job finished", ""), Some(STA_OK));
        assert!(check_run(&fin(Some(0)), &unfinished, Duration::ZERO).unwrap_err().to_string().contains("Job finished"));
        let card = STDOUT_OK.replace(" STEP            1", " *WARNING in calinput. Card image cannot be inter    preted:\n *WARNING reading the input file. Card image:\n          *BOUNDRY\n STEP 1");
        let e = check_run(&fin(Some(0)), &logs(&card, Some(STA_OK)), Duration::ZERO).unwrap_err();
        assert!(matches!(&e, SolveError::Reported { log, .. } if log.lines.iter().any(|l| l.contains("*BOUNDRY"))), "{e}");
        let err = format!("{STDOUT_OK}\n *ERROR in readinput: cannot open file nosuch.inp\n");
        let e = check_run(&fin(Some(0)), &logs(&err, Some(STA_OK)), Duration::ZERO).unwrap_err();
        assert!(e.to_string().contains("cannot open file nosuch.inp"), "{e}");
        let e = check_run(&fin(Some(201)), &logs(STDOUT_OK, Some(STA_OK)), Duration::ZERO).unwrap_err();
        assert!(e.to_string().contains("status 201"), "{e}");
        let mut seg = fin(None);
        seg.signal = Some(11);
        assert!(matches!(check_run(&seg, &logs("", None), Duration::ZERO), Err(SolveError::Killed { .. })));
    }
}
