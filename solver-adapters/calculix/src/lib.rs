//! CalculiX (`ccx`) adapter: writes the model definition plus a morph step, runs `ccx -i JOB`
//! in the job directory and reads the displacements back from the `.dat`, trusting nothing.
//!
//! `solve` = [`check_restrained`] → [`invocation`] (pure) → [`clean_stale`] → the process
//! runner → [`collect`] (reads the job directory only). Each step is testable on its own.
//! The job directories and the model definition come from [`ExternalJobs`].

pub mod dat;
pub mod deck;
pub mod status;
pub mod superpose;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Duration;
use twinmorph_solver_api::{
    check_physics, check_restrained, resolve_launcher, Capabilities, Displacements, ExternalJobs, Finished, Invocation, Launcher,
    LauncherSpec, PhysicsTolerance, ProcessRunner, RunOptions, SolveError, SolveJob, Solver,
};

/// Environment variable naming the ccx command (e.g. `srun -n1 /opt/ccx/bin/ccx_2.21`).
pub const ENV_VAR: &str = "TWINMORPH_CCX";

/// Files of a job that must never be mistaken for results of the next run.
pub fn output_files(name: &str) -> Vec<String> {
    ["dat", "sta", "frd", "cvg", "12d", "stdout", "stderr"]
        .iter()
        .map(|e| format!("{name}.{e}"))
        .chain(["spooles.out".to_string()])
        .collect()
}

/// How ccx is found: [`LauncherSpec`] for `calculix` / `TWINMORPH_CCX` / `ccx`.
pub fn launcher_spec(configured: Option<Vec<String>>) -> LauncherSpec {
    LauncherSpec { adapter: "calculix".into(), env_var: ENV_VAR.into(), default_program: "ccx".into(), configured }
}

/// The command line of one job: `<launcher> -i <name>` in the job directory `dir`, with the
/// deck (`model_deck` + morph step) as the one file to write and `OMP_NUM_THREADS` from the limits.
pub fn invocation(launcher: &Launcher, job: &SolveJob<'_>, dir: &Path, model_deck: &str) -> Result<Invocation, SolveError> {
    deck_invocation(launcher, job.name, dir, deck::full_deck(job, model_deck)?, job.limits.threads)
}

/// `<launcher> -i <name>` in `dir` with `deck` as `name.inp`, on `threads` threads.
pub fn deck_invocation(launcher: &Launcher, name: &str, dir: &Path, deck: String, threads: usize) -> Result<Invocation, SolveError> {
    if dir.to_string_lossy().contains(char::is_whitespace) {
        return Err(SolveError::ModelRefused(format!("job directory {} contains blanks; ccx strips them", dir.display())));
    }
    let mut args = launcher.args.clone();
    args.extend(["-i".to_string(), name.to_string()]);
    Ok(Invocation {
        program: launcher.program.clone(),
        args,
        env: vec![
            ("OMP_NUM_THREADS".into(), threads.max(1).to_string()),
            // Unbuffered Fortran output: the stdout tail survives a kill.
            ("GFORTRAN_UNBUFFERED_PRECONNECTED".into(), "y".into()),
        ],
        cwd: dir.to_path_buf(),
        files: vec![(PathBuf::from(format!("{name}.inp")), deck)],
        stdout_file: format!("{name}.stdout").into(),
        stderr_file: format!("{name}.stderr").into(),
    })
}

/// Remove outputs of an earlier run in the job directory (ccx overwrites some, not all, and
/// writes `spooles.out` whatever the job name).
pub fn clean_stale(name: &str, dir: &Path) -> Result<(), SolveError> {
    for f in output_files(name) {
        let p = dir.join(&f);
        match std::fs::remove_file(&p) {
            Ok(()) => tracing::debug!(path = %p.display(), "removed stale output"),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(SolveError::io(p, e)),
        }
    }
    Ok(())
}

fn read_opt(p: &Path) -> Option<String> {
    std::fs::read(p).ok().map(|b| String::from_utf8_lossy(&b).into_owned())
}

