//! `twinmorph solvers` and the probes behind `--solver auto`: which solvers this machine has,
//! their versions and launchers, and why a solver is not usable here.

use super::{CliError, Outcome};
use crate::solver_choice::{parse_order, SolverKind, DEFAULT_ORDER};
use anyhow::anyhow;
use std::time::Duration;
use twinmorph_morph::report::SolverStatus;
use twinmorph_solver_api::{Launcher, LauncherSource};

/// Environment settings of the preference order and the licence wait.
pub const ORDER_ENV: &str = "TWINMORPH_SOLVER_ORDER";
pub const LICENCE_WAIT_ENV: &str = "TWINMORPH_LICENCE_WAIT";
const DEFAULT_LICENCE_WAIT_S: f64 = 10.0;

/// How `auto` looks for a solver.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SolverPreference {
    /// The order `--solver auto` tries solvers in, e.g. `calculix,abaqus,builtin` (default:
    /// `$TWINMORPH_SOLVER_ORDER`, else abaqus,calculix,builtin).
    #[arg(long, value_name = "LIST")]
    pub solver_order: Option<String>,
    /// Seconds the Abaqus licence query may take; a query still waiting then (a queued
    /// licence, an unreachable server) counts as no licence (default: `$TWINMORPH_LICENCE_WAIT`, else 10).
    #[arg(long, value_name = "S")]
    pub licence_wait: Option<f64>,
}

impl SolverPreference {
    /// The order and where it came from.
    pub fn order(&self) -> Result<(Vec<SolverKind>, String), CliError> {
        let (text, from) = match (&self.solver_order, std::env::var(ORDER_ENV).ok().filter(|v| !v.trim().is_empty())) {
            (Some(t), _) => (t.clone(), "--solver-order".to_string()),
            (None, Some(t)) => (t, format!("${ORDER_ENV}")),
            (None, None) => return Ok((DEFAULT_ORDER.to_vec(), "default".into())),
        };
        let order = parse_order(&text).map_err(|e| CliError::Usage(anyhow!("{from} {text:?}: {e}")))?;
        Ok((order, from))
    }

    pub fn licence_wait(&self) -> Result<Duration, CliError> {
        let (s, from) = match (self.licence_wait, std::env::var(LICENCE_WAIT_ENV).ok().filter(|v| !v.trim().is_empty())) {
            (Some(s), _) => (s, "--licence-wait".to_string()),
            (None, Some(t)) => {
                let s = t
                    .trim()
                    .parse::<f64>()
                    .map_err(|_| CliError::Usage(anyhow!("${LICENCE_WAIT_ENV} {t:?} is not a number of seconds")))?;
                (s, format!("${LICENCE_WAIT_ENV}"))
            }
            (None, None) => (DEFAULT_LICENCE_WAIT_S, String::new()),
        };
        if !(s > 0.0 && s <= 3600.0) {
            return Err(CliError::Usage(anyhow!("{from} must be in (0, 3600] seconds, got {s}")));
        }
        Ok(Duration::from_secs_f64(s))
    }
}

fn source_text(l: &Launcher) -> String {
    match &l.source {
        LauncherSource::Configured => "configured command".into(),
        LauncherSource::EnvVar(v) => format!("from ${v}"),
        LauncherSource::Wrapper(p) => format!("site wrapper {}", p.display()),
        LauncherSource::SearchPath => "from PATH".into(),
    }
}

fn status(kind: SolverKind) -> SolverStatus {
    SolverStatus { solver: kind.id().into(), usable: false, version: None, program: None, detail: None, reason: None, skipped: None }
}

