//! `--solver auto` and `twinmorph solvers` with stand-in launchers that answer the way the
//! documented Abaqus and FlexNet commands and the recorded `ccx -v` do: licensed, all tokens
//! in use, queued (no answer), server down, missing, broken; then real ccx where installed.

use crate::common::{bin, ccx_available, sample};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const RELEASE: &str = "Abaqus 2023\nBuild ID: 2022_09_28-13.11.55 183150\n";

fn lmstat(in_use: u32) -> String {
    format!(
        "lmstat - Copyright (c) 1989-2019 Flexera. All Rights Reserved.\nFlexible License Manager status on Mon 12/21/2026 15:30\n\n\
         Feature usage info:\n\nUsers of abaqus:  (Total of 50 licenses issued;  Total of {in_use} licenses in use)\n\n  \"abaqus\" v62023, vendor: ABAQUSLM\n  floating license\n\n"
    )
}

const SERVER_DOWN: &str = "lmstat - Copyright (c) 1989-2019 Flexera. All Rights Reserved.\n\
    Error getting status: Cannot connect to license server system. (-15,570:115 \"Operation now in progress\")\n";

/// How a stand-in `abaqus` answers `licensing lmstat`.
enum Licensing<'a> {
    Prints(&'a str),
    Hangs,
}

fn executable(path: &Path, text: &str) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

fn abaqus(bin_dir: &Path, release: &str, licensing: Licensing<'_>) {
    let lic = match licensing {
        Licensing::Prints(text) => format!("cat <<'EOT'\n{text}EOT"),
        Licensing::Hangs => "echo 'Checking out a licence (queued)'; sleep 60".into(),
    };
    let script = format!(
        "#!/bin/sh\ncase \"$1\" in\n  information=release) cat <<'EOT'\n{release}EOT\n  ;;\n  licensing) {lic}\n  ;;\n  *) echo 'stand-in: no analyses' >&2; exit 1 ;;\nesac\n"
    );
    executable(&bin_dir.join("abaqus"), &script);
}

fn broken_abaqus(bin_dir: &Path) {
    executable(&bin_dir.join("abaqus"), "#!/bin/sh\necho '/opt/abaqus/bin/python: not found' >&2\nexit 127\n");
}

/// A stand-in ccx that prints what ccx 2.20 prints for `-v`, with another version.
fn ccx(dir: &Path, version: Option<&str>) -> PathBuf {
    let path = dir.join("ccx-standin");
    let text = match version {
        Some(v) => format!("#!/bin/sh\nprintf '\\n This is Version {v}\\n\\n'\n"),
        None => "#!/bin/sh\necho 'error while loading shared libraries: libspooles.so.2.2' >&2\nexit 127\n".into(),
    };
    executable(&path, &text);
    path
}

/// `twinmorph` with only the stand-ins' directory before the system's, and none of the
/// solver settings of the calling environment.
fn twinmorph(bin_dir: &Path, ccx: &Path) -> Command {
    let mut c = bin();
    c.env("PATH", format!("{}:/usr/bin:/bin", bin_dir.display())).env("TWINMORPH_CCX", ccx);
    for v in
        ["TWINMORPH_ABAQUS", "TWINMORPH_WRAPPER_DIR", "TWINMORPH_SOLVER_ORDER", "TWINMORPH_LICENCE_WAIT", "TWINMORPH_ABAQUS_LICENCE_QUERY"]
    {
        c.env_remove(v);
    }
    c
}

fn solvers(c: &mut Command) -> (serde_json::Value, String) {
    solvers_with(c, &[])
}

fn solvers_with(c: &mut Command, extra: &[&str]) -> (serde_json::Value, String) {
    let text = c.args(["solvers", "--threads", "2", "--licence-wait", "2"]).args(extra).output().unwrap();
    assert_eq!(text.status.code(), Some(0), "{}", String::from_utf8_lossy(&text.stderr));
    let listing = String::from_utf8_lossy(&text.stdout).into_owned();
    let mut again = Command::new(c.get_program());
    again.args(c.get_args()).arg("--json");
    for (k, v) in c.get_envs() {
        match v {
            Some(v) => again.env(k, v),
            None => again.env_remove(k),
        };
    }
    let json = again.output().unwrap();
    (serde_json::from_slice(&json.stdout).unwrap(), listing)
}

fn entry<'a>(v: &'a serde_json::Value, solver: &str) -> &'a serde_json::Value {
    v["solvers"].as_array().unwrap().iter().find(|s| s["solver"] == solver).unwrap()
}

fn reason(v: &serde_json::Value, solver: &str) -> String {
    entry(v, solver)["reason"].as_str().unwrap_or_default().to_string()
}

