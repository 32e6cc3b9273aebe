//! The `.fil` reader and the success/failure rules on real Abaqus files (see
//! tests/data/PROVENANCE.md) and on edited copies of them that must fail.

use std::collections::BTreeMap;
use std::time::Duration;
use twinmorph_abaqus::status::{check_abaqus, error_message_count, AbaqusLogs};
use twinmorph_abaqus::{displacements_from_dat, displacements_from_fil, fil};
use twinmorph_solver_api::{Finished, SolveError};

const HEX: &str = include_str!("data/pybaqus/hex_C3D8.fil");
const QUAD: &str = include_str!("data/pybaqus/quad_CPS4.fil");

fn key_counts(r: &[fil::FilRecord]) -> BTreeMap<i64, usize> {
    let mut m = BTreeMap::new();
    for x in r {
        *m.entry(x.key).or_default() += 1;
    }
    m
}

#[test]
fn hex_fil_all_records_and_coordinates_match_the_deck() {
    let r = fil::parse_fil(HEX).unwrap();
    assert_eq!(r.len(), 80);
    let c = key_counts(&r);
    assert_eq!((c[&1921], c[&1900], c[&1901], c[&2000], c[&101], c[&107], c[&2001]), (1, 1, 8, 1, 8, 8, 2));
    // Record 107 (COORD) against the *Node block of hex_C3D8.inp.
    let coords = fil::nodal_by_increment(&r, 107).unwrap();
    let deck: [(i64, [f64; 3]); 8] = [
        (1, [0.0, 0.0, 0.0]),
        (2, [10.0, 0.0, 0.0]),
        (3, [0.0, 20.0, 0.0]),
        (4, [10.0, 20.0, 0.0]),
        (5, [0.0, 0.0, 30.0]),
        (6, [10.0, 0.0, 30.0]),
        (7, [0.0, 20.0, 30.0]),
        (8, [10.0, 20.0, 30.0]),
    ];
    for (n, x) in deck {
        assert_eq!(coords[0].values[&n], x.to_vec(), "node {n}");
    }
}

#[test]
fn hex_fil_displacements_honour_the_deck_bcs_and_load() {
    let u = displacements_from_fil(&[1, 2, 3, 4, 5, 6, 7, 8], HEX).unwrap().u;
    // *Boundary: set_bc_1 (node 1) 1-3; set_bc_2 (node 4) 1 and 3; set_bc_3 (nodes 2, 3) 3.
    // Abaqus writes prescribed zeros as ±1e-33.
    let zero = |v: f64| v.abs() < 1e-30;
    assert!(u[0].iter().all(|&v| zero(v)));
    assert!(zero(u[3][0]) && zero(u[3][2]));
    assert!(zero(u[1][2]) && zero(u[2][2]));
    // *Cload: +1000 in y on the top nodes 5-8, so they move in +y, more than the bottom ones.
    assert!((4..8).all(|k| u[k][1] > 0.05));
    assert!((0..4).all(|k| u[k][1] < 0.02));
    // Full precision (16 digits) survives.
    assert_eq!(u[4], [5.051174020143923e-03, 5.991461924418786e-02, 2.050606210644612e-02]);
}

#[test]
fn quad_fil_is_the_exact_uniform_tension_solution() {
    // CPS4 12.8 × 10.3, t = 0.1, E = 1e5, ν = 0.25; 2 × 1000 in y on the top edge; node 1
    // fixed, node 2 fixed in y. One bilinear element represents the uniform field exactly.
    let r = fil::parse_fil(QUAD).unwrap();
    let inc = fil::nodal_by_increment(&r, 101).unwrap();
    assert_eq!(inc.len(), 1);
    assert_eq!((inc[0].step, inc[0].increment, inc[0].total_time), (1, 1, 1.0));
    let eyy = 2000.0 / (12.8 * 0.1) / 1e5;
    let (uy, ux) = (eyy * 10.3, -0.25 * eyy * 12.8);
    let expect = [(1, [0.0, 0.0]), (2, [ux, 0.0]), (3, [0.0, uy]), (4, [ux, uy])];
    for (n, e) in expect {
        let v = &inc[0].values[&n];
        assert_eq!(v.len(), 2);
        assert!((v[0] - e[0]).abs() < 1e-14 && (v[1] - e[1]).abs() < 1e-14, "node {n}: {v:?} vs {e:?}");
    }
    // A 2-D result cannot be taken for shell displacements.
    assert!(displacements_from_fil(&[1, 2, 3, 4], QUAD).is_err());
}

#[test]
fn damaged_fil_files_are_refused() {
    let cut = &HEX[..HEX.len() / 2 + 37];
    assert!(displacements_from_fil(&[1, 2, 3, 4, 5, 6, 7, 8], cut).is_err());
    // A node the model has but the file lacks.
    let e = displacements_from_fil(&[1, 2, 3, 4, 5, 6, 7, 8, 9], HEX).unwrap_err();
    assert!(e.1.contains("node 9"), "{e:?}");
}

