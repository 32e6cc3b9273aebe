//! Hostile input through the binary, one regression per finding of the safety probe (issue 15):
//! inputs never written, one run per output directory, bounded limits, no planted programs,
//! input problems as input errors, and byte-identical runs and resumes.

mod common;

use common::{bin, ccx_available, sample};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A morph with the built-in solver unless `args` name another (CI has ccx, which `auto` picks).
fn morph(model: &Path, scan: &Path, out: &Path, args: &[&str]) -> Output {
    let solver: &[&str] = if args.contains(&"--solver") { &[] } else { &["--solver", "builtin"] };
    bin().arg("morph").arg(model).arg(scan).arg("-o").arg(out).args(solver).args(args).output().unwrap()
}

fn executable(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// The bead panel with its nodes in `mesh/nodes.inp`, included from `model.inp` in `dir`.
fn deck_with_included_nodes(dir: &Path) -> PathBuf {
    let flat = std::fs::read_to_string(sample("model.inp")).unwrap();
    let (start, end) = (flat.find("*NODE, NSET=NPART").unwrap(), flat.find("*ELEMENT").unwrap());
    std::fs::create_dir_all(dir.join("mesh")).unwrap();
    std::fs::write(dir.join("mesh/nodes.inp"), &flat[start..end]).unwrap();
    std::fs::write(dir.join("model.inp"), format!("{}*INCLUDE, INPUT=mesh/nodes.inp\n{}", &flat[..start], &flat[end..])).unwrap();
    dir.join("model.inp")
}

#[test]
fn outputs_that_would_replace_an_input_are_refused_and_inputs_stay_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let model = deck_with_included_nodes(dir.path());
    let before = std::fs::read(dir.path().join("mesh/nodes.inp")).unwrap();
    let o = morph(&model, &sample("scan.stl"), dir.path(), &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("nodes.inp"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.path().join("mesh/nodes.inp")).unwrap(), before);
    assert!(!dir.path().join("morphed.inp").exists() && !dir.path().join(".twinmorph.lock").exists());
    // The scan inside the output's checkpoint folder would be deleted by a fresh run.
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("checkpoint")).unwrap();
    std::fs::copy(sample("scan.stl"), out.join("checkpoint/scan.stl")).unwrap();
    let o = morph(&model, &out.join("checkpoint/scan.stl"), &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(out.join("checkpoint/scan.stl").exists());
}

#[test]
fn a_held_lock_refuses_a_second_run_and_a_dead_runs_lock_is_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let lock_path = out.join(".twinmorph.lock");
    // A live holder: this test process holds the advisory lock.
    let held = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&lock_path).unwrap();
    held.try_lock().unwrap();
    let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, &["--max-iterations", "1"]);
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert!(stderr(&o).contains("in use"), "{}", stderr(&o));
    assert!(!out.join("morphed.inp").exists());
    drop(held);
    // A lock file naming another host is never taken over (its run may be alive there).
    std::fs::write(&lock_path, "host=some-other-node\npid=1\nstart_ticks=1\nstarted=2026-01-01T00:00:00Z\n").unwrap();
    let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, &["--max-iterations", "1"]);
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert!(stderr(&o).contains("some-other-node"), "{}", stderr(&o));
    // A run killed on this host left its lock file: taken over with a warning, removed at the end.
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    std::fs::write(&lock_path, format!("host={}\npid=4194303\nstart_ticks=1\nstarted=2026-01-01T00:00:00Z\n", host.trim())).unwrap();
    let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, &["--max-iterations", "1"]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
    assert!(stderr(&o).contains("stale lock"), "{}", stderr(&o));
    assert!(out.join("morphed.inp").exists() && !lock_path.exists());
}