#[test]
fn a_licensed_abaqus_comes_first_and_says_its_tokens() {
    let d = tempfile::tempdir().unwrap();
    abaqus(&d.path().join("bin"), RELEASE, Licensing::Prints(&lmstat(10)));
    let (v, listing) = solvers(&mut twinmorph(&d.path().join("bin"), &ccx(d.path(), Some("2.20"))));
    assert_eq!(v["auto"], "abaqus", "{listing}");
    let a = entry(&v, "abaqus");
    assert_eq!((a["usable"].as_bool(), a["version"].as_str()), (Some(true), Some("Abaqus 2023")), "{a}");
    assert!(a["detail"].as_str().unwrap().contains("40 of 50 tokens free, 6 needed for 2 cpu(s)"), "{a}");
    assert!(listing.contains("40 of 50 tokens free") && listing.contains("auto picks abaqus"), "{listing}");
    assert_eq!(entry(&v, "calculix")["version"], "CalculiX 2.20");
}

#[test]
fn an_abaqus_without_a_free_licence_is_passed_over_with_the_reason() {
    let d = tempfile::tempdir().unwrap();
    let bin_dir = d.path().join("bin");
    let standin_ccx = ccx(d.path(), Some("2.20"));
    for (lmstat_text, expected) in [
        (lmstat(50), "0 of 50 tokens free, 6 needed"),
        (lmstat(46), "4 of 50 tokens free"),
        (SERVER_DOWN.to_string(), "Cannot connect to license server"),
    ] {
        abaqus(&bin_dir, RELEASE, Licensing::Prints(&lmstat_text));
        let (v, listing) = solvers(&mut twinmorph(&bin_dir, &standin_ccx));
        assert_eq!(v["auto"], "calculix", "{listing}");
        assert!(reason(&v, "abaqus").contains(expected), "{expected}: {}", reason(&v, "abaqus"));
        assert!(listing.contains(expected), "{listing}");
    }
}

#[test]
fn a_queued_licence_counts_as_none_after_the_wait() {
    let d = tempfile::tempdir().unwrap();
    abaqus(&d.path().join("bin"), RELEASE, Licensing::Hangs);
    let t0 = Instant::now();
    let (v, listing) = solvers(&mut twinmorph(&d.path().join("bin"), &ccx(d.path(), Some("2.20"))));
    assert!(t0.elapsed() < Duration::from_secs(20), "two listings took {:?}", t0.elapsed());
    assert_eq!(v["auto"], "calculix", "{listing}");
    assert!(reason(&v, "abaqus").contains("no answer within 2 s"), "{}", reason(&v, "abaqus"));
}

#[test]
fn missing_and_broken_launchers_are_named() {
    let d = tempfile::tempdir().unwrap();
    let bin_dir = d.path().join("bin");
    std::fs::create_dir_all(&bin_dir).unwrap();
    let (v, listing) = solvers(&mut twinmorph(&bin_dir, &ccx(d.path(), None)));
    assert_eq!(v["auto"], "builtin", "{listing}");
    assert!(reason(&v, "abaqus").contains("not found: abaqus"), "{}", reason(&v, "abaqus"));
    assert!(reason(&v, "calculix").contains("does not answer its version probe"), "{}", reason(&v, "calculix"));
    assert!(reason(&v, "calculix").contains("libspooles"), "the launcher's own words: {}", reason(&v, "calculix"));

    broken_abaqus(&bin_dir);
    let (v, listing) = solvers(&mut twinmorph(&bin_dir, &ccx(d.path(), Some("2.9"))));
    assert_eq!(v["auto"], "builtin", "{listing}");
    assert!(
        reason(&v, "abaqus").contains("does not answer its release query") && reason(&v, "abaqus").contains("python: not found"),
        "{}",
        reason(&v, "abaqus")
    );
    assert!(reason(&v, "calculix").contains("version 2.9 is older than 2.11"), "{}", reason(&v, "calculix"));
    let (v, _) = solvers(&mut twinmorph(&bin_dir, Path::new("/nonexistent/ccx")));
    assert!(reason(&v, "calculix").contains("TWINMORPH_CCX"), "{}", reason(&v, "calculix"));
}

