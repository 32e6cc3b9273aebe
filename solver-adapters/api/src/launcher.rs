//! Which program starts a solver: a configured command, an environment variable, a site
//! wrapper script (`solver-adapters/<name>/run`, e.g. for `module load` or `srun`) or PATH.

use crate::SolveError;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// Where a [`Launcher`] came from (for `probe` and messages).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LauncherSource {
    Configured,
    EnvVar(String),
    Wrapper(PathBuf),
    SearchPath,
}

/// A command prefix: the solver's own arguments are appended to `args`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Launcher {
    pub program: PathBuf,
    pub args: Vec<String>,
    pub source: LauncherSource,
}

/// How an adapter looks for its solver.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LauncherSpec {
    /// Adapter directory name under `solver-adapters/` (`calculix`, `abaqus`).
    pub adapter: String,
    /// Environment variable holding a command (`TWINMORPH_CCX`): split at whitespace, no
    /// shell quoting; the first word is a path or a name looked up in PATH.
    pub env_var: String,
    /// Program looked up in PATH when nothing else is configured (`ccx`, `abaqus`).
    pub default_program: String,
    /// An explicitly configured command (argv words), taking precedence over everything.
    pub configured: Option<Vec<String>>,
}

/// The filesystem and environment facts resolution depends on (so the rule is testable).
#[derive(Debug, Clone, Default)]
pub struct LauncherEnv {
    pub env_value: Option<String>,
    /// Directories that may hold `<adapter>/run`.
    pub wrapper_roots: Vec<PathBuf>,
    pub path_var: Option<OsString>,
}

impl LauncherEnv {
    /// Facts of this process: `$<env_var>`, the wrapper root `$TWINMORPH_WRAPPER_DIR`, and
    /// `$PATH`. Relative paths in them are made absolute here, against the directory the
    /// process started in: the solver later runs in its job directory. The working directory
    /// itself is never searched (a planted `solver-adapters/*/run` must not run).
    pub fn current(spec: &LauncherSpec) -> Self {
        let cwd = std::env::current_dir().ok();
        let absolute = |p: PathBuf| match &cwd {
            Some(base) if p.is_relative() => base.join(p),
            _ => p,
        };
        let roots =
            std::env::var_os("TWINMORPH_WRAPPER_DIR").filter(|d| !d.is_empty()).map(|d| absolute(PathBuf::from(d))).into_iter().collect();
        let env_value = std::env::var(&spec.env_var).ok().filter(|v| !v.trim().is_empty()).map(|v| {
            let mut words: Vec<String> = v.split_whitespace().map(String::from).collect();
            if words[0].contains('/') {
                words[0] = absolute(PathBuf::from(&words[0])).to_string_lossy().into_owned();
            }
            words.join(" ")
        });
        LauncherEnv { env_value, wrapper_roots: roots, path_var: std::env::var_os("PATH") }
    }
}

/// Resolve with this process's environment.
pub fn resolve_launcher(spec: &LauncherSpec) -> Result<Launcher, SolveError> {
    resolve_launcher_in(spec, &LauncherEnv::current(spec))
}

/// Precedence: configured command, then `$<env_var>`, then the first executable
/// `<root>/<adapter>/run`, then `default_program` in PATH.
pub fn resolve_launcher_in(spec: &LauncherSpec, env: &LauncherEnv) -> Result<Launcher, SolveError> {
    if let Some(words) = spec.configured.as_ref().filter(|w| !w.is_empty()) {
        let program = find_program(&words[0], env.path_var.as_deref()).ok_or_else(|| not_found(&words[0], "configured solver command"))?;
        return Ok(Launcher { program, args: words[1..].to_vec(), source: LauncherSource::Configured });
    }
    if let Some(value) = &env.env_value {
        let words: Vec<String> = value.split_whitespace().map(String::from).collect();
        if let Some(first) = words.first() {
            let program = find_program(first, env.path_var.as_deref()).ok_or_else(|| not_found(first, &format!("${}", spec.env_var)))?;
            return Ok(Launcher { program, args: words[1..].to_vec(), source: LauncherSource::EnvVar(spec.env_var.clone()) });
        }
    }
    for root in &env.wrapper_roots {
        let candidate = root.join(&spec.adapter).join("run");
        if is_executable(&candidate) {
            return Ok(Launcher { program: candidate.clone(), args: Vec::new(), source: LauncherSource::Wrapper(candidate) });
        }
    }
    let program = find_program(&spec.default_program, env.path_var.as_deref()).ok_or_else(|| {
        not_found(&spec.default_program, &format!("PATH (set ${} or $TWINMORPH_WRAPPER_DIR with {}/run)", spec.env_var, spec.adapter))
    })?;
    Ok(Launcher { program, args: Vec::new(), source: LauncherSource::SearchPath })
}

