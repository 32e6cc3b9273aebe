//! Abaqus adapter: the shared `.inp` morph step (`*EQUATION` + one dummy node) plus an ASCII
//! `.fil` request; `abaqus job=J … interactive`; results from `.fil` (or `.dat`).
//!
//! Abaqus is not licensed on the development machine: the readers and success rules are tested
//! on real public files, the invocation by snapshot, the run itself with stand-in scripts.

pub mod dat;
pub mod fil;
pub mod licence;
pub mod status;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Duration;
use twinmorph_solver_api::inp_step as idiom;
use twinmorph_solver_api::{
    check_physics, check_restrained, resolve_launcher, CancelToken, Capabilities, Displacements, ExternalJobs, Finished, Invocation,
    Launcher, LauncherSpec, PhysicsTolerance, ProcessRunner, RunOptions, SolveError, SolveJob, Solver,
};

/// Environment variable naming the Abaqus command (e.g. `/opt/SIMULIA/Commands/abq2023`).
pub const ENV_VAR: &str = "TWINMORPH_ABAQUS";

/// Output requests added inside the morph step: full-precision `.fil` results.
pub fn fil_request() -> String {
    format!("*FILE FORMAT, ASCII\n*NODE FILE, NSET={}, GLOBAL=YES\nU\n", idiom::PRINT_NSET)
}

/// The deck Abaqus reads: model definition + the shared morph step + `.fil` request.
pub fn full_deck(job: &SolveJob<'_>, model_deck: &str) -> Result<String, SolveError> {
    idiom::check_model_deck(model_deck, None)?;
    let mut deck = model_deck.to_string();
    if !deck.ends_with('\n') {
        deck.push('\n');
    }
    deck.push_str(&idiom::morph_step(job, &fil_request())?);
    Ok(deck)
}

pub fn launcher_spec(configured: Option<Vec<String>>) -> LauncherSpec {
    LauncherSpec { adapter: "abaqus".into(), env_var: ENV_VAR.into(), default_program: "abaqus".into(), configured }
}

/// A site's parallel and memory settings: `mp_mode=threads|mpi`, `memory=…`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AbaqusOptions {
    pub mp_mode: Option<String>,
    pub memory: Option<String>,
}

impl AbaqusOptions {
    /// `mp_mode` is `threads` or `mpi`; `memory` a number with `%`, `kb`, `mb`, `gb` or `tb`.
    pub fn check(&self) -> Result<(), String> {
        if let Some(m) = self.mp_mode.as_deref().filter(|m| !matches!(*m, "threads" | "mpi")) {
            return Err(format!("Abaqus mp_mode {m:?} must be threads or mpi"));
        }
        if let Some(m) = &self.memory {
            let t = m.trim().to_ascii_lowercase();
            let digits = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
            let ok = digits > 0
                && t[..digits].parse::<f64>().is_ok_and(|v| v > 0.0)
                && ["", "%", "kb", "mb", "gb", "tb"].contains(&t[digits..].trim());
            if !ok {
                return Err(format!("Abaqus memory {m:?} must be like 90% or 16 gb"));
            }
        }
        Ok(())
    }
}

/// `abaqus job=J input=J.inp cpus=N scratch=<job dir> ask_delete=OFF interactive`.
pub fn invocation(launcher: &Launcher, job: &SolveJob<'_>, dir: &Path, model_deck: &str) -> Result<Invocation, SolveError> {
    invocation_with(launcher, job, dir, model_deck, &AbaqusOptions::default())
}

/// [`invocation`] with `mp_mode=` and `memory=` before `interactive` when set.
pub fn invocation_with(
    launcher: &Launcher,
    job: &SolveJob<'_>,
    dir: &Path,
    model_deck: &str,
    o: &AbaqusOptions,
) -> Result<Invocation, SolveError> {
    let deck = full_deck(job, model_deck)?;
    let mut args = launcher.args.clone();
    args.extend([
        format!("job={}", job.name),
        format!("input={}.inp", job.name),
        format!("cpus={}", job.limits.threads.max(1)),
        format!("scratch={}", dir.display()),
        "ask_delete=OFF".into(),
    ]);
    args.extend(o.mp_mode.iter().map(|m| format!("mp_mode={m}")));
    args.extend(o.memory.iter().map(|m| format!("memory={m}")));
    args.push("interactive".into());
    Ok(Invocation {
        program: launcher.program.clone(),
        args,
        env: vec![],
        cwd: dir.to_path_buf(),
        files: vec![(PathBuf::from(format!("{}.inp", job.name)), deck)],
        stdout_file: format!("{}.stdout", job.name).into(),
        stderr_file: format!("{}.stderr", job.name).into(),
    })
}

