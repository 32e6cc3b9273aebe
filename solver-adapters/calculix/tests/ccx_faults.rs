//! Real ccx on broken decks and misbehaving runs: every one must end in the right
//! `SolveError`, never in displacements. Skipped loudly without ccx unless CI=true.

mod common;
use common::*;
use std::time::{Duration, Instant};
use twinmorph_calculix::collect;
use twinmorph_solver_api::runner::group_alive;
use twinmorph_solver_api::{Displacements, Prescribed, SolveError};

fn run(deck: &str, dir: &std::path::Path) -> Result<Displacements, SolveError> {
    run_within(deck, dir, Duration::from_secs(60))
}

fn run_within(deck: &str, dir: &std::path::Path, timeout: Duration) -> Result<Displacements, SolveError> {
    let ccx = ccx().expect("checked by caller");
    let p = patch(Shape::Cylinder, Kind::S4R, true);
    let load = bump_load(&p, 1.0);
    let solver = solver_in(&ccx, dir, deck);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let mut j = job("fault", &p, &load);
    j.limits = limits(timeout);
    rt.block_on(solver.run_job(&j))
}

fn base() -> String {
    patch(Shape::Cylinder, Kind::S4R, true).deck
}

fn reported(r: Result<Displacements, SolveError>, needle: &str) -> String {
    match r {
        Err(e @ SolveError::Reported { .. }) => {
            let s = e.to_string();
            assert!(s.contains(needle), "expected {needle:?} in: {s}");
            s
        }
        other => panic!("expected a reported error containing {needle:?}, got {other:?}"),
    }
}

#[test]
fn misspelt_keyword_exits_zero_but_fails() {
    if ccx().is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // ccx matches keywords by prefix (`*NSETT` is read as `*NSET`); `*BOUNDRY` is not one.
    let deck = base() + "*BOUNDRY\n1001, 1, 3, 0.\n";
    let e = reported(run(&deck, d.path()), "deck not read as written");
    eprintln!("{e}");
    assert!(e.contains("BOUNDRY"), "{e}");
}

#[test]
fn missing_include_fails() {
    if ccx().is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let deck = base() + "*INCLUDE, INPUT=nosuch_part.inp\n";
    let e = reported(run(&deck, d.path()), "nosuch_part.inp");
    eprintln!("{e}");
}

#[test]
fn singular_system_fails() {
    if ccx().is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // A zero first (dependent) coefficient: SPOOLES meets a zero pivot (docs/SOLVERS.md §1.4).
    // Node 99990 carries no element: its only role is a dependent DOF with coefficient 0.
    let deck = base() + "*NODE\n99990, 0., 0., 0.\n*EQUATION\n2\n99990, 1, 0., 1013, 1, 1.\n";
    // ccx 2.20 exits 0 here and prints NaN displacements (observed); the research run of
    // docs/SOLVERS.md §1.4 saw exit 255.
    let e = run(&deck, d.path()).unwrap_err();
    eprintln!("{e}");
    assert!(matches!(e, SolveError::Reported { .. } | SolveError::ResultsInvalid { .. } | SolveError::PhysicsCheck(_)), "{e:?}");
}

#[test]
fn element_on_undefined_node_fails() {
    if ccx().is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // ccx 2.20 is not deterministic here (it reads an undefined node): measured a SIGSEGV,
    // "*ERROR in gen3dnor" (exit 201) in most runs, and once a run that never ended. Each must
    // end as an error; the hang ends by the time limit.
    let deck = base().replace("*MATERIAL", "*ELEMENT, TYPE=S4R, ELSET=EALL\n9999, 1001, 1002, 77777, 1012\n*MATERIAL");
    let e = run_within(&deck, d.path(), Duration::from_secs(15)).unwrap_err();
    eprintln!("{e}");
    let crashed = matches!(&e, SolveError::Killed { signal, .. } if signal == "SIGSEGV");
    assert!(crashed || matches!(e, SolveError::Reported { .. } | SolveError::TimedOut { .. }), "{e:?}");
}

#[test]
fn mechanism_is_refused_before_running() {
    if ccx().is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let p = patch(Shape::Flat, Kind::S4, false);
    // Normal BCs only on a flat plate: the three in-plane rigid modes are free.
    let load = twinmorph_solver_api::LoadCase {
        prescribed: (0..p.model.node_count() as u32)
            .map(|k| (k, Prescribed::Normal { normal: p.normals[k as usize], value: 0.1 }))
            .collect(),
    };
    let solver = solver_in(&ccx().unwrap(), d.path(), &p.deck);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let e = rt.block_on(solver.run_job(&job("mech", &p, &load))).unwrap_err();
    let s = e.to_string();
    assert!(matches!(e, SolveError::ModelRefused(_)) && s.contains("component 1 of 1") && s.contains("3 rigid-body"), "{s}");
    assert!(!d.path().join("mech/mech.inp").exists(), "ccx must not have been started");
}

#[test]
fn timeout_of_a_sleeping_wrapper_kills_its_group() {
    let d = tempfile::tempdir().unwrap();
    let w = script(d.path(), "slow-ccx", "echo $$ > pid\nsleep 30 &\nsleep 30\nwait");
    let p = patch(Shape::Flat, Kind::S4, true);
    let load = rigid_load(&p);
    let work = d.path().join("slow");
    let mut j = job("slow", &p, &load);
    j.limits = limits(Duration::from_millis(500));
    let solver = solver_in(&w, d.path(), &p.deck);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let t0 = Instant::now();
    let e = rt.block_on(solver.run_job(&j)).unwrap_err();
    assert!(matches!(e, SolveError::TimedOut { .. }), "{e:?}");
    assert!(t0.elapsed() < Duration::from_secs(4), "{:?}", t0.elapsed());
    let pgid: u32 = std::fs::read_to_string(work.join("pid")).unwrap().trim().parse().unwrap();
    assert!(!group_alive(pgid), "processes of the timed-out job survived");
}

#[test]
fn stale_results_are_never_read() {
    if ccx().is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // A good run leaves fault.dat/.sta/.stdout behind …
    run(&base(), d.path()).unwrap();
    assert!(d.path().join("fault/fault.dat").exists());
    // … the next run in the same directory fails before writing results: they must not be used.
    let r = run(&(base() + "*INCLUDE, INPUT=gone.inp\n"), d.path());
    assert!(matches!(r, Err(SolveError::Reported { .. })), "{r:?}");

    // A .dat older than the deck (left by someone else) is refused even if logs look fine.
    run(&base(), d.path()).unwrap();
    let p = patch(Shape::Cylinder, Kind::S4R, true);
    let load = bump_load(&p, 1.0);
    let j = job("fault", &p, &load);
    let dir = d.path().join("fault");
    let fin = twinmorph_solver_api::Finished {
        exit_code: Some(0),
        signal: None,
        wall: Duration::ZERO,
        stdout_tail: vec![],
        stderr_tail: vec![],
        timed_out: false,
    };
    collect(&j, &dir, &fin).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    std::fs::write(dir.join("fault.inp"), "newer deck").unwrap();
    let e = collect(&j, &dir, &fin).unwrap_err().to_string();
    assert!(e.contains("stale"), "{e}");
}
