//! Known-answer tests: CPD recovers known rigid, affine and smooth non-rigid transforms of 3-D
//! closed curves and open chains with noise and outliers; the low-rank M-step agrees with the
//! dense one; bad input gives typed errors.

mod common;
use common::*;
use twinmorph_registration::{cpd, CpdParams, KernelSolve, Model, RegError, Transform};

/// Target = dense, differently sampled copy of the curve under `f`, with noise and outliers.
fn make_target(curve: &dyn Fn(f64) -> [f64; 3], f: &dyn Fn([f64; 3]) -> [f64; 3], n: usize, closed: bool, rng: &mut Rng) -> Vec<[f64; 3]> {
    let clean: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let u = if closed { i as f64 / n as f64 } else { i as f64 / (n - 1) as f64 };
            f(curve(u + if closed { 0.0031 } else { 0.0 }))
        })
        .collect();
    with_outliers(noisy(&clean, 0.2, rng), n / 20, rng)
}

fn source(curve: &dyn Fn(f64) -> [f64; 3], m: usize, closed: bool) -> Vec<[f64; 3]> {
    (0..m)
        .map(|i| {
            let u = if closed { i as f64 / m as f64 } else { i as f64 / (m - 1) as f64 };
            curve(u + if closed { 0.05 } else { NONUNI_OPEN } * (std::f64::consts::TAU * u).sin() / std::f64::consts::TAU)
        })
        .collect()
}

const NONUNI_OPEN: f64 = 0.0;
fn closed_curve(u: f64) -> [f64; 3] {
    saddle(300.0, u * std::f64::consts::TAU)
}
fn open_curve(u: f64) -> [f64; 3] {
    chain(200.0, u)
}

#[test]
fn rigid_recovers_rotation_translation_closed_and_open() {
    let r = rot([0.2, 0.5, 1.0], 0.35);
    let f = |p: [f64; 3]| {
        let q = mat_apply(&r, p);
        [q[0] + 12.0, q[1] - 7.0, q[2] + 4.0]
    };
    for (curve, closed) in [(&closed_curve as &dyn Fn(f64) -> [f64; 3], true), (&open_curve, false)] {
        let mut rng = Rng(11);
        let src = source(curve, 200, closed);
        let tgt = make_target(curve, &f, 2000, closed, &mut rng);
        let p = CpdParams { w: 0.1, tolerance: 1e-8, max_iterations: 200, ..CpdParams::default() };
        let out = cpd(Model::Rigid, &src, &tgt, &p).unwrap();
        let truth: Vec<[f64; 3]> = src.iter().map(|q| f(*q)).collect();
        let e = rms(&out.points, &truth);
        let Transform::Similarity { s, r: rr, .. } = &out.transform else { panic!("not a similarity") };
        let rerr = (0..3).flat_map(|i| (0..3).map(move |j| (i, j))).map(|(i, j)| (rr[(i, j)] - r[i][j]).abs()).fold(0.0, f64::max);
        eprintln!(
            "rigid closed={closed}: σ² {:.3e} mm², RMS point error {e:.4} mm, scale {s:.6}, max |R−R*| {rerr:.2e}, {} it",
            out.sigma2_data, out.iterations
        );
        assert!(e < 0.1, "rigid point error {e}");
        assert!((s - 1.0).abs() < 1e-3 && rerr < 1e-3);
        // the returned transform reproduces the returned points
        assert!(max_dist(&out.transform.apply(&src), &out.points) < 1e-9);
    }
}

#[test]
fn affine_recovers_shear_and_anisotropic_scale() {
    let b = [[1.04, 0.05, 0.0], [-0.03, 0.97, 0.02], [0.01, 0.0, 1.02]];
    let f = |p: [f64; 3]| {
        let q = mat_apply(&b, p);
        [q[0] - 5.0, q[1] + 3.0, q[2] + 8.0]
    };
    for (curve, closed) in [(&closed_curve as &dyn Fn(f64) -> [f64; 3], true), (&open_curve, false)] {
        let mut rng = Rng(5);
        let src = source(curve, 200, closed);
        let tgt = make_target(curve, &f, 2000, closed, &mut rng);
        let p = CpdParams { w: 0.1, tolerance: 1e-8, max_iterations: 200, ..CpdParams::default() };
        let out = cpd(Model::Affine, &src, &tgt, &p).unwrap();
        let truth: Vec<[f64; 3]> = src.iter().map(|q| f(*q)).collect();
        let e = rms(&out.points, &truth);
        eprintln!("affine closed={closed}: RMS point error {e:.4} mm, {} it", out.iterations);
        // open chains: the affine fit of a thin 3-D chain is softer (measured 0.66 mm of ~10 mm)
        let bound = if closed { 0.15 } else { 0.8 };
        assert!(e < bound, "affine point error {e}");
        assert!(max_dist(&out.transform.apply(&src), &out.points) < 1e-9);
    }
}