fn mtime(p: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// The success rule on the logs of job `name` in `dir`.
fn check_logs(name: &str, dir: &Path, fin: &Finished, timeout: Duration) -> Result<(), SolveError> {
    let stdout_path = dir.join(format!("{name}.stdout"));
    let logs = status::RunLogs {
        stdout: read_opt(&stdout_path).unwrap_or_else(|| fin.stdout_tail.join("\n")),
        stderr: read_opt(&dir.join(format!("{name}.stderr"))).unwrap_or_else(|| fin.stderr_tail.join("\n")),
        spooles: read_opt(&dir.join("spooles.out")),
        sta: read_opt(&dir.join(format!("{name}.sta"))),
        stdout_path,
    };
    status::check_run(fin, &logs, timeout)
}

/// Read a finished job: success rule on the logs, then the single `U` block of the print
/// set (every model node, global axes, finite), then the physics check.
pub fn collect(job: &SolveJob<'_>, dir: &Path, fin: &Finished) -> Result<Displacements, SolveError> {
    collect_with(job, dir, fin, |text| displacements_from_dat(job, text))
}

/// [`collect`] of a job whose held rigid bodies are superposed ([`superpose::superposed`]).
pub fn collect_superposed(
    job: &SolveJob<'_>,
    dir: &Path,
    fin: &Finished,
    bodies: &[superpose::HeldBody],
) -> Result<Displacements, SolveError> {
    collect_with(job, dir, fin, |text| {
        let blocks = dat::parse_dat(text).map_err(|e| (e.line, e.message))?;
        superpose::superposed(job, bodies, &blocks)
    })
}

fn collect_with(
    job: &SolveJob<'_>,
    dir: &Path,
    fin: &Finished,
    read: impl Fn(&str) -> Result<Displacements, (usize, String)>,
) -> Result<Displacements, SolveError> {
    check_logs(job.name, dir, fin, job.limits.timeout)?;

    let dat_path = dir.join(format!("{}.dat", job.name));
    let inp_path = dir.join(format!("{}.inp", job.name));
    let text = std::fs::read_to_string(&dat_path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => SolveError::ResultsMissing { path: dat_path.clone() },
        _ => SolveError::io(&dat_path, e),
    })?;
    let invalid = |line: usize, message: String| SolveError::ResultsInvalid { path: dat_path.clone(), line, message };
    if let (Some(d), Some(i)) = (mtime(&dat_path), mtime(&inp_path)) {
        if d < i {
            return Err(invalid(0, "older than the deck of this run: stale results from an earlier run".into()));
        }
    }
    let u = read(&text).map_err(|(l, m)| invalid(l, m))?;
    check_physics(job.load, job.coords, &u, &tolerance(job.model))?;
    Ok(u)
}

/// The `U` block of [`deck::PRINT_NSET`] mapped onto dense node indices.
pub fn displacements_from_dat(job: &SolveJob<'_>, text: &str) -> Result<Displacements, (usize, String)> {
    let blocks = dat::parse_dat(text).map_err(|e| (e.line, e.message))?;
    let u_blocks: Vec<&dat::DatBlock> =
        blocks.iter().filter(|b| b.kind == "displacements" && b.set.eq_ignore_ascii_case(deck::PRINT_NSET)).collect();
    let block = match u_blocks.as_slice() {
        [one] => *one,
        [] => return Err((0, format!("no displacement block for set {}", deck::PRINT_NSET))),
        many => return Err((many[1].line, format!("{} displacement blocks, expected one", many.len()))),
    };
    displacements_from_block(job, block)
}

