//! `twinmorph batch`: a series here (`--jobs`), with a broken part failing alone, its bad input
//! named by row; and on a real single-node SLURM (scripts/slurm-up): an array job submitted
//! and waited for, and a task stopped with SIGTERM that requeues and ends byte-identical.

use crate::common::{bin, ccx_available};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Three scans of one generated bead panel (noise of different seeds): a series.
fn series(dir: &Path, element_size: &str) -> PathBuf {
    for seed in ["1", "2", "3"] {
        let o = bin()
            .args(["generate", "bead-panel", "--noise", "0.02", "--seed", seed, "--element-size", element_size, "-o"])
            .arg(dir.join(format!("g{seed}")))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
    dir.join("g1/model.inp")
}

/// `twinmorph batch DIR/parts.csv -o DIR/out EXTRA…` with `csv` as parts.csv.
fn batch(dir: &Path, csv: &str, extra: &[&str]) -> (Output, PathBuf) {
    std::fs::write(dir.join("parts.csv"), csv).unwrap();
    let out = dir.join("out");
    (bin().arg("batch").arg(dir.join("parts.csv")).arg("-o").arg(&out).args(extra).output().unwrap(), out)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

#[test]
fn a_local_series_runs_in_parallel_and_a_broken_part_fails_alone() {
    let d = tempfile::tempdir().unwrap();
    series(d.path(), "5");
    std::fs::write(d.path().join("broken.inp"), "*NODE\n1, 0, 0, 0\n*ELEMENT, TYPE=S4R, ELSET=P\n1, 1, 2, 3, 4\n").unwrap();
    let csv = "name,model,scan\np1,g1/model.inp,g1/scan.stl\np2,g1/model.inp,g2/scan.stl\nbroken,broken.inp,g3/scan.stl\n";
    let (o, out) = batch(d.path(), csv, &["--jobs", "2", "--solver", "builtin"]);
    assert_eq!(o.status.code(), Some(1), "not every part converged: {}", text(&o));
    let summary = json(&out.join("summary.json"));
    let rows = summary["parts"].as_array().unwrap();
    let status: Vec<&str> = rows.iter().map(|r| r["status"].as_str().unwrap()).collect();
    assert_eq!(status, ["converged", "converged", "failed"], "{summary}");
    assert_eq!(rows[2]["exit_code"], 3);
    assert!(rows[2]["message"].as_str().unwrap().contains("broken.inp"), "the deck's own error: {}", rows[2]["message"]);
    assert!(rows[0]["max"].as_f64().unwrap() < 0.05, "{}", rows[0]);
    assert!(summary["series"]["skipped"].as_str().unwrap().contains("different models"), "{summary}");
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(csv.lines().nth(3).unwrap().starts_with("broken,failed,3,"), "{csv}");
    let page = std::fs::read_to_string(out.join("summary.html")).unwrap();
    assert!(page.contains("<td class=\"l\">failed</td>") && !page.contains("map-mean-0"), "summary.html of parts on different models");
    // Each morph ran with half the cores (two at a time).
    let threads = (std::thread::available_parallelism().unwrap().get() / 2).max(1).to_string();
    assert!(text(&o).contains(&format!("started p1 ({threads} thread(s))")), "{}", text(&o));
}

#[test]
fn bad_batch_input_names_the_row_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("m.inp"), "*NODE\n").unwrap();
    std::fs::write(d.path().join("s.stl"), "").unwrap();
    let out = d.path().join("out");
    let cases = [
        ("name,model\np1,m.inp\n", "parts.csv:1: missing column(s) scan"),
        ("name,model,scan\np1,m.inp,s.stl\np1,m.inp,s.stl\n", "parts.csv:3: part name p1 is also on line 2"),
        ("name,model,scan\np1,m.inp,s.stl\np2,missing.inp,s.stl\n", "parts.csv:3: model"),
    ];
    for (csv, expected) in cases {
        std::fs::write(d.path().join("parts.csv"), csv).unwrap();
        let o = bin().arg("batch").arg(d.path().join("parts.csv")).arg("-o").arg(&out).output().unwrap();
        assert_eq!(o.status.code(), Some(3), "{csv}: {}", text(&o));
        assert!(text(&o).contains(expected), "{expected}: {}", text(&o));
        assert!(!out.exists(), "{csv}: wrote {}", out.display());
    }
    std::fs::write(d.path().join("parts.csv"), "name,model,scan\np1,m.inp,s.stl\n").unwrap();
    let empty = d.path().join("empty-path");
    std::fs::create_dir_all(&empty).unwrap();
    let o = bin()
        .env("PATH", &empty)
        .arg("batch")
        .arg(d.path().join("parts.csv"))
        .arg("-o")
        .arg(&out)
        .args(["--slurm", "--submit"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("sbatch is not on PATH"), "{}", text(&o));
    assert!(!out.exists());
}

fn slurm_up() -> bool {
    let up = Command::new("sinfo").arg("-h").output().map(|o| o.status.success()).unwrap_or(false);
    if !up {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "sinfo fails: scripts/test starts SLURM with scripts/slurm-up");
        eprintln!("SKIPPED: no SLURM answers (sinfo fails); scripts/slurm-up starts one");
    }
    up
}

