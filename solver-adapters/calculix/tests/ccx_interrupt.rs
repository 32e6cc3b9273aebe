//! SIGTERM to this process while a ccx job runs (what SLURM does before SIGKILL): the job's
//! whole process group goes, and the solve returns `Interrupted`. Its own test binary,
//! because the signal trips the process-wide cancellation token.

mod common;
use common::*;
use std::time::{Duration, Instant};
use twinmorph_solver_api::runner::{forward_termination_signals, group_alive};
use twinmorph_solver_api::{CancelToken, SolveError};

#[test]
fn sigterm_to_twinmorph_stops_the_job_group() {
    let Some(ccx) = ccx() else { return };
    let d = tempfile::tempdir().unwrap();
    // A site wrapper that leaves a helper running (like an MPI daemon), runs the real ccx and
    // then keeps going (like a long solve).
    let w = script(d.path(), "ccx-wrapper", &format!("echo $$ > pid\nsleep 60 &\n{} \"$@\"\nsleep 60", ccx.display()));
    let work = d.path().join("term");
    let p = patch(Shape::Bend, Kind::S4, true);
    let load = rigid_load(&p);
    let j = job("term", &p, &load);
    let solver = solver_in(&w, d.path(), &p.deck);
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let r = rt.block_on(async {
        forward_termination_signals().unwrap();
        let sender = tokio::spawn({
            let work = work.clone();
            async move {
                // Wait until ccx itself has run inside the wrapper, then signal ourselves.
                let t0 = Instant::now();
                while !work.join("term.sta").exists() && t0.elapsed() < Duration::from_secs(20) {
                    tokio::time::sleep(Duration::from_millis(20)).await;
                }
                let st = std::process::Command::new("kill").args(["-TERM", &std::process::id().to_string()]).status().unwrap();
                assert!(st.success());
            }
        });
        let t0 = Instant::now();
        let r = solver.run_job(&j).await;
        sender.await.unwrap();
        (r, t0.elapsed())
    });
    let (r, took) = r;
    assert!(matches!(r, Err(SolveError::Interrupted)), "{r:?}");
    assert!(took < Duration::from_secs(10), "{took:?}");
    assert!(CancelToken::global().is_cancelled());
    let pgid: u32 = std::fs::read_to_string(work.join("pid")).unwrap().trim().parse().unwrap();
    assert!(!group_alive(pgid), "processes of the interrupted job survived");
    eprintln!("interrupted after {took:?}; process group {pgid} empty");
}