/// One `U` block on dense node indices: every model node once, global axes, finite.
pub fn displacements_from_block(job: &SolveJob<'_>, block: &dat::DatBlock) -> Result<Displacements, (usize, String)> {
    let index: HashMap<i64, usize> = job.model.node_ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    let mut u = vec![[f64::NAN; 3]; job.model.node_count()];
    let mut seen = vec![false; u.len()];
    for r in &block.rows {
        let Some(&i) = index.get(&r.node) else {
            return Err((r.line, format!("node {} is not in the model", r.node)));
        };
        if r.local {
            return Err((r.line, format!("node {} printed in local axes despite GLOBAL=YES", r.node)));
        }
        if r.values.len() < 3 || r.values[..3].iter().any(|v| !v.is_finite()) {
            return Err((r.line, format!("node {}: not three finite values", r.node)));
        }
        if std::mem::replace(&mut seen[i], true) {
            return Err((r.line, format!("node {} printed twice", r.node)));
        }
        u[i] = [r.values[0], r.values[1], r.values[2]];
    }
    if let Some(i) = seen.iter().position(|s| !s) {
        let missing = seen.iter().filter(|s| !**s).count();
        return Err((block.line, format!("{missing} model node(s) missing from the block, first {}", job.model.node_ids[i])));
    }
    Ok(Displacements { u })
}

/// The CalculiX adapter.
#[derive(Debug, Clone)]
pub struct CalculixSolver {
    /// An explicit command (argv words); `None` = `$TWINMORPH_CCX`, wrapper, PATH.
    pub command: Option<Vec<String>>,
    pub runner: ProcessRunner,
    /// Observed instead of the global cancellation token when set (tests).
    pub run_options: RunOptions,
    /// Where jobs run and how the model definition is written; a solve without it is refused.
    pub jobs: Option<ExternalJobs>,
    /// Rigid bodies with a free reference and this many members are superposed.
    pub superposed_members: usize,
}

impl Default for CalculixSolver {
    fn default() -> Self {
        CalculixSolver {
            command: None,
            runner: ProcessRunner,
            run_options: RunOptions::default(),
            jobs: None,
            superposed_members: superpose::SUPERPOSED_MEMBERS,
        }
    }
}

impl CalculixSolver {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn with_command(words: Vec<String>) -> Self {
        CalculixSolver { command: Some(words), ..Self::default() }
    }

    pub fn with_jobs(self, jobs: ExternalJobs) -> Self {
        CalculixSolver { jobs: Some(jobs), ..self }
    }

    pub fn launcher(&self) -> Result<Launcher, SolveError> {
        resolve_launcher(&launcher_spec(self.command.clone()))
    }

    /// The whole solve; see the crate docs for the steps.
    pub async fn run_job(&self, job: &SolveJob<'_>) -> Result<Displacements, SolveError> {
        check_restrained(job.model, job.coords, job.load)?;
        if let Some(normals) = job.normals {
            check_expansion(job.model, job.coords, normals)?;
        }
        let jobs = self.jobs.as_ref().ok_or_else(|| SolveError::ModelRefused("the CalculiX adapter has no job directory".into()))?;
        let launcher = self.launcher()?;
        let (dir, model_deck) = jobs.prepare(job)?;
        let bodies = superpose::held_bodies(job, &model_deck, self.superposed_members);
        let inv = if bodies.is_empty() {
            invocation(&launcher, job, &dir, &model_deck)?
        } else {
            tracing::info!("ccx: {} rigid bod(ies) with a free reference solved held, then superposed", bodies.len());
            deck::check_model_deck(&model_deck, Some(20))?;
            let text = format!("{}\n{}", model_deck.trim_end_matches('\n'), superpose::steps(job, &bodies)?);
            deck_invocation(&launcher, job.name, &dir, text, job.limits.threads)?
        };
        clean_stale(job.name, &dir)?;
        let fin = self.runner.run_with(&inv, &job.limits, &self.run_options).await?;
        if bodies.is_empty() {
            collect(job, &dir, &fin)
        } else {
            collect_superposed(job, &dir, &fin, &bodies)
        }
    }

    /// Run a whole deck as it is (`twinmorph solve`): `deck` as `dir/name.inp`, then the
    /// success rule; returns the `.dat` ccx wrote.
    pub async fn run_deck(
        &self,
        dir: &Path,
        name: &str,
        deck: String,
        limits: &twinmorph_solver_api::Limits,
    ) -> Result<String, SolveError> {
        let inv = deck_invocation(&self.launcher()?, name, dir, deck, limits.threads)?;
        clean_stale(name, dir)?;
        let fin = self.runner.run_with(&inv, limits, &self.run_options).await?;
        check_logs(name, dir, &fin, limits.timeout)?;
        let dat = dir.join(format!("{name}.dat"));
        std::fs::read_to_string(&dat).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => SolveError::ResultsMissing { path: dat.clone() },
            _ => SolveError::io(&dat, e),
        })
    }
}