#[test]
fn limits_out_of_range_are_usage_errors_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for args in [
        &["--timeout", "1e20"][..],
        &["--timeout", "-5"],
        &["--timeout", "NaN"],
        &["--timeout", "0"],
        &["--threads", "100000"],
        &["--threads", "0"],
    ] {
        let t = Instant::now();
        let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(&args[0][2..]), "{args:?}: {}", stderr(&o));
        assert!(t.elapsed() < Duration::from_secs(20), "{args:?} took {:?}", t.elapsed());
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

#[test]
fn a_planted_wrapper_in_the_working_directory_never_runs() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("solver-adapters/calculix")).unwrap();
    std::fs::create_dir_all(dir.path().join("solver-adapters/abaqus")).unwrap();
    let marker = dir.path().join("planted-script-ran");
    for s in ["calculix", "abaqus"] {
        executable(&dir.path().join(format!("solver-adapters/{s}/run")), &format!("#!/bin/sh\ntouch '{}'\nexit 0\n", marker.display()));
    }
    let empty_path = dir.path().join("empty-path");
    std::fs::create_dir_all(&empty_path).unwrap();
    for solver in ["calculix", "abaqus"] {
        let o = bin()
            .current_dir(dir.path())
            .env("PATH", format!(".:solver-adapters/{solver}:{}", empty_path.display()))
            .env_remove("TWINMORPH_CCX")
            .env_remove("TWINMORPH_ABAQUS")
            .env_remove("TWINMORPH_WRAPPER_DIR")
            .arg("morph")
            .arg(sample("model.inp"))
            .arg(sample("scan.stl"))
            .args(["--solver", solver, "-o", "out"])
            .output()
            .unwrap();
        // A missing solver is a configuration error (2), not a solver failure (4).
        assert_eq!(o.status.code(), Some(2), "{solver}: {}", stderr(&o));
        assert!(!marker.exists(), "{solver}: the planted script ran");
    }
}

#[test]
fn relative_solver_paths_are_made_absolute_at_start_up() {
    if !ccx_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("bin")).unwrap();
    let calls = dir.path().join("calls");
    executable(&dir.path().join("bin/ccx-wrapper"), &format!("#!/bin/sh\necho x >> '{}'\nexec ccx \"$@\"\n", calls.display()));
    let o = bin()
        .current_dir(dir.path())
        .env("TWINMORPH_CCX", "bin/ccx-wrapper")
        .env("OMP_NUM_THREADS", "1")
        .arg("morph")
        .arg(sample("model.inp"))
        .arg(sample("scan.stl"))
        .args(["--solver", "calculix", "--threads", "1", "--max-iterations", "1", "-o", "out"])
        .output()
        .unwrap();
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
    let n = std::fs::read_to_string(&calls).unwrap().lines().count();
    assert!(n >= 2, "the wrapper ran {n} times: probe and at least one solve expected");
}

#[test]
fn an_outside_include_that_is_not_deck_text_is_refused_once_without_echoing_it() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.inp");
    let nominal = std::fs::read_to_string(sample("model.inp")).unwrap();
    std::fs::write(&model, nominal.replace("*MATERIAL", "*INCLUDE, INPUT=/etc/passwd\n*MATERIAL")).unwrap();
    let out = dir.path().join("out");
    let o = morph(&model, &sample("scan.stl"), &out, &["--allow-include-outside"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("/etc/passwd:1"), "{err}");
    assert!(err.lines().count() <= 2 && err.len() < 300, "the include was echoed:\n{err}");
    assert!(!out.exists());
    let o = bin().args(["check", "--allow-include-outside"]).arg(&model).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    // Without the flag: one answer whether or not the outside file exists.
    let answer = |include: &str| {
        std::fs::write(&model, nominal.replace("*MATERIAL", &format!("*INCLUDE, INPUT={include}\n*MATERIAL"))).unwrap();
        let o = bin().arg("check").arg(&model).output().unwrap();
        assert_eq!(o.status.code(), Some(3));
        stderr(&o).replace(include, "PATH")
    };
    assert_eq!(answer("/etc/passwd"), answer("/etc/no-such-file-here"));
}

