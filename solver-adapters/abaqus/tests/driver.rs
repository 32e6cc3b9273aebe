//! The Abaqus adapter end to end with stand-in `abaqus` scripts (no licence here): the
//! invocation by snapshot, `.dat` fallback with omitted zero rows, licence retry, timeout
//! with `abaqus job=J terminate` and no surviving processes.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use twinmorph_abaqus::{invocation, invocation_with, terminate_invocation, AbaqusOptions, AbaqusSolver, LicencePolicy};
use twinmorph_solver_api::runner::group_alive;
use twinmorph_solver_api::{
    CancelToken, Element, ElementFamily, ExternalJobs, FeModel, Launcher, LauncherSource, Limits, LoadCase, Prescribed, SolveError,
    SolveJob,
};

/// 2 × 2 S4R plate, node ids 1..9; perimeter fixed, centre node pushed by `d` along z.
fn plate(d: f64) -> (FeModel, LoadCase, String) {
    let mut m = FeModel::default();
    for j in 0..3 {
        for i in 0..3 {
            m.node_ids.push((j * 3 + i + 1) as i64);
            m.coords.push([i as f64 * 5.0, j as f64 * 5.0, 0.0]);
        }
    }
    for (k, a) in [0u32, 1, 3, 4].into_iter().enumerate() {
        m.elements.push(Element {
            id: k as i64 + 1,
            type_name: "S4R".into(),
            family: ElementFamily::Shell4,
            nodes: vec![a, a + 1, a + 4, a + 3],
            property: None,
        });
    }
    let mut prescribed: Vec<(u32, Prescribed)> = [0u32, 1, 2, 3, 5, 6, 7, 8].iter().map(|&k| (k, Prescribed::Vector([0.0; 3]))).collect();
    prescribed.push((4, Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: d }));
    let deck = "*NODE, NSET=NALL\n1, 0., 0., 0.\n**(…)\n".to_string();
    (m, LoadCase { prescribed }, deck)
}

fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

/// Shell snippet: J = value of the job= argument; T = 1 when `terminate` was given.
const ARGS: &str = "J=; T=0\nfor a in \"$@\"; do case \"$a\" in job=*) J=${a#job=};; terminate) T=1;; esac; done";

fn success_body() -> String {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/rivetopt");
    format!(
        "{ARGS}\ncp {data}/Job-1.sta \"$J.sta\"\ncp {data}/Job-1.msg \"$J.msg\"\n\
         printf 'Abaqus JOB %s\\nBegin Abaqus/Standard Analysis\\nAbaqus JOB %s COMPLETED\\n' \"$J\" \"$J\" > \"$J.log\"\n\
         printf '\\n  N O D E   O U T P U T\\n\\n       NODE FOOT-  U1             U2             U3\\n            NOTE\\n\\n MAXIMUM  0. 0. 0.\\n\\n THE ANALYSIS HAS BEEN COMPLETED\\n' > \"$J.dat\""
    )
}

fn job<'a>(m: &'a FeModel, load: &'a LoadCase, timeout_ms: u64) -> SolveJob<'a> {
    SolveJob {
        name: "iter_003",
        model: m,
        coords: &m.coords,
        load,
        normals: None,
        limits: Limits { timeout: Duration::from_millis(timeout_ms), grace: Duration::from_secs(2), threads: 4 },
    }
}

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap()
}

#[test]
fn invocation_snapshot() {
    let (m, load, deck) = plate(0.5);
    let j = job(&m, &load, 1000);
    let l = Launcher { program: "/opt/abaqus/Commands/abq2023".into(), args: vec![], source: LauncherSource::Configured };
    let dir = Path::new("/scratch/run/iter_003");
    let inv = invocation(&l, &j, dir, &deck).unwrap();
    assert_eq!(inv.program, Path::new("/opt/abaqus/Commands/abq2023"));
    assert_eq!(
        inv.args,
        vec!["job=iter_003", "input=iter_003.inp", "cpus=4", "scratch=/scratch/run/iter_003", "ask_delete=OFF", "interactive"]
    );
    assert_eq!(inv.cwd, Path::new("/scratch/run/iter_003"));
    let text = &inv.files[0].1;
    let step = &text[text.find("*STEP").unwrap()..];
    assert_eq!(
        step,
        "*STEP\n*STATIC\n*BOUNDARY\n1, 1, 1, 0.\n1, 2, 2, 0.\n1, 3, 3, 0.\n2, 1, 1, 0.\n2, 2, 2, 0.\n2, 3, 3, 0.\n\
         3, 1, 1, 0.\n3, 2, 2, 0.\n3, 3, 3, 0.\n4, 1, 1, 0.\n4, 2, 2, 0.\n4, 3, 3, 0.\n6, 1, 1, 0.\n6, 2, 2, 0.\n6, 3, 3, 0.\n\
         7, 1, 1, 0.\n7, 2, 2, 0.\n7, 3, 3, 0.\n8, 1, 1, 0.\n8, 2, 2, 0.\n8, 3, 3, 0.\n9, 1, 1, 0.\n9, 2, 2, 0.\n9, 3, 3, 0.\n\
         10, 1, 1, 1.\n*NODE PRINT, NSET=TWINMORPH_NODES, GLOBAL=YES\nU\n*FILE FORMAT, ASCII\n\
         *NODE FILE, NSET=TWINMORPH_NODES, GLOBAL=YES\nU\n*END STEP\n"
    );
    assert!(text.contains("*EQUATION\n2\n5, 3, 1.000000000000e0, 10, 1, -5.000000000000e-1\n"), "{text}");
    let t = terminate_invocation(&l, &j, dir);
    assert_eq!(t.args, vec!["job=iter_003", "terminate"]);
    // A site's MPI set-up and memory go before `interactive`.
    let o = AbaqusOptions { mp_mode: Some("mpi".into()), memory: Some("16 gb".into()) };
    assert_eq!(o.check(), Ok(()));
    let inv = invocation_with(&l, &j, dir, &deck, &o).unwrap();
    assert_eq!(inv.args[5..], ["mp_mode=mpi", "memory=16 gb", "interactive"]);
    assert!(AbaqusOptions { mp_mode: Some("openmp".into()), memory: None }.check().unwrap_err().contains("threads or mpi"));
    assert!(AbaqusOptions { mp_mode: None, memory: Some("lots".into()) }.check().unwrap_err().contains("like 90%"));
    assert_eq!(AbaqusOptions { mp_mode: None, memory: Some("90%".into()) }.check(), Ok(()));
}