fn not_found(what: &str, where_: &str) -> SolveError {
    SolveError::NotFound { what: format!("{what} (from {where_})") }
}

/// A word containing `/` is a path; otherwise it is searched in the absolute directories of
/// `path_var` (empty and relative entries such as `.` would search the working directory).
pub fn find_program(word: &str, path_var: Option<&std::ffi::OsStr>) -> Option<PathBuf> {
    if word.contains('/') {
        let p = PathBuf::from(word);
        return is_executable(&p).then_some(p);
    }
    std::env::split_paths(path_var?).filter(|dir| dir.is_absolute()).map(|dir| dir.join(word)).find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0).unwrap_or(false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn exe(path: &Path) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, "#!/bin/sh\n").unwrap();
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
    }

    fn spec(configured: Option<Vec<String>>) -> LauncherSpec {
        LauncherSpec { adapter: "calculix".into(), env_var: "TWINMORPH_CCX".into(), default_program: "ccx".into(), configured }
    }

    #[test]
    fn precedence_configured_env_wrapper_path() {
        let d = tempfile::tempdir().unwrap();
        let bin = d.path().join("bin");
        exe(&bin.join("ccx"));
        exe(&bin.join("srun"));
        let roots = d.path().join("adapters");
        let mut env = LauncherEnv { env_value: None, wrapper_roots: vec![roots.clone()], path_var: Some(bin.clone().into_os_string()) };
        let l = resolve_launcher_in(&spec(None), &env).unwrap();
        assert_eq!((l.program, l.source), (bin.join("ccx"), LauncherSource::SearchPath));

        exe(&roots.join("calculix/run"));
        let l = resolve_launcher_in(&spec(None), &env).unwrap();
        assert_eq!(l.program, roots.join("calculix/run"));

        env.env_value = Some("srun -n 1 ccx".into());
        let l = resolve_launcher_in(&spec(None), &env).unwrap();
        assert_eq!(l.program, bin.join("srun"));
        assert_eq!(l.args, vec!["-n", "1", "ccx"]);
        assert_eq!(l.source, LauncherSource::EnvVar("TWINMORPH_CCX".into()));

        let l = resolve_launcher_in(&spec(Some(vec!["ccx".into(), "-x".into()])), &env).unwrap();
        assert_eq!((l.program, l.args, l.source), (bin.join("ccx"), vec!["-x".into()], LauncherSource::Configured));
    }

    #[test]
    fn relative_path_entries_are_never_searched() {
        let d = tempfile::tempdir().unwrap();
        exe(&d.path().join("bin/ccx"));
        // "bin" relative to a working directory that holds it: must not be found.
        assert_eq!(find_program("ccx", Some(std::ffi::OsStr::new("bin:.:"))), None);
        let abs = d.path().join("bin").into_os_string();
        assert_eq!(find_program("ccx", Some(&abs)), Some(d.path().join("bin/ccx")));
    }

    #[test]
    fn current_environment_never_names_the_working_directory() {
        let env = LauncherEnv::current(&spec(None));
        assert!(env.wrapper_roots.iter().all(|r| r.is_absolute()), "{:?}", env.wrapper_roots);
    }

    #[test]
    fn missing_program_is_not_found_and_names_the_variable() {
        let env = LauncherEnv { path_var: Some(OsString::from("/nonexistent")), ..Default::default() };
        match resolve_launcher_in(&spec(None), &env) {
            Err(SolveError::NotFound { what }) => assert!(what.contains("TWINMORPH_CCX"), "{what}"),
            other => panic!("unexpected {other:?}"),
        }
    }
}
