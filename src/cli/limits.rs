//! Resource options shared by the commands that solve: `--threads` and `--timeout`, checked
//! against what this process may use (a container's or a SLURM task's CPU quota counts).

use super::CliError;
use anyhow::anyhow;
use std::time::Duration;

/// Cores this process may run on: `available_parallelism` honours the affinity mask and the
/// cgroup CPU quota (containers, SLURM tasks), not only the host's core count.
pub fn available_cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// The thread count for `--threads`: default all available cores, more than 4× them refused
/// (exit 2), more than them run with a warning. Also sizes the global rayon pool, so the
/// count holds for closest points and registration too (and makes runs repeatable per count).
pub fn thread_count(requested: Option<usize>) -> Result<usize, CliError> {
    let cores = available_cores();
    let threads = match requested {
        None => cores,
        Some(0) => return Err(CliError::Usage(anyhow!("--threads must be at least 1"))),
        Some(t) if t > 4 * cores => {
            return Err(CliError::Usage(anyhow!(
                "--threads {t} is more than 4× the {cores} cores this process may use; give at most {}",
                4 * cores
            )))
        }
        Some(t) => {
            if t > cores {
                eprintln!("warning: --threads {t} is more than the {cores} cores this process may use; it will run slower, not faster");
            }
            t
        }
    };
    // Fails only if the pool was built already (tests calling `run` twice): it keeps its size.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(threads).build_global();
    Ok(threads)
}

/// Longest accepted `--timeout`: one week.
const MAX_TIMEOUT_S: f64 = 7.0 * 24.0 * 3600.0;

/// The wall-clock limit of one solve. Default: ten times a CalculiX estimate for the model
/// size, at least 5 minutes and at most 6 hours (see README "Timeouts").
pub fn solve_timeout(requested: Option<f64>, nodes: usize) -> Result<Duration, CliError> {
    let Some(s) = requested else {
        return Ok(default_timeout(nodes));
    };
    if !(s > 0.0 && s <= MAX_TIMEOUT_S) {
        return Err(CliError::Usage(anyhow!("--timeout must be > 0 and at most {MAX_TIMEOUT_S} s (one week), got {s}")));
    }
    Duration::try_from_secs_f64(s).map_err(|e| CliError::Usage(anyhow!("--timeout {s}: {e}")))
}

/// ccx 2.20 (SPOOLES, 2 cores) took 4 s at 10k shell nodes, 44 s at 50k and 187 s at 150k:
/// about 4 s · (n / 10k)^1.4. Ten times that covers slower machines and S4 expansion.
pub fn default_timeout(nodes: usize) -> Duration {
    let estimate = 4.0 * (nodes as f64 / 1e4).powf(1.4);
    Duration::from_secs_f64((10.0 * estimate).clamp(300.0, 6.0 * 3600.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timeout_is_bounded_and_never_panics() {
        for bad in [1e20, -5.0, 0.0, f64::NAN, f64::INFINITY, 1e300] {
            assert!(matches!(solve_timeout(Some(bad), 10), Err(CliError::Usage(_))), "{bad}");
        }
        assert_eq!(solve_timeout(Some(2.5), 10).unwrap(), Duration::from_millis(2500));
        assert_eq!(default_timeout(100), Duration::from_secs(300));
        let big = default_timeout(150_000).as_secs_f64();
        assert!((1500.0..2000.0).contains(&big), "{big}");
        assert_eq!(default_timeout(usize::MAX), Duration::from_secs(6 * 3600));
    }

    #[test]
    fn threads_above_four_times_the_cores_are_refused() {
        let cores = available_cores();
        assert!(matches!(thread_count(Some(4 * cores + 1)), Err(CliError::Usage(_))));
        assert!(matches!(thread_count(Some(100_000)), Err(CliError::Usage(_))));
        assert!(matches!(thread_count(Some(0)), Err(CliError::Usage(_))));
        assert_eq!(thread_count(Some(1)).unwrap(), 1);
    }
}