fn wait_until_gone(job: &str, limit: Duration) {
    let t0 = Instant::now();
    loop {
        let o = Command::new("squeue").args(["-h", "-j", job]).output().unwrap();
        if !o.status.success() || String::from_utf8_lossy(&o.stdout).trim().is_empty() {
            return;
        }
        assert!(t0.elapsed() < limit, "job {job} still queued after {limit:?}: {}", String::from_utf8_lossy(&o.stdout));
        std::thread::sleep(Duration::from_millis(500));
    }
}

#[test]
fn on_slurm_an_array_job_runs_the_series_and_a_stopped_task_requeues_and_resumes() {
    let _heavy = crate::heavy();
    if !slurm_up() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    series(d.path(), "5");
    let csv = "name,model,scan\np1,g1/model.inp,g1/scan.stl\np2,g1/model.inp,g2/scan.stl\np3,g1/model.inp,g3/scan.stl\n";
    let (o, out) = batch(d.path(), csv, &["--slurm", "--submit", "--wait", "--solver", "builtin"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let job = std::fs::read_to_string(out.join("slurm_job_id")).unwrap().trim().to_string();
    for (task, name) in ["p1", "p2", "p3"].iter().enumerate() {
        let env = &json(&out.join(name).join("report.json"))["environment"];
        assert_eq!(
            (env["slurm_array_job_id"].as_str(), env["slurm_array_task_id"].as_str()),
            (Some(job.as_str()), Some(task.to_string().as_str())),
            "{name}: {env}"
        );
    }
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["series"]["parts"].as_array().map(Vec::len), Some(3), "{summary}");
    assert!(out.join("series.vtu").exists());
    let page = std::fs::read_to_string(out.join("summary.html")).unwrap();
    assert!(
        page.contains("id=\"map-mean-0\"") && page.contains("id=\"map-sigma-0\"") && page.contains("<td class=\"l\">p3</td>"),
        "summary.html"
    );
    assert!(std::fs::read_to_string(out.join("twinmorph.sbatch")).unwrap().contains("#SBATCH --signal=B:TERM@120"));

    // A task stopped the way a time limit stops it (TERM to the batch shell) checkpoints,
    // requeues itself and ends with the same deck as an uninterrupted run.
    if !ccx_available() {
        return;
    }
    let big = d.path().join("big");
    let o = bin().args(["generate", "bead-panel", "--element-size", "1.5", "-o"]).arg(&big).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(d.path().join("big.csv"), "name,model,scan,solver\nbig,big/model.inp,big/scan.stl,calculix\n").unwrap();
    let out = d.path().join("out-term");
    let o = bin().arg("batch").arg(d.path().join("big.csv")).arg("-o").arg(&out).args(["--slurm", "--submit"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let job = std::fs::read_to_string(out.join("slurm_job_id")).unwrap().trim().to_string();
    let t0 = Instant::now();
    while !out.join("big/checkpoint/state.json").exists() {
        assert!(t0.elapsed() < Duration::from_secs(300), "the task never finished iteration 1");
        std::thread::sleep(Duration::from_millis(100));
    }
    let o = Command::new("scancel").args(["--batch", "--signal=TERM", &format!("{job}_0")]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    wait_until_gone(&job, Duration::from_secs(600));
    let log = std::fs::read_to_string(out.join("logs/big.log")).unwrap();
    assert!(log.contains("interrupted"), "the task was not stopped mid-run:\n{log}");
    assert_eq!(std::fs::read_to_string(out.join("status/big.exit")).unwrap().trim(), "0", "{log}");
    let local = d.path().join("local");
    let o = bin()
        .args(["morph", "big/model.inp", "big/scan.stl", "--solver", "calculix", "--threads", "1", "-o"])
        .arg(&local)
        .current_dir(d.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        std::fs::read(out.join("big/morphed.inp")).unwrap() == std::fs::read(local.join("morphed.inp")).unwrap(),
        "the requeued result differs from an uninterrupted run"
    );
    let o = bin().arg("batch").arg("--collect").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}