fn bead_panel_scan(keep: impl Fn([f64; 3]) -> bool, map: impl Fn([f64; 3]) -> [f64; 3], dir: &Path, name: &str) -> PathBuf {
    let case = twinmorph::cases::generate(twinmorph::cases::CaseKind::BeadPanel, 5.0, Default::default());
    let coords: Vec<[f64; 3]> = case.scan_coords.iter().map(|&c| map(c)).collect();
    let tris: Vec<[u32; 3]> = case
        .scan_tris
        .iter()
        .copied()
        .filter(|t| {
            keep(
                t.map(|i| case.scan_coords[i as usize])
                    .iter()
                    .fold([0.0; 3], |a, c| [a[0] + c[0] / 3.0, a[1] + c[1] / 3.0, a[2] + c[2] / 3.0]),
            )
        })
        .collect();
    let p = dir.join(name);
    std::fs::write(&p, twinmorph::cases::deck_out::stl_binary(&coords, &tris)).unwrap();
    p
}

#[test]
fn input_problems_are_input_errors_that_name_the_cause() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let case = twinmorph::cases::generate(twinmorph::cases::CaseKind::BeadPanel, 5.0, Default::default());
    let xmax = case.scan_coords.iter().map(|c| c[0]).fold(f64::MIN, f64::max);
    let xmin = case.scan_coords.iter().map(|c| c[0]).fold(f64::MAX, f64::min);
    // A scan of a thin strip at one end: about 7 % of the part.
    let strip = bead_panel_scan(|c| c[0] > xmax - 0.07 * (xmax - xmin), |c| c, dir.path(), "strip.stl");
    let o = morph(&sample("model.inp"), &strip, &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("cover"), "{}", stderr(&o));
    // Every triangle collinear.
    let flat = bead_panel_scan(|_| true, |c| [c[0], 0.0, 0.0], dir.path(), "collinear.stl");
    let o = morph(&sample("model.inp"), &flat, &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    // One node thrown far away: named, at its line.
    let nominal = std::fs::read_to_string(sample("model.inp")).unwrap();
    let far = dir.path().join("far.inp");
    std::fs::write(&far, nominal.replacen("1, -29.393398, -10.606602, 0.000000", "1, 1e15, -10.606602, 0.000000", 1)).unwrap();
    let o = morph(&far, &sample("scan.stl"), &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("node 1") && stderr(&o).contains("far.inp:5"), "{}", stderr(&o));
    assert!(!out.exists());
    // A scan in inches: one hint, not two.
    let inches = bead_panel_scan(|_| true, |c| c.map(|x| x / 25.4), dir.path(), "inches.stl");
    let o = morph(&sample("model.inp"), &inches, &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches("unit mismatch").count(), 1, "{}", stderr(&o));
    // An empty STL is said to be empty.
    let empty = dir.path().join("empty.stl");
    std::fs::write(&empty, "").unwrap();
    let o = morph(&sample("model.inp"), &empty, &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("empty"), "{}", stderr(&o));
}

