//! Agreement with pycpd 2.0.0 on the same data file: rigid, affine and deformable registration
//! give the same registered points to 1e-6 mm and the same iteration count (same parameters,
//! same target-frame normalisation). Runs in CI (CI=true); skips loudly without Python locally.

mod common;
use common::*;
use twinmorph_registration::{cpd, CpdParams, KernelSolve, Model};

fn run_pycpd(py: &std::path::Path, model: &str, dir: &std::path::Path, p: &CpdParams) -> (Vec<[f64; 3]>, usize) {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/pycpd_oracle.py");
    let out = dir.join(format!("{model}.out"));
    let o = std::process::Command::new(py)
        .arg(script)
        .args([model, "source.txt", "target.txt"])
        .arg(&out)
        .args([p.w, p.beta, p.lambda, p.tolerance].map(|v| format!("{v:e}")))
        .arg(p.max_iterations.to_string())
        .current_dir(dir)
        .output()
        .expect("run python");
    assert!(o.status.success(), "pycpd failed: {}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout).to_string();
    let iters = line.split_whitespace().next().unwrap().parse().unwrap();
    (read_points(&out), iters)
}

#[test]
fn rust_cpd_matches_pycpd_rigid_affine_deformable() {
    let Some(py) = python_or_skip("CPD agreement with pycpd") else { return };
    // M = 150 takes the faer LU path of the non-rigid M-step, M = 40 the nalgebra one
    agree(&py, 150, 900, 7);
    agree(&py, 40, 300, 8);
}

fn agree(py: &std::path::Path, m: usize, n: usize, seed: u64) {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(seed);
    // source: FE-like nodes on a 300 mm saddle; target: moved, deformed, denser, noisy, with outliers
    let src = saddle_points(300.0, m, 0.3);
    let r = rot([0.3, -0.2, 1.0], 0.12);
    let tgt_clean: Vec<[f64; 3]> = saddle_points(300.0, n, -0.2)
        .into_iter()
        .map(|p| {
            let f = smooth_field(p, 150.0, 4.0);
            let q = mat_apply(&r, [p[0] + f[0], p[1] + f[1], p[2] + f[2]]);
            [q[0] + 3.6, q[1] - 2.0, q[2] + 1.0]
        })
        .collect();
    let tgt = with_outliers(noisy(&tgt_clean, 0.3, &mut rng), n / 30, &mut rng);
    write_points(&dir.path().join("source.txt"), &src);
    write_points(&dir.path().join("target.txt"), &tgt);
    // the Rust side reads the same file (exact round trip of the 17-digit text)
    let src_f = read_points(&dir.path().join("source.txt"));
    let tgt_f = read_points(&dir.path().join("target.txt"));
    for (model, name) in [(Model::Rigid, "rigid"), (Model::Affine, "affine"), (Model::NonRigid, "deformable")] {
        let p = CpdParams { w: 0.1, tolerance: 1e-6, max_iterations: 60, kernel: KernelSolve::Dense, ..CpdParams::default() };
        let ours = cpd(model, &src_f, &tgt_f, &p).unwrap();
        let (theirs, iters) = run_pycpd(py, name, dir.path(), &p);
        let dmax = max_dist(&ours.points, &theirs);
        let moved = max_dist(&ours.points, &src_f);
        eprintln!(
            "M={m} N={n} {name}: iterations rust {} pycpd {iters}; max |rust − pycpd| = {dmax:.3e} mm (points moved up to {moved:.2} mm)",
            ours.iterations
        );
        assert_eq!(ours.iterations, iters, "{name}: iteration counts differ");
        assert!(dmax < 1e-6, "{name}: rust and pycpd differ by {dmax} mm");
        assert!(moved > 1.0, "{name}: registration did nothing");
    }
}