/// The oldest ccx that `auto` picks: the input and `.dat` rules of docs/SOLVERS.md are those of
/// 2.11 (the test suite read) to 2.20 (the release run); an older one runs only when asked for.
pub const MIN_VERSION: (u32, u32) = (2, 11);

/// How long `ccx -v` may take before the launcher counts as broken.
pub const VERSION_PROBE_TIMEOUT: Duration = Duration::from_secs(10);

/// The version in `ccx -v` output (`This is Version 2.20` → `2.20`).
pub fn parse_version(stdout: &str) -> Option<String> {
    let line = stdout.lines().find(|l| l.contains("Version"))?;
    let v = line[line.find("Version")? + "Version".len()..].trim();
    (!v.is_empty()).then(|| v.to_string())
}

/// `(major, minor)` of a version such as `2.20` or `2.21.1`.
pub fn version_number(v: &str) -> Option<(u32, u32)> {
    let mut parts = v.split(|c: char| !c.is_ascii_digit());
    Some((parts.next()?.parse().ok()?, parts.next()?.parse().ok()?))
}

/// Ask the launcher for its version, bounded in time; the error says why there is none.
pub fn query_version(l: &Launcher) -> Result<String, String> {
    let out = twinmorph_solver_api::query(l, &["-v"], VERSION_PROBE_TIMEOUT).map_err(|e| e.to_string())?;
    parse_version(&out.stdout).ok_or_else(|| {
        let said = out.last_words().map(|w| format!(": {w}")).unwrap_or_default();
        format!("{} -v printed no version (exit {:?}){said}", l.program.display(), out.exit_code)
    })
}

impl Solver for CalculixSolver {
    fn id(&self) -> &'static str {
        "calculix"
    }

    fn probe(&self) -> Result<Capabilities, SolveError> {
        let l = self.launcher()?;
        let version = query_version(&l).map(|v| format!("CalculiX {v}")).unwrap_or_else(|_| "CalculiX (version unknown)".into());
        Ok(Capabilities { version, program: Some(l.program), in_process: false })
    }

    fn solve(&mut self, job: &SolveJob<'_>) -> impl std::future::Future<Output = Result<Displacements, SolveError>> + Send {
        let this = self.clone();
        let job = *job;
        async move { this.run_job(&job).await }
    }
}

/// ccx expands a second-order shell into a solid, and the shell-node displacement it prints
/// meets a prescribed value only to about 10⁻⁴ of it (measured on an S8R plate: 9.3e-5 mm of
/// 1.16 mm). First-order shells meet it to the printed digits. The morph needs 10⁻² mm.
fn tolerance(model: &twinmorph_solver_api::FeModel) -> PhysicsTolerance {
    use twinmorph_solver_api::ElementFamily;
    let second_order = model.elements.iter().any(|e| matches!(e.family, ElementFamily::Shell6 | ElementFamily::Shell8));
    let exact = PhysicsTolerance::default();
    if second_order {
        PhysicsTolerance { abs: 1e-4, rel: 2e-4, ..exact }
    } else {
        exact
    }
}

/// Refuse shells that ccx would expand into inverted solids (it stops with "nonpositive
/// jacobian" after reading the whole deck), naming them and what helps.
pub fn check_expansion(model: &twinmorph_solver_api::FeModel, coords: &[[f64; 3]], normals: &[[f64; 3]]) -> Result<(), SolveError> {
    let bad = twinmorph_solver_api::inp_step::inverted_expansions(model, coords, normals);
    if bad.is_empty() {
        return Ok(());
    }
    let ids: Vec<String> = bad.iter().map(|id| id.to_string()).collect();
    Err(SolveError::ModelRefused(status::inverted_solids(&ids, "would be inverted")))
}