/// `abaqus job=J terminate`, run after a timeout before the group is killed (old releases
/// hang on exit and leave `standard` running).
pub fn terminate_invocation(launcher: &Launcher, job: &SolveJob<'_>, dir: &Path) -> Invocation {
    let mut args = launcher.args.clone();
    args.extend([format!("job={}", job.name), "terminate".into()]);
    Invocation {
        program: launcher.program.clone(),
        args,
        cwd: dir.to_path_buf(),
        stdout_file: format!("{}.terminate.stdout", job.name).into(),
        stderr_file: format!("{}.terminate.stderr", job.name).into(),
        ..Default::default()
    }
}

/// Job files an earlier run may have left (a stale `.lck` would also block the next run).
pub fn output_files(name: &str) -> Vec<String> {
    ["dat", "fil", "msg", "sta", "log", "odb", "lck", "com", "prt", "sim", "stdout", "stderr"]
        .iter()
        .map(|e| format!("{name}.{e}"))
        .collect()
}

pub fn clean_stale(name: &str, dir: &Path) -> Result<(), SolveError> {
    for f in output_files(name) {
        let p = dir.join(f);
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(SolveError::io(p, e)),
        }
    }
    Ok(())
}

fn mtime(p: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

fn read_opt(p: &Path) -> Option<String> {
    std::fs::read(p).ok().map(|b| String::from_utf8_lossy(&b).into_owned())
}

/// Read the job's files from its directory.
pub fn read_logs(job: &SolveJob<'_>, dir: &Path, fin: &Finished) -> status::AbaqusLogs {
    let f = |ext: &str| read_opt(&dir.join(format!("{}.{ext}", job.name)));
    status::AbaqusLogs {
        dir: dir.to_path_buf(),
        job: job.name.to_string(),
        stdout: f("stdout").unwrap_or_else(|| fin.stdout_tail.join("\n")),
        stderr: f("stderr").unwrap_or_else(|| fin.stderr_tail.join("\n")),
        log: f("log"),
        sta: f("sta"),
        msg: f("msg"),
        dat: f("dat"),
    }
}

/// Success rule, then displacements from the `.fil` (last increment, full precision) or,
/// without a `.fil`, from the last U table of the `.dat` (omitted rows = zero), then the
/// physics check.
pub fn collect(job: &SolveJob<'_>, dir: &Path, fin: &Finished) -> Result<Displacements, SolveError> {
    let logs = read_logs(job, dir, fin);
    status::check_abaqus(fin, &logs, job.limits.timeout)?;
    let inp_path = dir.join(format!("{}.inp", job.name));
    for ext in ["fil", "dat", "sta"] {
        let p = dir.join(format!("{}.{ext}", job.name));
        if let (Some(r), Some(i)) = (mtime(&p), mtime(&inp_path)) {
            if r < i {
                return Err(SolveError::ResultsInvalid {
                    path: p,
                    line: 0,
                    message: "older than the deck of this run: stale results from an earlier run".into(),
                });
            }
        }
    }
    let fil_path = dir.join(format!("{}.fil", job.name));
    let u = match read_opt(&fil_path) {
        Some(text) => displacements_from_fil(job.model.node_ids.as_slice(), &text)
            .map_err(|(line, message)| SolveError::ResultsInvalid { path: fil_path, line, message })?,
        None => {
            let dat_path = dir.join(format!("{}.dat", job.name));
            let text = logs.dat.as_deref().ok_or(SolveError::ResultsMissing { path: dat_path.clone() })?;
            displacements_from_dat(job.model.node_ids.as_slice(), text).map_err(|(line, message)| SolveError::ResultsInvalid {
                path: dat_path,
                line,
                message,
            })?
        }
    };
    check_physics(job.load, job.coords, &u, &PhysicsTolerance::default())?;
    Ok(u)
}

fn dense(node_ids: &[i64]) -> HashMap<i64, usize> {
    node_ids.iter().enumerate().map(|(i, &id)| (id, i)).collect()
}

/// U of every model node from the last increment of a `.fil` (errors name a physical line).
pub fn displacements_from_fil(node_ids: &[i64], text: &str) -> Result<Displacements, (usize, String)> {
    let records = fil::parse_fil(text).map_err(|e| (e.line, e.message))?;
    let incs = fil::nodal_by_increment(&records, 101).map_err(|e| (e.line, e.message))?;
    let last = incs.iter().rev().find(|i| !i.values.is_empty()).ok_or((0, "no U records (101)".to_string()))?;
    let index = dense(node_ids);
    let mut u = vec![[0.0; 3]; node_ids.len()];
    let mut seen = vec![false; node_ids.len()];
    for (node, v) in &last.values {
        let Some(&i) = index.get(node) else { continue };
        if v.len() < 3 || v[..3].iter().any(|c| !c.is_finite()) {
            return Err((0, format!("node {node}: U needs three finite components, got {v:?}")));
        }
        u[i] = [v[0], v[1], v[2]];
        seen[i] = true;
    }
    if let Some(i) = seen.iter().position(|s| !s) {
        return Err((0, format!("node {} has no U record in step {} increment {}", node_ids[i], last.step, last.increment)));
    }
    Ok(Displacements { u })
}

/// U of every model node from the last U table of a `.dat`; a model node without a row was
/// omitted by Abaqus because all its values are zero.
pub fn displacements_from_dat(node_ids: &[i64], text: &str) -> Result<Displacements, (usize, String)> {
    let tables = dat::parse_node_tables(text)?;
    let t = tables
        .iter()
        .rev()
        .find(|t| t.columns.first().map(String::as_str) == Some("U1"))
        .ok_or((0, "no NODE OUTPUT table with U1".to_string()))?;
    let index = dense(node_ids);
    let mut u = vec![[0.0; 3]; node_ids.len()];
    for (node, v) in &t.rows {
        if let Some(&i) = index.get(node) {
            if v.len() < 3 || v[..3].iter().any(|c| !c.is_finite()) {
                return Err((t.line, format!("node {node}: U needs three finite components")));
            }
            u[i] = [v[0], v[1], v[2]];
        }
    }
    Ok(Displacements { u })
}

/// What to do when the licence is unavailable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LicencePolicy {
    /// Further attempts after a licence failure (0 = fail at once).
    pub retries: u32,
    pub wait: Duration,
}