#[test]
fn the_preference_order_is_the_sites() {
    let d = tempfile::tempdir().unwrap();
    abaqus(&d.path().join("bin"), RELEASE, Licensing::Prints(&lmstat(0)));
    let standin = ccx(d.path(), Some("2.20"));
    let (v, _) = solvers(twinmorph(&d.path().join("bin"), &standin).env("TWINMORPH_SOLVER_ORDER", "calculix,abaqus,builtin"));
    assert_eq!((v["auto"].as_str(), v["order_from"].as_str()), (Some("calculix"), Some("$TWINMORPH_SOLVER_ORDER")));
    let (v, _) =
        solvers_with(twinmorph(&d.path().join("bin"), &standin).env("TWINMORPH_SOLVER_ORDER", "calculix"), &["--solver-order", "builtin"]);
    assert_eq!(v["auto"], "builtin", "the flag wins over the environment");
    let o = twinmorph(&d.path().join("bin"), &standin).args(["solvers", "--solver-order", "abaqus,ansys"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown solver \"ansys\""));
}

/// A one-iteration morph of the bundled panel into `out` with the command's solver setting.
fn one_iteration(c: &mut Command, out: &Path) -> Output {
    let o = c
        .arg("morph")
        .arg(sample("model.inp"))
        .arg(sample("scan.stl"))
        .args(["--threads", "1", "--max-iterations", "1", "-o"])
        .arg(out)
        .output()
        .unwrap();
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn first_line(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).lines().next().unwrap_or_default().to_string()
}