#[test]
fn nonrigid_recovers_smooth_field_shape() {
    // shape error (distance to the true deformed curve) must drop well below the initial error
    let f = |p: [f64; 3]| {
        let d = smooth_field(p, 150.0, 5.0);
        [p[0] + d[0], p[1] + d[1], p[2] + d[2]]
    };
    for (curve, closed) in [(&closed_curve as &dyn Fn(f64) -> [f64; 3], true), (&open_curve, false)] {
        let mut rng = Rng(3);
        let src = source(curve, 300, closed);
        let tgt = make_target(curve, &f, 3000, closed, &mut rng);
        let truth_dense: Vec<[f64; 3]> = (0..20000).map(|i| f(curve(i as f64 / 19999.0))).collect();
        let shape_err = |pts: &[[f64; 3]]| {
            let d: Vec<f64> = pts.iter().map(|p| truth_dense.iter().map(|q| dist(*p, *q)).fold(f64::INFINITY, f64::min)).collect();
            ((d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt(), d.iter().copied().fold(0.0, f64::max))
        };
        let (e0, _) = shape_err(&src);
        let p = CpdParams { w: 0.1, beta: 1.0, tolerance: 1e-8, max_iterations: 150, ..CpdParams::default() };
        let out = cpd(Model::NonRigid, &src, &tgt, &p).unwrap();
        let (e, emax) = shape_err(&out.points);
        eprintln!(
            "non-rigid closed={closed}: shape RMS {e0:.3} → {e:.3} mm (max {emax:.3}), σ² {:.3e} mm², {} it",
            out.sigma2_data, out.iterations
        );
        assert!(e < 0.15 && emax < 0.6, "non-rigid shape error {e} / {emax}");
        assert!(max_dist(&out.transform.apply(&src), &out.points) < 1e-8);
    }
}

#[test]
fn low_rank_agrees_with_dense() {
    let f = |p: [f64; 3]| {
        let d = smooth_field(p, 150.0, 4.0);
        [p[0] + d[0] + 2.0, p[1] + d[1], p[2] + d[2]]
    };
    let mut rng = Rng(9);
    let src = source(&closed_curve, 400, true);
    let tgt = make_target(&closed_curve, &f, 3000, true, &mut rng);
    let base = CpdParams { w: 0.05, beta: 2.0, tolerance: 1e-10, max_iterations: 30, ..CpdParams::default() };
    let dense = cpd(Model::NonRigid, &src, &tgt, &CpdParams { kernel: KernelSolve::Dense, ..base }).unwrap();
    let low = cpd(Model::NonRigid, &src, &tgt, &CpdParams { kernel: KernelSolve::LowRank { rank: 40 }, ..base }).unwrap();
    let d = max_dist(&dense.points, &low.points);
    eprintln!("low-rank K=40 vs dense: max difference {d:.3e} mm after {} iterations", low.iterations);
    assert!(d < 1e-3, "low-rank differs from dense by {d} mm");
}

#[test]
fn bad_input_is_a_typed_error() {
    let good = source(&closed_curve, 50, true);
    let p = CpdParams::default();
    assert!(matches!(cpd(Model::Rigid, &[], &good, &p), Err(RegError::TooFewPoints { .. })));
    let mut nan = good.clone();
    nan[7][2] = f64::NAN;
    assert!(matches!(cpd(Model::NonRigid, &nan, &good, &p), Err(RegError::NonFinite { index: 7, .. })));
    let mut dup = good.clone();
    dup[9] = dup[3];
    assert!(matches!(cpd(Model::Affine, &good, &dup, &p), Err(RegError::DuplicatePoints { first: 3, second: 9, .. })));
    let line: Vec<[f64; 3]> = (0..20).map(|i| [i as f64, 0.5 * i as f64, -(i as f64)]).collect();
    assert!(matches!(cpd(Model::Rigid, &line, &good, &p), Err(RegError::Collinear { .. })));
    assert!(matches!(cpd(Model::Rigid, &good, &good, &CpdParams { w: 1.0, ..p }), Err(RegError::InvalidParameter { name: "w", .. })));
    assert!(matches!(
        cpd(Model::NonRigid, &good, &good, &CpdParams { beta: -1.0, ..p }),
        Err(RegError::InvalidParameter { name: "beta", .. })
    ));
}

#[test]
fn affine_on_a_planar_source_keeps_the_plane_and_recovers_the_map() {
    // flat sheet perimeters are planar: YPY is singular in the normal direction
    let src: Vec<[f64; 3]> = (0..120)
        .map(|i| {
            let t = i as f64 / 120.0 * std::f64::consts::TAU;
            [100.0 * t.cos(), 60.0 * t.sin() + 10.0 * (2.0 * t).sin(), 5.0]
        })
        .collect();
    let r = rot([0.1, 0.2, 1.0], 0.2);
    let f = |p: [f64; 3]| {
        let q = mat_apply(&r, [1.02 * p[0], 0.99 * p[1], p[2]]);
        [q[0] + 3.0, q[1] - 2.0, q[2] + 1.0]
    };
    let tgt: Vec<[f64; 3]> = (0..1500)
        .map(|i| {
            let t = (i as f64 + 0.3) / 1500.0 * std::f64::consts::TAU;
            f([100.0 * t.cos(), 60.0 * t.sin() + 10.0 * (2.0 * t).sin(), 5.0])
        })
        .collect();
    let p = CpdParams { w: 0.0, tolerance: 1e-9, max_iterations: 300, ..CpdParams::default() };
    let out = cpd(Model::Affine, &src, &tgt, &p).unwrap();
    let truth: Vec<[f64; 3]> = src.iter().map(|q| f(*q)).collect();
    let e = rms(&out.points, &truth);
    // an off-plane point goes to the image plane's side, not collapsed onto it
    let off = out.transform.apply(&[[0.0, 0.0, 15.0]])[0];
    let want = f([0.0, 0.0, 15.0]);
    eprintln!("planar affine: RMS {e:.4} mm, off-plane point error {:.3} mm, {} it", dist(off, want), out.iterations);
    assert!(e < 0.05, "planar affine error {e}");
    assert!(dist(off, want) < 0.5);
}