#[test]
fn stand_in_success_reads_the_dat_with_omitted_zero_rows() {
    let d = tempfile::tempdir().unwrap();
    let fake = script(d.path(), "abaqus", &success_body());
    let work = d.path().join("w");
    std::fs::create_dir(&work).unwrap();
    let (m, load, deck) = plate(0.0);
    let solver = AbaqusSolver::with_command(vec![fake.display().to_string()]).with_jobs(ExternalJobs::fixed(&work, deck));
    let u = rt().block_on(solver.run_job(&job(&m, &load, 10_000))).unwrap();
    assert_eq!(u.u, vec![[0.0; 3]; 9]);
    // The stand-in saw the flat deck with the morph step, in the job's own directory.
    let work = work.join("iter_003");
    let inp = std::fs::read_to_string(work.join("iter_003.inp")).unwrap();
    assert!(inp.starts_with("*NODE, NSET=NALL") && inp.contains("*FILE FORMAT, ASCII"));

    // Results older than the deck (a run that left them behind) are refused by collect.
    let j = job(&m, &load, 10_000);
    let fin = twinmorph_solver_api::Finished {
        exit_code: Some(0),
        signal: None,
        wall: Duration::ZERO,
        stdout_tail: vec![],
        stderr_tail: vec![],
        timed_out: false,
    };
    twinmorph_abaqus::collect(&j, &work, &fin).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    std::fs::write(work.join("iter_003.inp"), "a newer deck").unwrap();
    assert!(twinmorph_abaqus::collect(&j, &work, &fin).unwrap_err().to_string().contains("stale"));

    // Same stand-in, but the load asks for 0.5 mm: the all-zero table fails the physics check.
    let (m, load, deck) = plate(0.5);
    let solver = solver.with_jobs(ExternalJobs::fixed(d.path(), deck));
    let e = rt().block_on(solver.run_job(&job(&m, &load, 10_000))).unwrap_err();
    assert!(matches!(e, SolveError::PhysicsCheck(_)), "{e:?}");
}

#[test]
fn licence_failure_is_retried_by_policy() {
    let d = tempfile::tempdir().unwrap();
    let body = format!(
        "if [ ! -f first-attempt ]; then touch first-attempt; echo 'Licensed number of users already reached.'; \
         echo 'FlexNet Licensing error:-4,132'; echo 'Abaqus Error: Abaqus/Standard Analysis exited with an error'; exit 1; fi\n{}",
        success_body()
    );
    let fake = script(d.path(), "abaqus", &body);
    let (m, load, deck) = plate(0.0);
    let mut solver = AbaqusSolver::with_command(vec![fake.display().to_string()]);
    solver.cancel = Some(CancelToken::new());

    let w1 = d.path().join("no-retry");
    solver.jobs = Some(ExternalJobs::fixed(&w1, deck.clone()));
    let e = rt().block_on(solver.run_job(&job(&m, &load, 10_000))).unwrap_err();
    assert!(matches!(e, SolveError::Licence { .. }), "{e:?}");

    let w2 = d.path().join("retry");
    solver.jobs = Some(ExternalJobs::fixed(&w2, deck));
    solver.licence = LicencePolicy { retries: 2, wait: Duration::from_millis(10) };
    rt().block_on(solver.run_job(&job(&m, &load, 10_000))).unwrap();
    assert!(w2.join("iter_003/first-attempt").exists());
}

#[test]
fn timeout_runs_terminate_then_kills_the_group() {
    let d = tempfile::tempdir().unwrap();
    let body = format!("{ARGS}\nif [ $T = 1 ]; then echo \"$J\" > terminate-called; exit 0; fi\necho $$ > pid\nsleep 30 &\nsleep 30\nwait");
    let fake = script(d.path(), "abaqus", &body);
    let (m, load, deck) = plate(0.0);
    let mut solver = AbaqusSolver::with_command(vec![fake.display().to_string()]).with_jobs(ExternalJobs::fixed(d.path(), deck));
    solver.cancel = Some(CancelToken::new());
    let t0 = Instant::now();
    let e = rt().block_on(solver.run_job(&job(&m, &load, 400))).unwrap_err();
    assert!(matches!(e, SolveError::TimedOut { .. }), "{e:?}");
    assert!(t0.elapsed() < Duration::from_secs(5));
    let dir = d.path().join("iter_003");
    assert_eq!(std::fs::read_to_string(dir.join("terminate-called")).unwrap().trim(), "iter_003");
    let pgid: u32 = std::fs::read_to_string(dir.join("pid")).unwrap().trim().parse().unwrap();
    assert!(!group_alive(pgid));
}
