//! The output directory of a run: refused when an output would replace an input, and locked
//! for the run so that two runs never share it (also across hosts on a shared file system).

use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// Why an output directory cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    #[error("refusing to write {output}: it is the input {input} (choose another -o; inputs are never written to)")]
    ReplacesInput { output: PathBuf, input: PathBuf },
    #[error("{dir} is in use by another twinmorph run ({holder}); wait for it, or use another -o")]
    Busy { dir: PathBuf, holder: String },
    #[error("{dir} is locked by a run on host {host} (pid {pid}, started {started}), which cannot be checked from here; if that run is gone, delete {lock}")]
    OtherHost { dir: PathBuf, host: String, pid: u32, started: String, lock: PathBuf },
    #[error("cannot use output directory {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Refuses outputs that are (or, through links, resolve to) one of the inputs. Inputs that do
/// not exist cannot be replaced; outputs that do not exist yet are compared by their parent.
pub fn refuse_replacing_inputs(outputs: &[PathBuf], inputs: &[PathBuf]) -> Result<(), OutDirError> {
    let inputs: Vec<(PathBuf, PathBuf)> = inputs.iter().filter_map(|p| std::fs::canonicalize(p).ok().map(|c| (p.clone(), c))).collect();
    for out in outputs {
        let Some(resolved) = resolve_output(out) else { continue };
        if let Some((input, _)) = inputs.iter().find(|(_, c)| *c == resolved) {
            return Err(OutDirError::ReplacesInput { output: out.clone(), input: input.clone() });
        }
    }
    Ok(())
}

/// The canonical path an output would be written to (its parent canonicalised when it does
/// not exist yet), `None` when not even an ancestor exists.
fn resolve_output(out: &Path) -> Option<PathBuf> {
    if let Ok(c) = std::fs::canonicalize(out) {
        return Some(c);
    }
    let name = out.file_name()?;
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    resolve_output(parent).map(|p| p.join(name))
}

/// Name of the lock file inside a locked output directory.
pub const LOCK_FILE: &str = ".twinmorph.lock";

/// An output directory held for one run: an advisory `flock` on `DIR/.twinmorph.lock`, and the
/// file's content naming host, pid and start, so that runs on other hosts (where the lock may
/// not be shared) and stale locks of killed runs are recognised. Released on drop.
#[derive(Debug)]
pub struct OutputLock {
    file: std::fs::File,
    path: PathBuf,
    /// Directories this lock created, deepest first: removed on drop if the run left them empty.
    created: Vec<PathBuf>,
}

/// Who holds a lock, as written into the lock file.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Holder {
    host: String,
    pid: u32,
    /// The process's start time in clock ticks since boot (`/proc/PID/stat` field 22): a pid
    /// reused by another process has another start.
    start_ticks: u64,
    started: String,
}

impl Holder {
    fn this_process() -> Holder {
        let pid = std::process::id();
        Holder { host: host_name(), pid, start_ticks: start_ticks(pid).unwrap_or(0), started: now_utc() }
    }

    fn to_text(&self) -> String {
        format!("host={}\npid={}\nstart_ticks={}\nstarted={}\n", self.host, self.pid, self.start_ticks, self.started)
    }

    fn parse(text: &str) -> Option<Holder> {
        let field = |k: &str| text.lines().find_map(|l| l.strip_prefix(k)?.strip_prefix('=')).map(str::to_string);
        Some(Holder {
            host: field("host")?,
            pid: field("pid")?.parse().ok()?,
            start_ticks: field("start_ticks")?.parse().ok()?,
            started: field("started").unwrap_or_default(),
        })
    }

    /// Is the process still running (only answerable on this host)?
    fn alive_here(&self) -> bool {
        start_ticks(self.pid).is_some_and(|t| self.start_ticks == 0 || t == self.start_ticks)
    }
}