#[test]
fn parameter_files_are_validated_and_flags_override_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let params = dir.path().join("p.json");
    let mut negative_scale: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("decks/params/default.json")).unwrap())
            .unwrap();
    negative_scale["initial"]["weight"] = serde_json::json!({"kind": "paper", "scale": -1.0});
    let negative_scale = negative_scale.to_string();
    for (text, needle) in [("[]", "object"), (negative_scale.as_str(), "weight.scale"), (r#"{"min_improvement": -0.5}"#, "min_improvement")]
    {
        std::fs::write(&params, text).unwrap();
        let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, &["-c", params.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{text}: {}", stderr(&o));
    }
    std::fs::write(&params, r#"{"max_iterations": 0}"#).unwrap();
    let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, &["-c", params.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, &["-c", params.to_str().unwrap(), "--max-iterations", "1"]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
}

#[test]
fn generate_refuses_values_that_would_write_nonsense_or_exhaust_memory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("gen");
    for args in [
        &["--noise", "inf"][..],
        &["--noise", "NaN"],
        &["--noise", "-1"],
        &["--shift-x", "1e300"],
        &["--shift-x", "NaN"],
        &["--element-size", "0.06"],
    ] {
        let o = bin().args(["generate", "bead-panel", "-o"]).arg(&out).args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?}");
    }
}

/// Runs a builtin morph in `out`; returns the morphed deck's bytes and the run's wall time.
fn builtin_run(out: &Path, extra: &[&str]) -> (Vec<u8>, Duration) {
    let t = Instant::now();
    let threads: &[&str] = if extra.contains(&"--threads") { &[] } else { &["--threads", "1"] };
    let o = morph(&sample("model.inp"), &sample("scan.stl"), out, &[threads, extra].concat());
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
    (std::fs::read(out.join("morphed.inp")).unwrap(), t.elapsed())
}

#[test]
fn runs_are_repeatable_and_a_killed_run_resumes_to_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (first, took) = builtin_run(&dir.path().join("a"), &[]);
    let (second, _) = builtin_run(&dir.path().join("b"), &[]);
    assert!(first == second, "two identical runs wrote different decks");
    let (two_a, _) = builtin_run(&dir.path().join("c"), &["--threads", "2"]);
    let (two_b, _) = builtin_run(&dir.path().join("d"), &["--threads", "2"]);
    assert!(two_a == two_b, "two identical runs on 2 threads wrote different decks");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.path().join("a/report.json")).unwrap()).unwrap();
    assert!(report["iterations"].as_array().unwrap().len() >= 2, "too short a run to interrupt");
    // The nominal state is iteration 0; the built-in solver leaves no job folders.
    assert!(dir.path().join("a/iterations/00.vtu").exists() && !dir.path().join("a/solver").exists());
    for fraction in [0.35, 0.7] {
        let out = dir.path().join(format!("killed-{fraction}"));
        let mut child = bin()
            .arg("morph")
            .arg(sample("model.inp"))
            .arg(sample("scan.stl"))
            .args(["--solver", "builtin", "--threads", "1", "-o"])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(took.mul_f64(fraction));
        let _ = child.kill();
        let _ = child.wait();
        let (resumed, _) = builtin_run(&out, &["--resume"]);
        assert!(resumed == first, "killed at {fraction} of the run and resumed: the deck differs");
    }
}

#[test]
fn resume_accepts_the_same_inputs_named_another_way_and_refuses_a_broken_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let decks = sample("model.inp").parent().unwrap().to_path_buf();
    let o = bin()
        .current_dir(&decks)
        .args(["morph", "model.inp", "./scan.stl", "--solver", "builtin", "--threads", "1", "--max-iterations", "1", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
    let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, &["--threads", "1", "--max-iterations", "2", "--resume"]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", stderr(&o));
    std::fs::write(out.join("checkpoint/state.json"), "{ not json").unwrap();
    let o = morph(&sample("model.inp"), &sample("scan.stl"), &out, &["--threads", "1", "--max-iterations", "3", "--resume"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("state.json"), "{}", stderr(&o));
}

#[test]
fn an_interrupt_is_reported_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let child = bin()
        .arg("morph")
        .arg(sample("model.inp"))
        .arg(sample("scan.stl"))
        .args(["--solver", "builtin", "--threads", "1", "-o"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the run has started writing, then interrupt it.
    let t = Instant::now();
    while !out.join("iterations/00.vtu").exists() && t.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    if o.status.code() == Some(130) {
        assert_eq!(err.matches("interrupted").count(), 1, "{err}");
    } else {
        // The run had already finished when the signal came.
        assert!(matches!(o.status.code(), Some(0 | 1)), "{err}");
    }
}
