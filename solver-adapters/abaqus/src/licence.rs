//! Is Abaqus usable now: its release (`abaqus information=release`) and enough free tokens
//! for a job of N cpus (`abaqus licensing lmstat`, FlexNet), each query bounded in time.
//!
//! No licence server was at hand: the formats are those of the Abaqus and FlexNet
//! documentation, exercised with stand-in launchers (README "Solvers").

use std::time::Duration;
use twinmorph_solver_api::{query, Launcher, QueryError};

/// A site's own licence check (argv words, no shell): exit 0 means a licence is free; its
/// last line of output is shown either way. For DSLS servers or a site's queueing rules.
pub const LICENCE_QUERY_ENV: &str = "TWINMORPH_ABAQUS_LICENCE_QUERY";

/// How long `abaqus information=release` may take (the launcher starts Python).
pub const RELEASE_PROBE_TIMEOUT: Duration = Duration::from_secs(30);

/// The FlexNet feature that Abaqus analysis tokens are counted in.
pub const TOKEN_FEATURE: &str = "abaqus";

/// Nodes an Abaqus Student Edition model may have.
pub const STUDENT_NODE_LIMIT: usize = 1000;

/// Analysis tokens an Abaqus/Standard job of `cpus` cores checks out: ⌊5·N^0.422⌋.
pub fn tokens_needed(cpus: usize) -> u32 {
    (5.0 * (cpus.max(1) as f64).powf(0.422) + 1e-9).floor() as u32
}

/// The release in `information=release` output or a log header: `Abaqus 2023`,
/// `Abaqus 6.14-1`, `Abaqus Student Edition 2017` (the product words are kept).
pub fn parse_release(text: &str) -> Option<String> {
    text.lines().find_map(|line| {
        let words: Vec<&str> = line.split_whitespace().collect();
        let start = words.iter().position(|w| w.eq_ignore_ascii_case("abaqus"))?;
        let at = words[start + 1..].iter().position(|w| is_release_number(w))? + start + 1;
        (at - start <= 3).then(|| words[start..=at].join(" "))
    })
}

fn is_release_number(w: &str) -> bool {
    let digits = w.chars().take_while(char::is_ascii_digit).count();
    (digits == 4 && w[..4].starts_with('2'))
        || (digits >= 1 && w[digits..].starts_with('.') && w[digits + 1..].starts_with(|c: char| c.is_ascii_digit()))
}

pub fn is_student_edition(release: &str) -> bool {
    release.to_ascii_lowercase().contains("student")
}

/// What `lmstat` says about the token feature.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TokenStatus {
    /// `Users of abaqus: (Total of ISSUED licenses issued; Total of IN_USE licenses in use)`,
    /// with the number of queued requests listed below it.
    Counted { issued: u32, in_use: u32, queued: u32 },
    /// The server or the feature is not there; the line that says so.
    Unavailable(String),
    /// Nothing this reader knows.
    Unreadable,
}

/// Read FlexNet `lmstat` output for `feature`.
pub fn parse_lmstat(text: &str, feature: &str) -> TokenStatus {
    let head = format!("users of {}:", feature.to_ascii_lowercase());
    let lines: Vec<&str> = text.lines().collect();
    if let Some(i) = lines.iter().position(|l| l.trim().to_ascii_lowercase().starts_with(&head)) {
        let l = lines[i].to_ascii_lowercase();
        let number_before = |word: &str| -> Option<u32> {
            let at = l.find(word)?;
            l[..at].split_whitespace().last()?.parse().ok()
        };
        if let (Some(issued), Some(in_use)) = (
            number_before("licenses issued").or(number_before("license issued")),
            number_before("licenses in use").or(number_before("license in use")),
        ) {
            let users = lines[i + 1..].iter().take_while(|l| !l.trim().to_ascii_lowercase().starts_with("users of "));
            let queued = users.filter(|u| u.to_ascii_lowercase().contains("queued")).count() as u32;
            return TokenStatus::Counted { issued, in_use, queued };
        }
        return TokenStatus::Unavailable(lines[i].trim().to_string());
    }
    const DOWN: [&str; 5] = [
        "cannot connect to license server",
        "license server down",
        "flexnet licensing error",
        "error getting status",
        "no such feature exists",
    ];
    match lines.iter().find(|l| DOWN.iter().any(|d| l.to_ascii_lowercase().contains(d))) {
        Some(l) => TokenStatus::Unavailable(l.trim().to_string()),
        None => TokenStatus::Unreadable,
    }
}