/// What `kind` is on this machine for a run of `threads` threads. `full` also asks for a
/// licence (Abaqus) and holds an old ccx against it; without it only the launcher must exist.
pub fn probe(kind: SolverKind, threads: usize, licence_wait: Duration, full: bool) -> SolverStatus {
    let mut s = status(kind);
    let launcher = match kind {
        SolverKind::Builtin => {
            s.usable = true;
            s.version = Some(format!("twinmorph {} built-in shell solver", env!("CARGO_PKG_VERSION")));
            s.detail = Some("in process, no licence".into());
            return s;
        }
        SolverKind::Calculix => twinmorph_calculix::CalculixSolver::new().launcher(),
        SolverKind::Abaqus => twinmorph_abaqus::AbaqusSolver::new().launcher(),
    };
    let l = match launcher {
        Ok(l) => l,
        Err(e) => {
            s.reason = Some(e.to_string());
            return s;
        }
    };
    s.program = Some(l.program.display().to_string());
    s.detail = Some(source_text(&l));
    let checked = match kind {
        SolverKind::Calculix => probe_calculix(&l, &mut s, full),
        _ => probe_abaqus(&l, &mut s, threads, licence_wait, full),
    };
    match checked {
        Ok(()) => s.usable = true,
        Err(why) => s.reason = Some(why),
    }
    s
}

fn probe_calculix(l: &Launcher, s: &mut SolverStatus, full: bool) -> Result<(), String> {
    use twinmorph_calculix::{query_version, version_number, MIN_VERSION};
    let v = query_version(l).map_err(|e| format!("does not answer its version probe: {e}"))?;
    s.version = Some(format!("CalculiX {v}"));
    match version_number(&v) {
        Some(n) if n < MIN_VERSION && full => {
            Err(format!("version {v} is older than {}.{}, the oldest auto picks", MIN_VERSION.0, MIN_VERSION.1))
        }
        _ => Ok(()),
    }
}

fn probe_abaqus(l: &Launcher, s: &mut SolverStatus, threads: usize, wait: Duration, full: bool) -> Result<(), String> {
    use twinmorph_abaqus::licence::{check_licence, query_release};
    s.version = Some(query_release(l).map_err(|e| format!("does not answer its release query: {e}"))?);
    if full {
        let tokens = check_licence(l, threads, wait).map_err(|e| format!("no licence: {e}"))?;
        s.detail = Some(format!("{}, {tokens}", s.detail.take().unwrap_or_default()));
    }
    Ok(())
}

#[derive(Debug, clap::Args)]
pub struct SolversArgs {
    /// Print the list as JSON.
    #[arg(long)]
    pub json: bool,
    /// Threads a run would use (the Abaqus tokens needed depend on them; default: the cores
    /// this process may use).
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub preference: SolverPreference,
}

pub fn run(args: SolversArgs) -> Result<Outcome, CliError> {
    let threads = super::limits::thread_count(args.threads)?;
    let (order, from) = args.preference.order()?;
    let wait = args.preference.licence_wait()?;
    let listed: Vec<SolverStatus> = order.iter().map(|&k| probe(k, threads, wait, true)).collect();
    let pick = listed.iter().find(|s| s.usable).map(|s| s.solver.clone());
    if args.json {
        let order: Vec<&str> = order.iter().map(|k| k.id()).collect();
        let value = serde_json::json!({ "order": order, "order_from": from, "threads": threads, "auto": pick, "solvers": listed });
        return super::exit::print_stdout(&(serde_json::to_string_pretty(&value).unwrap_or_default() + "\n")).map(|()| Outcome::Ok);
    }
    let mut text = format!("solvers in the order auto tries them ({from}), for {threads} thread(s):\n");
    for s in &listed {
        let state = if s.usable { "usable" } else { "not usable" };
        text.push_str(&format!("  {:<9} {state}\n", s.solver));
        for (label, value) in [("version", &s.version), ("launcher", &s.program), ("details", &s.detail), ("why not", &s.reason)] {
            if let Some(v) = value {
                text.push_str(&format!("    {label:<9} {v}\n"));
            }
        }
    }
    text.push_str(&match pick {
        Some(p) => format!("auto picks {p} for a deck it can model (a deck it cannot model goes to the next usable one)\n"),
        None => "auto finds no usable solver\n".into(),
    });
    super::exit::print_stdout(&text).map(|()| Outcome::Ok)
}