#[test]
fn a_morph_names_its_solver_first_and_skips_one_that_cannot_model_the_deck() {
    let d = tempfile::tempdir().unwrap();
    // A licensed Student Edition takes 1000 nodes; the bundled panel has 1360.
    abaqus(&d.path().join("bin"), "Abaqus Student Edition 2023\n", Licensing::Prints(&lmstat(0)));
    let out = d.path().join("out");
    let o = one_iteration(&mut twinmorph(&d.path().join("bin"), &ccx(d.path(), None)), &out);
    let line = first_line(&o);
    assert!(
        line.starts_with("solver: builtin (auto; abaqus skipped: the Abaqus Student Edition takes at most 1000 nodes, the model has 1360"),
        "{line}"
    );
    assert!(line.contains("calculix not usable: does not answer its version probe"), "{line}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let choice = &report["solver_choice"];
    assert_eq!(
        (choice["asked"].as_str(), choice["chosen"].as_str(), report["solver"].as_str()),
        (Some("auto"), Some("builtin"), Some("builtin"))
    );
    assert_eq!(choice["candidates"].as_array().unwrap().len(), 3);
}

#[test]
fn a_named_solver_never_falls_back() {
    let d = tempfile::tempdir().unwrap();
    let bin_dir = d.path().join("bin");
    abaqus(&bin_dir, RELEASE, Licensing::Prints(&lmstat(50)));
    // Named Abaqus without a free licence: it is run (and this stand-in fails), not replaced.
    let o = twinmorph(&bin_dir, &ccx(d.path(), Some("2.20")))
        .arg("morph")
        .arg(sample("model.inp"))
        .arg(sample("scan.stl"))
        .args(["--solver", "abaqus", "--threads", "1", "--max-iterations", "1", "-o"])
        .arg(d.path().join("a"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(4), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(first_line(&o).starts_with("solver: abaqus (--solver abaqus; Abaqus 2023"), "{}", first_line(&o));
    // A deck the built-in solver refuses is refused under --solver builtin, not sent to ccx.
    let deck = d.path().join("dload.inp");
    std::fs::write(&deck, dload_deck()).unwrap();
    let o = twinmorph(&bin_dir, &ccx(d.path(), Some("2.20"))).arg("solve").arg(&deck).args(["--solver", "builtin"]).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("DLOAD"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!d.path().join("dload.dat").exists());
}

/// A one-element S4 plate under pressure (`*DLOAD`, which the built-in solver does not take).
fn dload_deck() -> &'static str {
    "*NODE\n1, 0, 0, 0\n2, 10, 0, 0\n3, 10, 10, 0\n4, 0, 10, 0\n*ELEMENT, TYPE=S4, ELSET=PLATE\n1, 1, 2, 3, 4\n\
     *MATERIAL, NAME=STEEL\n*ELASTIC\n210000, 0.3\n*SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL\n1.0\n\
     *NSET, NSET=FIXED\n1, 2\n*NSET, NSET=ALL\n1, 2, 3, 4\n*STEP\n*STATIC\n*BOUNDARY\nFIXED, 1, 6, 0\n*DLOAD\nPLATE, P, 0.01\n\
     *NODE PRINT, NSET=ALL\nU\n*END STEP\n"
}

#[test]
fn with_real_ccx_and_no_abaqus_auto_picks_ccx_for_morph_and_solve() {
    if !ccx_available() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let bin_dir = d.path().join("bin");
    std::fs::create_dir_all(&bin_dir).unwrap();
    let real = |c: &mut Command| {
        c.env_remove("TWINMORPH_CCX").env("OMP_NUM_THREADS", "1");
    };
    let out = d.path().join("out");
    let mut c = twinmorph(&bin_dir, Path::new("unused"));
    real(&mut c);
    let o = one_iteration(&mut c, &out);
    let line = first_line(&o);
    assert!(line.starts_with("solver: calculix (auto; abaqus not usable: solver executable not found: abaqus"), "{line}");
    assert!(out.join("solver/iter_001/iter_001.inp").exists(), "ccx ran no job");
    // The resume fingerprint holds the solver chosen: another choice is another run.
    let mut c = twinmorph(&bin_dir, Path::new("unused"));
    real(&mut c);
    let o = c
        .arg("morph")
        .arg(sample("model.inp"))
        .arg(sample("scan.stl"))
        .args(["--threads", "1", "--max-iterations", "2", "--resume", "--solver-order", "builtin", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));

    // solve: ccx takes the deck the built-in solver refuses.
    let deck = d.path().join("dload.inp");
    std::fs::write(&deck, dload_deck()).unwrap();
    let mut c = twinmorph(&bin_dir, Path::new("unused"));
    real(&mut c);
    let o = c.arg("solve").arg(&deck).args(["--solver-order", "builtin,calculix"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(first_line(&o).starts_with("solver: calculix (auto; builtin skipped: "), "{}", first_line(&o));
    let dat = std::fs::read_to_string(d.path().join("dload.dat")).unwrap();
    assert!(dat.contains("displacements (vx,vy,vz) for set ALL"), "{dat}");

    // solve: what ccx does not read in an Abaqus deck is given to it so that it does (it had
    // stopped the run as a deck not read as written): print control is left out, and a BC type
    // name is written as its DOF range. The results are the same.
    let cases = [
        (
            "preprint",
            format!("*PREPRINT, ECHO=NO, MODEL=NO, HISTORY=NO, CONTACT=NO\n{}", dload_deck()),
            "preprint.inp:1: *PREPRINT (x1) left out of the deck ccx gets",
        ),
        ("encastre", dload_deck().replace("FIXED, 1, 6, 0", "FIXED, ENCASTRE"), "1 *BOUNDARY line(s) with a type name"),
    ];
    for (name, text, said) in cases {
        let deck = d.path().join(format!("{name}.inp"));
        std::fs::write(&deck, text).unwrap();
        let mut c = twinmorph(&bin_dir, Path::new("unused"));
        real(&mut c);
        let o = c.arg("solve").arg(&deck).args(["--solver", "calculix"]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{err}");
        assert!(err.contains(said), "{err}");
        assert_eq!(std::fs::read_to_string(d.path().join(format!("{name}.dat"))).unwrap(), dat, "{name}");
    }

    // solve: the built-in solver takes the deck ccx refuses, read in its own dialect.
    let deck = d.path().join("coupled.inp");
    std::fs::write(&deck, coupled_deck()).unwrap();
    let mut c = twinmorph(&bin_dir, Path::new("unused"));
    real(&mut c);
    let o = c.arg("solve").arg(&deck).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(first_line(&o).starts_with("solver: builtin (auto; calculix skipped: "), "{err}");
    assert!(err.contains("dialect: calculix (no Abaqus-only syntax") && !err.contains("the solver is ccx"), "{err}");
}

/// The plate of [`dload_deck`] pulled through a distributing coupling on a node surface,
/// which ccx 2.20 does not model.
fn coupled_deck() -> &'static str {
    "*NODE\n1, 0, 0, 0\n2, 10, 0, 0\n3, 10, 10, 0\n4, 0, 10, 0\n5, 5, 10, 0\n*ELEMENT, TYPE=S4, ELSET=PLATE\n1, 1, 2, 3, 4\n\
     *MATERIAL, NAME=STEEL\n*ELASTIC\n210000, 0.3\n*SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL\n1.0\n\
     *NSET, NSET=FIXED\n1, 2\n*NSET, NSET=EDGE\n3, 4\n*NSET, NSET=ALL\n1, 2, 3, 4\n*SURFACE, NAME=S_EDGE, TYPE=NODE\nEDGE\n\
     *COUPLING, CONSTRAINT NAME=PULL, REF NODE=5, SURFACE=S_EDGE\n*DISTRIBUTING\n1, 3\n\
     *STEP\n*STATIC\n*BOUNDARY\nFIXED, 1, 6, 0\n*CLOAD\n5, 3, 10.\n*NODE PRINT, NSET=ALL\nU\n*END STEP\n"
}
