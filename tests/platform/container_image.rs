//! The CalculiX container image, built and run for real with podman: `docker/Dockerfile.runtime`
//! from a locally made Debian base (`scripts/container-base`) around the binary this test
//! run built. Runs unless podman is missing (under `CI=true` a missing podman fails).

use crate::common::sample;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const BASE: &str = "localhost/twinmorph/debian-ccx:bookworm";
const IMAGE: &str = "localhost/twinmorph/runtime:test";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// podman with a configuration that works on every host seen so far: runc (crun refuses
/// hosts with hybrid cgroups) and open-file and process limits below any hard limit
/// (podman's defaults exceed a sandbox's, and raising them needs CAP_SYS_RESOURCE).
fn podman(conf: &Path) -> Command {
    let mut c = Command::new("podman");
    c.env("CONTAINERS_CONF", conf);
    c
}

fn ok(o: &Output, what: &str) -> String {
    assert!(o.status.success(), "{what}: {}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn containers_conf(dir: &Path) -> PathBuf {
    let runtime = if Path::new("/usr/sbin/runc").exists() || Path::new("/usr/bin/runc").exists() { "runc" } else { "crun" };
    let conf = dir.join("containers.conf");
    let text = format!("[containers]\ndefault_ulimits = [\"nofile=4096:4096\", \"nproc=4096:4096\"]\n[engine]\nruntime = \"{runtime}\"\n");
    std::fs::write(&conf, text).unwrap();
    conf
}

/// `podman run` of the image with `data` as /data, as its non-root user.
fn run_in(conf: &Path, data: &Path, extra: &[&str], cmd: &[&str]) -> Command {
    let mut c = podman(conf);
    c.args(["run", "--rm", "-v"]).arg(format!("{}:/data", data.display())).args(extra).arg(IMAGE).args(cmd);
    c
}

fn world_writable(dir: &Path) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o777)).unwrap();
}

fn ccx_processes_in(dir_name: &str) -> Vec<String> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let comm = std::fs::read_to_string(entry.path().join("comm")).unwrap_or_default();
        let cwd = std::fs::read_link(entry.path().join("cwd")).unwrap_or_default();
        if comm.trim() == "ccx" && cwd.to_string_lossy().contains(dir_name) {
            found.push(format!("{} in {}", entry.file_name().to_string_lossy(), cwd.display()));
        }
    }
    found
}