/// Is a licence for a job of `cpus` cores free now? `Ok` says what was found, `Err` why not.
/// Every query runs for at most `wait`: a query that waits longer (a queued checkout, an
/// unreachable server) counts as no licence.
pub fn check_licence(launcher: &Launcher, cpus: usize, wait: Duration) -> Result<String, String> {
    if let Some(words) = std::env::var(LICENCE_QUERY_ENV).ok().filter(|v| !v.trim().is_empty()) {
        return site_check(&words, wait);
    }
    let args = ["licensing", "lmstat", "-f", TOKEN_FEATURE];
    let out = query(launcher, &args, wait).map_err(|e| waited(e, wait))?;
    let needed = tokens_needed(cpus);
    match parse_lmstat(&format!("{}\n{}", out.stdout, out.stderr), TOKEN_FEATURE) {
        TokenStatus::Counted { issued, in_use, queued } => {
            let free = issued.saturating_sub(in_use);
            let state = format!("{free} of {issued} tokens free, {needed} needed for {cpus} cpu(s)");
            if free >= needed && queued == 0 {
                Ok(state)
            } else if queued > 0 {
                Err(format!("{state}, {queued} request(s) queued: a job would wait"))
            } else {
                Err(format!("{state}: a job would wait for tokens"))
            }
        }
        TokenStatus::Unavailable(line) => Err(format!("licence server: {line}")),
        TokenStatus::Unreadable => Err(format!(
            "`abaqus {}` gave no token count for feature {TOKEN_FEATURE} (exit {:?}{}); for a DSLS server set ${LICENCE_QUERY_ENV}",
            args.join(" "),
            out.exit_code,
            out.last_words().map(|w| format!(", last line: {w}")).unwrap_or_default()
        )),
    }
}

fn waited(e: QueryError, wait: Duration) -> String {
    match e {
        QueryError::TimedOut { program, .. } => {
            format!("{program} licensing gave no answer within {:.0} s (queued or unreachable licence server)", wait.as_secs_f64())
        }
        other => other.to_string(),
    }
}

fn site_check(words: &str, wait: Duration) -> Result<String, String> {
    let words: Vec<String> = words.split_whitespace().map(String::from).collect();
    let program = twinmorph_solver_api::launcher::find_program(&words[0], std::env::var_os("PATH").as_deref())
        .ok_or_else(|| format!("${LICENCE_QUERY_ENV}: {} is not an executable", words[0]))?;
    let l = Launcher { program, args: words[1..].to_vec(), source: twinmorph_solver_api::LauncherSource::EnvVar(LICENCE_QUERY_ENV.into()) };
    let out = query(&l, &[], wait).map_err(|e| waited(e, wait))?;
    let said = out.last_words().unwrap_or("no output").to_string();
    match out.exit_code {
        Some(0) => Ok(format!("${LICENCE_QUERY_ENV}: {said}")),
        code => Err(format!("${LICENCE_QUERY_ENV} (exit {code:?}): {said}")),
    }
}

/// The release the launcher reports, or why it reports none.
pub fn query_release(launcher: &Launcher) -> Result<String, String> {
    let out = query(launcher, &["information=release"], RELEASE_PROBE_TIMEOUT).map_err(|e| e.to_string())?;
    match parse_release(&out.stdout) {
        Some(r) if out.exit_code == Some(0) => Ok(r),
        _ => Err(format!(
            "{} information=release printed no release (exit {:?}{})",
            launcher.program.display(),
            out.exit_code,
            out.last_words().map(|w| format!(", last line: {w}")).unwrap_or_default()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_follow_the_documented_table() {
        let table: Vec<u32> = [1, 2, 4, 8, 16, 32].map(tokens_needed).to_vec();
        assert_eq!(table, vec![5, 6, 8, 12, 16, 21]);
    }

    #[test]
    fn releases_are_read_from_headers() {
        assert_eq!(parse_release("Abaqus JOB Job-1\nAbaqus Student Edition 2017\n").as_deref(), Some("Abaqus Student Edition 2017"));
        assert_eq!(parse_release("   Abaqus 6.23-1    Date 04-May-2019").as_deref(), Some("Abaqus 6.23-1"));
        assert_eq!(parse_release("Abaqus Release 2023.HF4\n").as_deref(), Some("Abaqus Release 2023.HF4"));
        assert_eq!(parse_release("Abaqus JOB Job-1 COMPLETED"), None);
        assert!(is_student_edition("Abaqus Student Edition 2017"));
    }

    #[test]
    fn lmstat_counts_tokens_and_queued_requests() {
        let text = "Users of abaqus:  (Total of 50 licenses issued;  Total of 44 licenses in use)\n\n  \"abaqus\" v62023, vendor: ABAQUSLM\n    ana node1 /dev/pts/1 (v62023) (srv/27000 101), start Mon 12/21 9:00, 6 licenses\n    bob node2 /dev/pts/2 (v62023) (srv/27000 102), start Mon 12/21 9:05, 8 licenses (queued)\nUsers of cae:  (Total of 5 licenses issued;  Total of 0 licenses in use)\n";
        assert_eq!(parse_lmstat(text, "abaqus"), TokenStatus::Counted { issued: 50, in_use: 44, queued: 1 });
        assert_eq!(parse_lmstat(text, "cae"), TokenStatus::Counted { issued: 5, in_use: 0, queued: 0 });
        let down = "lmstat - Copyright (c) 1989-2019 Flexera.\nError getting status: Cannot connect to license server system. (-15,570:115 \"Operation now in progress\")\n";
        assert!(matches!(parse_lmstat(down, "abaqus"), TokenStatus::Unavailable(l) if l.starts_with("Error getting status")));
        assert_eq!(parse_lmstat("hello\n", "abaqus"), TokenStatus::Unreadable);
    }
}
