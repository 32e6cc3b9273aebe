//! The two-domain factorisation (two threads, single precision, refined) against the single
//! one: same displacements on a curved sheet with rotated normal BCs and constraints that cross
//! the cut, and a mechanism, which rounding hides from the pivots, is still located and reported.
#![allow(clippy::needless_range_loop)]

use twinmorph_builtin::case::{NodeBc, StaticCase};
use twinmorph_builtin::engine::Engine;
use twinmorph_builtin::error::BuiltinError;
use twinmorph_builtin::meshgen::{grid, node, regular, GridSpec};
use twinmorph_solver_api::*;

/// A 72×60 quad sheet (≈ 26k DOF, above the split threshold), curved and tilted.
fn sheet() -> (FeModel, GridSpec) {
    let spec = GridSpec { nx: 72, ny: 60, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
    let m = grid(
        &spec,
        |u, v| {
            let (x, y) = (144.0 * u, 120.0 * v);
            let z = 0.002 * (x - 72.0).powi(2) + 5.0 * (std::f64::consts::PI * v).sin();
            [x, 0.9 * y - 0.3 * z, 0.3 * y + 0.9 * z]
        },
        regular,
    );
    (m, spec)
}

fn morph_case(m: &FeModel, spec: &GridSpec) -> StaticCase {
    let mut bcs = Vec::new();
    for i in 0..=spec.nx {
        for j in 0..=spec.ny {
            let n = node(spec, i, j);
            let p = m.coords[n as usize];
            if i == 0 || j == 0 || i == spec.nx || j == spec.ny {
                bcs.push((n, NodeBc::translation([0.01 * p[1], -0.02, 0.001 * p[0]])));
            } else if i % 4 == 0 && j % 4 == 0 {
                let s = (i as f64 * 0.37 + j as f64 * 0.11).sin();
                let nrm = [0.1 * s, -0.3, 0.95];
                let l = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
                bcs.push((n, NodeBc::normal(nrm.map(|v| v / l), 0.2 * s)));
            }
        }
    }
    StaticCase { bcs, forces: vec![] }
}

fn max_rel_diff(a: &[[f64; 6]], b: &[[f64; 6]]) -> f64 {
    let max = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter().flatten().zip(b.iter().flatten()).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / max
}

#[test]
fn two_domains_give_the_single_factorisation_s_displacements() {
    let (mut m, spec) = sheet();
    // an *EQUATION and an *MPC BEAM from one end of the sheet to the other cross any cut
    let (a, b) = (node(&spec, 3, 30), node(&spec, 69, 30));
    m.equations.push(LinearConstraint { terms: vec![(node(&spec, 5, 5), 3, 1.0), (node(&spec, 67, 55), 3, -1.0)] });
    m.mpcs.push(Mpc::Beam { nodes: [a, b] });
    let case = morph_case(&m, &spec);
    let mut two = Engine::new(2);
    let split = two.solve(&m, &case).unwrap();
    assert!(split.stats.two_domain, "the sheet should be factored as two domains");
    let single = Engine::new(1).solve(&m, &case).unwrap();
    assert!(!single.stats.two_domain);
    let d = max_rel_diff(&split.u, &single.u);
    eprintln!("max |Δu| / max |u| = {d:.2e}, backward error {:.1e}", split.stats.residual);
    assert!(d < 1e-9, "two-domain and single factorisations differ by {d:.2e}");
    // the domains are factored in single precision: refinement brings the solution to double
    assert!(split.stats.refinement_steps > 0 && split.stats.residual < 1e-13);
    // four threads: two domains, each with parallel supernode kernels
    let four = Engine::new(4).solve(&m, &case).unwrap();
    assert!(four.stats.two_domain);
    assert!(max_rel_diff(&four.u, &single.u) < 1e-9);
    // the constraints hold in the two-domain solution
    let ua = split.u[a as usize];
    let ub = split.u[b as usize];
    assert!((ua[3] - ub[3]).abs() < 1e-12 && (ua[4] - ub[4]).abs() < 1e-12);
    let (p, q) = (node(&spec, 5, 5) as usize, node(&spec, 67, 55) as usize);
    assert!((split.u[p][2] - split.u[q][2]).abs() < 1e-12);
    // a second iteration reuses both domains' symbolic analyses
    let mut case2 = case.clone();
    for (_, bc) in case2.bcs.iter_mut() {
        for v in bc.fixed.iter_mut().flatten() {
            *v *= 0.5;
        }
    }
    let again = two.solve(&m, &case2).unwrap();
    assert!(again.stats.symbolic_reused && again.stats.two_domain);
    assert!(again.stats.factor_reused, "the same matrix (only the prescribed values changed) is not factored again");
    let half: Vec<[f64; 6]> = split.u.iter().map(|u| u.map(|v| 0.5 * v)).collect();
    assert!(max_rel_diff(&again.u, &half) < 1e-9, "linear in the prescribed values");
}

#[test]
fn a_mechanism_is_located_also_with_two_threads() {
    // held at one node only: the sheet can rotate about it
    let (m, spec) = sheet();
    let case = StaticCase {
        bcs: vec![(node(&spec, 0, 0), NodeBc::translation([0.0; 3])), (node(&spec, 72, 60), NodeBc::normal([0.0, 0.0, 1.0], 0.1))],
        forces: vec![],
    };
    let report = |threads| match Engine::new(threads).solve(&m, &case) {
        Err(BuiltinError::Mechanism { nodes, .. }) => nodes,
        other => panic!("expected a mechanism, got {:?}", other.map(|s| s.stats)),
    };
    let (two, one) = (report(2), report(1));
    assert!(!two.is_empty());
    assert_eq!(two, one, "the same free motion is reported");
}