#[test]
fn the_image_builds_runs_ccx_like_the_host_and_stops_cleanly() {
    let _heavy = crate::heavy();
    if Command::new("podman").arg("--version").output().is_err() {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "podman is missing (scripts/setup-test-deps installs it)");
        eprintln!("SKIPPED: podman is not installed");
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let conf = containers_conf(d.path());
    let t0 = Instant::now();
    let o = Command::new(root().join("scripts/container-base")).arg(BASE).env("CONTAINERS_CONF", &conf).output().unwrap();
    ok(&o, "scripts/container-base");
    let based = t0.elapsed();

    // The build context: only the binary of this test run.
    let ctx = d.path().join("ctx");
    std::fs::create_dir_all(&ctx).unwrap();
    std::fs::copy(env!("CARGO_BIN_EXE_twinmorph"), ctx.join("twinmorph")).unwrap();
    let o = podman(&conf)
        .args(["build", "--quiet", "-f"])
        .arg(root().join("docker/Dockerfile.runtime"))
        .args(["--build-arg", &format!("BASE={BASE}"), "-t", IMAGE])
        .arg(&ctx)
        .output()
        .unwrap();
    ok(&o, "podman build");
    let _ = podman(&conf).args(["image", "prune", "-f"]).output();
    let built = t0.elapsed();

    let data = d.path().join("data");
    std::fs::create_dir_all(&data).unwrap();
    world_writable(&data);
    for f in ["model.inp", "scan.stl"] {
        std::fs::copy(sample(f), data.join(f)).unwrap();
    }
    let whoami = ok(&run_in(&conf, &data, &[], &["id", "-u"]).output().unwrap(), "id");
    assert_ne!(whoami.trim(), "0", "the image runs as root");
    let listing = ok(&run_in(&conf, &data, &["--cpus", "1"], &["twinmorph", "solvers", "--json"]).output().unwrap(), "solvers");
    let v: serde_json::Value = serde_json::from_str(&listing).unwrap();
    assert_eq!(v["auto"], "calculix", "{listing}");
    assert_eq!(v["threads"], 1, "the thread count follows the container's CPU quota: {listing}");

    // A ccx morph inside, and the same on the host at the same thread count.
    let morph = ["twinmorph", "morph", "model.inp", "scan.stl", "--solver", "calculix", "--threads", "1", "-o", "inside"];
    ok(&run_in(&conf, &data, &[], &morph).output().unwrap(), "morph in the container");
    let o = Command::new(env!("CARGO_BIN_EXE_twinmorph"))
        .args(["morph", "model.inp", "scan.stl", "--solver", "calculix", "--threads", "1", "-o", "host"])
        .current_dir(&data)
        .output()
        .unwrap();
    ok(&o, "morph on the host");
    let (inside, host) = (std::fs::read(data.join("inside/morphed.inp")).unwrap(), std::fs::read(data.join("host/morphed.inp")).unwrap());
    assert!(inside == host, "morphed.inp differs between the container and the host");
    let morphed = t0.elapsed();

    // SIGTERM to the container mid-solve: no ccx is left, and the checkpoint resumes.
    let big = data.join("big");
    let o = Command::new(env!("CARGO_BIN_EXE_twinmorph"))
        .args(["generate", "bead-panel", "--element-size", "1.5", "-o"])
        .arg(&big)
        .output()
        .unwrap();
    ok(&o, "generate");
    world_writable(&big);
    let name = format!("twinmorph-term-{}", std::process::id());
    let term = [
        "twinmorph",
        "morph",
        "big/model.inp",
        "big/scan.stl",
        "--solver",
        "calculix",
        "--threads",
        "1",
        "--max-iterations",
        "3",
        "-o",
        "term",
    ];
    let mut c = podman(&conf);
    c.args(["run", "-d", "--name", &name, "-v"]).arg(format!("{}:/data", data.display())).arg(IMAGE).args(term);
    ok(&c.output().unwrap(), "podman run -d");
    let waited = Instant::now();
    while !data.join("term/solver/iter_002").exists() && waited.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(800));
    assert!(!ccx_processes_in("iter_002").is_empty(), "ccx was not running iteration 2 when the signal was sent");
    let stopping = Instant::now();
    ok(&podman(&conf).args(["stop", "-t", "60", &name]).output().unwrap(), "podman stop");
    let stop_took = stopping.elapsed();
    let code = ok(&podman(&conf).args(["inspect", &name, "--format", "{{.State.ExitCode}}"]).output().unwrap(), "inspect");
    let logs = podman(&conf).args(["logs", &name]).output().unwrap();
    let _ = podman(&conf).args(["rm", "-f", &name]).output();
    assert_eq!(code.trim(), "130", "twinmorph did not end by its own SIGTERM handling: {}", String::from_utf8_lossy(&logs.stderr));
    assert!(stop_took < Duration::from_secs(30), "the stop waited {stop_took:?}: SIGTERM did not reach twinmorph");
    assert_eq!(ccx_processes_in("term/solver"), Vec::<String>::new(), "ccx left running");
    assert!(data.join("term/checkpoint/state.json").exists(), "no checkpoint after SIGTERM");
    let mut resume: Vec<&str> = term.to_vec();
    resume.push("--resume");
    let o = run_in(&conf, &data, &[], &resume).output().unwrap();
    assert!(matches!(o.status.code(), Some(0 | 1)), "resume: {}", String::from_utf8_lossy(&o.stderr));
    assert!(data.join("term/morphed.inp").exists());
    eprintln!(
        "container test: base {:.0} s, image {:.0} s, morphs {:.0} s, SIGTERM and resume {:.0} s; stop took {:.1} s",
        based.as_secs_f64(),
        (built - based).as_secs_f64(),
        (morphed - built).as_secs_f64(),
        (t0.elapsed() - morphed).as_secs_f64(),
        stop_took.as_secs_f64()
    );
}