impl Default for LicencePolicy {
    fn default() -> Self {
        LicencePolicy { retries: 0, wait: Duration::from_secs(300) }
    }
}

/// The Abaqus adapter.
#[derive(Debug, Clone, Default)]
pub struct AbaqusSolver {
    /// An explicit command (argv words); `None` = `$TWINMORPH_ABAQUS`, wrapper, PATH.
    pub command: Option<Vec<String>>,
    pub licence: LicencePolicy,
    pub runner: ProcessRunner,
    /// Token observed instead of the global one (tests).
    pub cancel: Option<CancelToken>,
    /// Where jobs run and how the model definition is written; a solve without it is refused.
    pub jobs: Option<ExternalJobs>,
    pub options: AbaqusOptions,
}

impl AbaqusSolver {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn with_command(words: Vec<String>) -> Self {
        AbaqusSolver { command: Some(words), ..Self::default() }
    }

    pub fn with_jobs(self, jobs: ExternalJobs) -> Self {
        AbaqusSolver { jobs: Some(jobs), ..self }
    }

    pub fn launcher(&self) -> Result<Launcher, SolveError> {
        resolve_launcher(&launcher_spec(self.command.clone()))
    }

    pub async fn run_job(&self, job: &SolveJob<'_>) -> Result<Displacements, SolveError> {
        check_restrained(job.model, job.coords, job.load)?;
        let jobs = self.jobs.as_ref().ok_or_else(|| SolveError::ModelRefused("the Abaqus adapter has no job directory".into()))?;
        let launcher = self.launcher()?;
        let (dir, model_deck) = jobs.prepare(job)?;
        let inv = invocation_with(&launcher, job, &dir, &model_deck, &self.options)?;
        let opts = RunOptions { cancel: self.cancel.clone(), on_timeout: Some(terminate_invocation(&launcher, job, &dir)) };
        let token = self.cancel.clone().unwrap_or_else(|| CancelToken::global().clone());
        let mut attempt = 0;
        loop {
            clean_stale(job.name, &dir)?;
            let fin = self.runner.run_with(&inv, &job.limits, &opts).await?;
            match collect(job, &dir, &fin) {
                Err(e @ SolveError::Licence { .. }) if attempt < self.licence.retries => {
                    attempt += 1;
                    tracing::warn!("{e}; retry {attempt} of {} in {:?}", self.licence.retries, self.licence.wait);
                    tokio::select! {
                        _ = tokio::time::sleep(self.licence.wait) => {}
                        _ = token.cancelled() => return Err(SolveError::Interrupted),
                    }
                }
                other => return other,
            }
        }
    }
}

impl Solver for AbaqusSolver {
    fn id(&self) -> &'static str {
        "abaqus"
    }

    /// Finds the executable; does not check out a licence.
    fn probe(&self) -> Result<Capabilities, SolveError> {
        let l = self.launcher()?;
        Ok(Capabilities { version: "Abaqus (version not queried)".into(), program: Some(l.program), in_process: false })
    }

    fn solve(&mut self, job: &SolveJob<'_>) -> impl std::future::Future<Output = Result<Displacements, SolveError>> + Send {
        let this = self.clone();
        let job = *job;
        async move { this.run_job(&job).await }
    }
}