impl OutputLock {
    /// Creates `dir` if needed and takes its lock, or says who holds it.
    pub fn acquire(dir: &Path) -> Result<OutputLock, OutDirError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutDirError::Io { path, source }
        };
        let created: Vec<PathBuf> =
            dir.ancestors().take_while(|d| !d.as_os_str().is_empty() && !d.exists()).map(Path::to_path_buf).collect();
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let path = dir.join(LOCK_FILE);
        loop {
            let mut file =
                std::fs::OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&path).map_err(io(&path))?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let holder = read_holder(&mut file).map(|h| format!("host {}, pid {}, started {}", h.host, h.pid, h.started));
                    return Err(OutDirError::Busy { dir: dir.into(), holder: holder.unwrap_or_else(|| "lock held".into()) });
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(OutDirError::Io { path, source: e }),
            }
            // A run that finished removed the file after we opened it: lock the new one.
            if !same_file(&file, &path) {
                continue;
            }
            if let Some(h) = read_holder(&mut file) {
                let me = Holder::this_process();
                if h.host != me.host {
                    return Err(OutDirError::OtherHost { dir: dir.into(), host: h.host, pid: h.pid, started: h.started, lock: path });
                }
                if h.pid != me.pid && h.alive_here() {
                    return Err(OutDirError::Busy {
                        dir: dir.into(),
                        holder: format!("host {}, pid {}, started {}", h.host, h.pid, h.started),
                    });
                }
                eprintln!(
                    "warning: {}: taking over a stale lock of pid {} (started {}), which is no longer running",
                    path.display(),
                    h.pid,
                    h.started
                );
            }
            write_holder(&mut file, &Holder::this_process()).map_err(io(&path))?;
            return Ok(OutputLock { file, path, created });
        }
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Remove while still holding the lock; a waiting opener sees the inode change and retries.
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
        // A run that failed before writing anything leaves no directory behind.
        for d in &self.created {
            if std::fs::remove_dir(d).is_err() {
                break;
            }
        }
    }
}

fn read_holder(file: &mut std::fs::File) -> Option<Holder> {
    let mut text = String::new();
    file.rewind().ok()?;
    file.read_to_string(&mut text).ok()?;
    Holder::parse(&text)
}

fn write_holder(file: &mut std::fs::File, h: &Holder) -> std::io::Result<()> {
    file.set_len(0)?;
    file.rewind()?;
    file.write_all(h.to_text().as_bytes())?;
    file.sync_all()
}

#[cfg(unix)]
fn same_file(file: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::File, path: &Path) -> bool {
    path.exists()
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown-host".into())
}

/// Field 22 of `/proc/PID/stat` (after the parenthesised command name, which may hold blanks).
fn start_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let after = &stat[stat.rfind(')')? + 1..];
    after.split_whitespace().nth(19)?.parse().ok()
}

fn now_utc() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rem) = (secs / 86400, secs % 86400);
    let (y, m, d) = civil_from_days(days as i64);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// Days since 1970-01-01 → (year, month, day), proleptic Gregorian (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_lock_is_refused_and_released_on_drop() {
        let d = tempfile::tempdir().unwrap();
        let first = OutputLock::acquire(d.path()).unwrap();
        let text = std::fs::read_to_string(d.path().join(LOCK_FILE)).unwrap();
        assert!(text.contains(&format!("pid={}", std::process::id())), "{text}");
        assert!(matches!(OutputLock::acquire(d.path()), Err(OutDirError::Busy { .. })));
        drop(first);
        assert!(!d.path().join(LOCK_FILE).exists());
        let _again = OutputLock::acquire(d.path()).unwrap();
    }

    #[test]
    fn stale_and_foreign_locks_are_told_apart() {
        let d = tempfile::tempdir().unwrap();
        let lock = d.path().join(LOCK_FILE);
        let dead = Holder { host: host_name(), pid: u32::MAX - 1, start_ticks: 1, started: "then".into() };
        std::fs::write(&lock, dead.to_text()).unwrap();
        drop(OutputLock::acquire(d.path()).unwrap());
        let foreign = Holder { host: "node-17.cluster".into(), pid: 4242, start_ticks: 9, started: "then".into() };
        std::fs::write(&lock, foreign.to_text()).unwrap();
        match OutputLock::acquire(d.path()) {
            Err(e @ OutDirError::OtherHost { .. }) => assert!(e.to_string().contains("node-17.cluster"), "{e}"),
            other => panic!("{other:?}"),
        }
        assert!(lock.exists(), "a foreign lock is never removed");
    }

    #[test]
    fn outputs_that_are_inputs_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let nodes = d.path().join("nodes.inp");
        std::fs::write(&nodes, "1, 0, 0, 0\n").unwrap();
        let via_dot = d.path().join(".").join("nodes.inp");
        let err = refuse_replacing_inputs(&[d.path().join("morphed.inp"), via_dot], std::slice::from_ref(&nodes)).unwrap_err();
        assert!(matches!(err, OutDirError::ReplacesInput { .. }), "{err}");
        refuse_replacing_inputs(&[d.path().join("sub/new.inp")], &[nodes]).unwrap();
    }

    #[test]
    fn dates_are_civil() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_804), (2026, 12, 17));
    }
}