#[test]
fn dat_table_omitted_rows_are_zero_for_known_nodes() {
    // Layout of docs/SOLVERS.md §2.3 (Abaqus 2021 excerpt); node 5 is fixed and has no row.
    let text = "\n                                       N O D E   O U T P U T\n\n\
                \x20  THE FOLLOWING TABLE IS PRINTED FOR NODES BELONGING TO NODE SET TWINMORPH_NODES\n\n\
                \x20      NODE FOOT-  U1             U2             U3\n            NOTE\n\n\
                \x20        30      1.0058989E+00 -3.3117281E-01  2.2326237E-02\n\n\
                \x20MAXIMUM          1.006     -0.3312      0.2233E-01\n AT NODE                30          30          30\n";
    let u = displacements_from_dat(&[5, 30], text).unwrap().u;
    assert_eq!(u[0], [0.0; 3]);
    assert_eq!(u[1], [1.0058989, -0.33117281, 0.022326237]);
    assert!(displacements_from_dat(&[5], "no table here").is_err());
}

const STA: &str = include_str!("data/rivetopt/Job-1.sta");
const MSG: &str = include_str!("data/rivetopt/Job-1.msg");
const LOG: &str = include_str!("data/rivetopt/Job-1.log");
const DAT: &str = include_str!("data/rivetopt/Job-1.dat");

fn logs() -> AbaqusLogs {
    AbaqusLogs {
        dir: "job".into(),
        job: "Job-1".into(),
        stdout: String::new(),
        stderr: String::new(),
        log: Some(LOG.into()),
        sta: Some(STA.into()),
        msg: Some(MSG.into()),
        dat: Some(DAT.into()),
    }
}

fn fin() -> Finished {
    Finished { exit_code: Some(0), signal: None, wall: Duration::ZERO, stdout_tail: vec![], stderr_tail: vec![], timed_out: false }
}

fn check(l: &AbaqusLogs, f: &Finished) -> Result<(), SolveError> {
    check_abaqus(f, l, Duration::from_secs(60))
}

#[test]
fn real_successful_run_is_a_success() {
    check(&logs(), &fin()).unwrap();
    assert_eq!(error_message_count(MSG), Some(0));
}

#[test]
fn edited_copies_fail_for_the_right_reason() {
    let mut l = logs();
    l.sta = Some(STA.replace("THE ANALYSIS HAS COMPLETED SUCCESSFULLY", "THE ANALYSIS HAS NOT BEEN COMPLETED"));
    assert!(check(&l, &fin()).unwrap_err().to_string().contains(".sta"));

    let mut l = logs();
    l.msg = Some(MSG.replace("                       0  ERROR MESSAGES", "                       2  ERROR MESSAGES"));
    assert!(check(&l, &fin()).unwrap_err().to_string().contains("2 error messages"));

    let mut l = logs();
    l.msg = Some(MSG.replace("          THE ANALYSIS HAS BEEN COMPLETED", " ***ERROR: TOO MANY ATTEMPTS MADE FOR THIS INCREMENT"));
    let e = check(&l, &fin()).unwrap_err();
    assert!(matches!(&e, SolveError::Reported { message, .. } if message.contains("TOO MANY ATTEMPTS")), "{e}");

    let mut l = logs();
    l.dat = Some(DAT.replacen("\n", "\n ***ERROR: NODE SET TWINMORPH_NODES HAS NOT BEEN DEFINED\n", 3));
    assert!(check(&l, &fin()).unwrap_err().to_string().contains("HAS NOT BEEN DEFINED"));

    let mut l = logs();
    l.log = Some(LOG.replace(
        "Abaqus JOB Job-1 COMPLETED",
        "Abaqus Error: Abaqus/Standard Analysis exited with an error - Please see the  message file for possible error messages if the file exists.\nAbaqus/Analysis exited with errors",
    ));
    assert!(check(&l, &fin()).unwrap_err().to_string().contains("exited with an error"));

    // Log cut short (driver killed): no completion line.
    let mut l = logs();
    l.log = Some(LOG.replace("Abaqus JOB Job-1 COMPLETED", ""));
    assert!(check(&l, &fin()).unwrap_err().to_string().contains(".log"));

    // Another job's log in the directory does not count.
    let mut l = logs();
    l.job = "iter_002".into();
    assert!(check(&l, &fin()).is_err());

    // Killed by a signal although old files look fine.
    let mut f = fin();
    (f.exit_code, f.signal) = (None, Some(9));
    assert!(matches!(check(&logs(), &f), Err(SolveError::Killed { .. })));
}

#[test]
fn licence_failures_and_queues_are_classified() {
    let flex = "Abaqus License Manager checked out the following license(s):\n\
                Licensed number of users already reached.\nFlexNet Licensing error:-4,132\n\
                Number of available licenses: 0\nAbaqus Error: Abaqus/Standard Analysis exited with an error";
    let mut l = logs();
    l.sta = None;
    l.msg = None;
    l.log = Some(format!("Abaqus JOB Job-1\n{flex}\n"));
    let e = check(&l, &fin()).unwrap_err();
    assert!(matches!(&e, SolveError::Licence { message, .. } if message.contains("Licensed number of users")), "{e}");

    let mut l = logs();
    l.stdout = "Queued for license tokens: job Job-1 is waiting for 5 tokens".into();
    let mut f = fin();
    f.timed_out = true;
    assert!(matches!(check(&l, &f), Err(SolveError::Licence { message, .. }) if message.contains("queued")));

    // A plain timeout without licence text stays a timeout.
    assert!(matches!(check(&logs(), &f), Err(SolveError::TimedOut { .. })));
}
