//! Signals to a whole process group, and whether the group still has members.
//! The only `unsafe` of the workspace lives here (see the crate's Cargo.toml for why).

/// Send `signal` to every process of group `pgid`. Returns `false` when the group is empty
/// (ESRCH) or the call is refused, `true` when at least one member received it.
#[allow(unsafe_code)]
fn kill_group(pgid: u32, signal: libc::c_int) -> bool {
    // A pgid of 0 or 1 would address our own group or every process: never allowed.
    let Ok(pid) = libc::pid_t::try_from(pgid) else { return false };
    if pid <= 1 {
        return false;
    }
    // SAFETY: kill(2) takes two integers and touches no memory of this process; the
    // negative pid addresses exactly the group created for the job (process_group(0)).
    unsafe { libc::kill(-pid, signal) == 0 }
}

/// SIGTERM to every process of group `pgid` (a child started in a group of its own).
pub fn terminate(pgid: u32) -> bool {
    kill_group(pgid, libc::SIGTERM)
}

pub(crate) fn kill(pgid: u32) -> bool {
    kill_group(pgid, libc::SIGKILL)
}

/// Does any live process still belong to group `pgid`? Zombies do not count: once killed,
/// orphans wait for init to reap them, which some inits do only every few seconds.
/// Uses /proc where available, else kill(-pgid, 0) (which counts zombies).
pub fn group_alive(pgid: u32) -> bool {
    if !kill_group(pgid, 0) {
        return false;
    }
    match live_members(pgid) {
        Some(m) => !m.is_empty(),
        None => true,
    }
}

/// Pids of non-zombie processes in group `pgid`, from /proc; `None` without /proc.
pub fn live_members(pgid: u32) -> Option<Vec<u32>> {
    let dir = std::fs::read_dir("/proc").ok()?;
    let mut out = Vec::new();
    for entry in dir.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(|s| s.parse::<u32>().ok()) else { continue };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else { continue };
        if let Some((state, group)) = parse_stat(&stat) {
            if group == pgid && state != 'Z' && state != 'X' {
                out.push(pid);
            }
        }
    }
    Some(out)
}

/// State and process group from `/proc/<pid>/stat`: `pid (comm) S ppid pgrp …`, where comm
/// may itself contain blanks and parentheses.
fn parse_stat(stat: &str) -> Option<(char, u32)> {
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut f = rest.split_whitespace();
    let state = f.next()?.chars().next()?;
    let _ppid = f.next()?;
    Some((state, f.next()?.parse().ok()?))
}

pub(crate) fn signal_name(sig: i32) -> String {
    match sig {
        libc::SIGHUP => "SIGHUP".into(),
        libc::SIGINT => "SIGINT".into(),
        libc::SIGABRT => "SIGABRT".into(),
        libc::SIGKILL => "SIGKILL".into(),
        libc::SIGSEGV => "SIGSEGV".into(),
        libc::SIGBUS => "SIGBUS".into(),
        libc::SIGFPE => "SIGFPE".into(),
        libc::SIGTERM => "SIGTERM".into(),
        libc::SIGPIPE => "SIGPIPE".into(),
        other => format!("signal {other}"),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn stat_with_awkward_comm() {
        let s = "4242 (my (odd) prog) S 1 4240 4240 0 -1 4194560 ...";
        assert_eq!(super::parse_stat(s), Some(('S', 4240)));
        assert_eq!(super::parse_stat("7 (x) Z 1 7 7"), Some(('Z', 7)));
    }
}
