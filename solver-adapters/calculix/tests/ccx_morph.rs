//! Real ccx on generated S3/S4/S4R patches: the rigid-body test of docs/SOLVERS.md §1.1 and
//! a bump test. Skipped loudly without ccx unless CI=true.

mod common;
use common::*;
use twinmorph_calculix::CalculixSolver;

fn solve_rigid(shape: Shape, kind: Kind) {
    let Some(ccx) = ccx() else { return };
    let p = patch(shape, kind, true);
    let load = rigid_load(&p);
    let dir = tempfile::tempdir().unwrap();
    let solver = solver_in(&ccx, dir.path(), &p.deck);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let j = job("rigid", &p, &load);
    let u = rt.block_on(solver.run_job(&j)).unwrap_or_else(|e| panic!("{shape:?} {kind:?}: {e}"));
    let mut worst: f64 = 0.0;
    let mut tangential: f64 = 0.0;
    for (k, x) in p.model.coords.iter().enumerate() {
        let r = rigid(*x);
        let d = [u.u[k][0] - r[0], u.u[k][1] - r[1], u.u[k][2] - r[2]];
        worst = worst.max(dot(d, d).sqrt());
        let n = p.normals[k];
        let un = dot(r, n);
        tangential = tangential.max(
            dot([r[0] - un * n[0], r[1] - un * n[1], r[2] - un * n[2]], [r[0] - un * n[0], r[1] - un * n[1], r[2] - un * n[2]]).sqrt(),
        );
    }
    eprintln!("{shape:?} {kind:?}: max |u - u_rigid| = {worst:.2e} mm (tangential part up to {tangential:.3} mm)");
    assert!(tangential > 0.1, "the test must exercise tangential motion");
    // S4R (ccx: C3D8R with hourglass control) on curved patches reproduces the rigid rotation
    // only to a few 1e-6 mm (measured 2.0e-6 bend, 4.5e-6 cylinder; with or without *NORMAL),
    // while S3/S4 and flat S4R are at the 7-digit print limit (~7e-8). Measured on the
    // cylinder: the error is 0 for a pure translation and exactly linear in the rotation
    // (2.25e-6, 4.5e-6, 9.0e-6 for 0.5x, 1x, 2x omega), i.e. ccx's S4R stiffness does not
    // annihilate infinitesimal rotations on curved geometry. Element behaviour, not constraint
    // kinematics: the constraints themselves are met to 1e-7 (physics check).
    let tol = if kind == Kind::S4R && shape != Shape::Flat { 1e-5 } else { 1e-6 };
    assert!(worst < tol, "{shape:?} {kind:?}: max |u - u_rigid| = {worst:e}");
}

#[test]
fn rigid_flat_s3() {
    solve_rigid(Shape::Flat, Kind::S3)
}
#[test]
fn rigid_flat_s4() {
    solve_rigid(Shape::Flat, Kind::S4)
}
#[test]
fn rigid_flat_s4r() {
    solve_rigid(Shape::Flat, Kind::S4R)
}
#[test]
fn rigid_cylinder_s3() {
    solve_rigid(Shape::Cylinder, Kind::S3)
}
#[test]
fn rigid_cylinder_s4() {
    solve_rigid(Shape::Cylinder, Kind::S4)
}
#[test]
fn rigid_cylinder_s4r() {
    solve_rigid(Shape::Cylinder, Kind::S4R)
}
#[test]
fn rigid_bend_s3() {
    solve_rigid(Shape::Bend, Kind::S3)
}
#[test]
fn rigid_bend_s4() {
    solve_rigid(Shape::Bend, Kind::S4)
}
#[test]
fn rigid_bend_s4r() {
    solve_rigid(Shape::Bend, Kind::S4R)
}

/// Perimeter fixed, interior bump of 2 mm along the normal: constraints met, finite, bounded
/// (physics check inside `run_job`), and the flat plate stays free of in-plane motion.
fn solve_bump(shape: Shape, kind: Kind) {
    let Some(ccx) = ccx() else { return };
    let p = patch(shape, kind, true);
    let load = bump_load(&p, 2.0);
    let dir = tempfile::tempdir().unwrap();
    let solver = solver_in(&ccx, dir.path(), &p.deck);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let j = job("bump", &p, &load);
    let u = rt.block_on(solver.run_job(&j)).unwrap_or_else(|e| panic!("{shape:?} {kind:?}: {e}"));
    let mut worst_bc: f64 = 0.0;
    let mut max_t: f64 = 0.0;
    for (k, pr) in &load.prescribed {
        let uk = u.u[*k as usize];
        match pr {
            twinmorph_solver_api::Prescribed::Normal { normal, value } => {
                worst_bc = worst_bc.max((dot(uk, *normal) - value).abs());
                let t = [uk[0] - value * normal[0], uk[1] - value * normal[1], uk[2] - value * normal[2]];
                max_t = max_t.max(dot(t, t).sqrt());
            }
            twinmorph_solver_api::Prescribed::Vector(_) => worst_bc = worst_bc.max(dot(uk, uk).sqrt()),
        }
    }
    eprintln!("{shape:?} {kind:?} bump: max |u.n - d| = {worst_bc:.1e}, max tangential {max_t:.3} mm");
    assert!(worst_bc < 1e-6, "{worst_bc:e}");
    if shape == Shape::Flat {
        // Known answer: in linear theory a flat plate's bending does not couple to membrane
        // action, so a normal bump produces no in-plane motion at all.
        assert!(max_t < 1e-6, "flat plate moved in-plane by {max_t:e}");
    } else {
        // Curved shells do couple: the bump drags material tangentially.
        assert!(max_t > 1e-3 && max_t < 2.0, "tangential motion {max_t}");
    }
}

#[test]
fn bump_flat_s3() {
    solve_bump(Shape::Flat, Kind::S3)
}
#[test]
fn bump_flat_s4() {
    solve_bump(Shape::Flat, Kind::S4)
}
#[test]
fn bump_flat_s4r() {
    solve_bump(Shape::Flat, Kind::S4R)
}
#[test]
fn bump_cylinder_s4() {
    solve_bump(Shape::Cylinder, Kind::S4)
}
#[test]
fn bump_bend_s4r() {
    solve_bump(Shape::Bend, Kind::S4R)
}
#[test]
fn bump_bend_s3() {
    solve_bump(Shape::Bend, Kind::S3)
}

/// "number of equations" as ccx prints it to stdout.
fn equation_count(stdout: &str) -> usize {
    let mut lines = stdout.lines();
    while let Some(l) = lines.next() {
        if l.trim() == "number of equations" {
            return lines.next().and_then(|n| n.trim().parse().ok()).expect("count after the label");
        }
    }
    panic!("no equation count in ccx output");
}

/// docs/SOLVERS.md §1.2: at a bend with 45° between element normals ccx makes knots (extra
/// rigid-body MPCs, visible as more equations); `*NORMAL` with the averaged normals removes
/// them. The rigid-body test stays exact either way.
#[test]
fn normal_cards_remove_knots_at_a_sharp_bend() {
    let Some(ccx) = ccx() else { return };
    let p = patch(Shape::SharpBend, Kind::S4, true);
    let load = rigid_load(&p);
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let mut counts = Vec::new();
    for with_normals in [false, true] {
        let dir = tempfile::tempdir().unwrap();
        let solver = solver_in(&ccx, dir.path(), &p.deck);
        let mut j = job("knot", &p, &load);
        if !with_normals {
            j.normals = None;
        }
        let u = rt.block_on(solver.run_job(&j)).unwrap();
        let worst = p
            .model
            .coords
            .iter()
            .zip(&u.u)
            .map(|(x, v)| {
                let r = rigid(*x);
                let d = [v[0] - r[0], v[1] - r[1], v[2] - r[2]];
                dot(d, d).sqrt()
            })
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "with_normals={with_normals}: {worst:e}");
        counts.push(equation_count(&std::fs::read_to_string(dir.path().join("knot/knot.stdout")).unwrap()));
    }
    eprintln!("equations without *NORMAL: {}, with: {}", counts[0], counts[1]);
    // One extra equation per knot node: the two bend rows of 5 nodes each.
    assert_eq!(counts[0] - counts[1], 2 * (p.size.1 + 1), "{counts:?}");
}

#[test]
fn probe_reports_the_version_and_program() {
    use twinmorph_solver_api::Solver;
    let Some(ccx) = ccx() else { return };
    let c = CalculixSolver::with_command(vec![ccx.display().to_string()]).probe().unwrap();
    eprintln!("{c:?}");
    let v = c.version.strip_prefix("CalculiX ").unwrap();
    assert!(v.split('.').all(|p| p.parse::<u32>().is_ok()), "{}", c.version);
    assert_eq!(c.program.as_deref(), Some(ccx.as_path()));
    let missing = CalculixSolver::with_command(vec!["/nonexistent/ccx".into()]).probe();
    assert!(matches!(missing, Err(twinmorph_solver_api::SolveError::NotFound { .. })));
}

/// Through the `Solver` trait, as the morph loop calls it (future must be `Send`).
#[test]
fn solve_through_the_trait() {
    use twinmorph_solver_api::Solver;
    let Some(ccx) = ccx() else { return };
    let p = patch(Shape::Cylinder, Kind::S3, true);
    let load = bump_load(&p, 1.5);
    let dir = tempfile::tempdir().unwrap();
    let mut solver = solver_in(&ccx, dir.path(), &p.deck);
    assert_eq!(solver.id(), "calculix");
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let j = job("trait", &p, &load);
    let fut = solver.solve(&j);
    fn assert_send<T: Send>(_: &T) {}
    assert_send(&fut);
    let u = rt.block_on(fut).unwrap();
    assert_eq!(u.u.len(), p.model.node_count());
    let centre = p.interior.iter().map(|&k| dot(u.u[k as usize], p.normals[k as usize])).fold(0.0, f64::max);
    assert!((centre - 1.5).abs() < 0.05, "peak normal displacement {centre}");
}

/// A cylinder patch whose curved edge is a rigid body on a free reference node 40 mm off it,
/// under the bump load (the members carry no BC of their own).
fn patch_with_free_rigid_edge() -> (Patch, twinmorph_solver_api::LoadCase, String) {
    let mut p = patch(Shape::Cylinder, Kind::S4, true);
    let members: Vec<u32> = (0..p.model.coords.len() as u32).filter(|&k| p.grid[k as usize].1 == p.size.1).collect();
    let at = p.model.coords[members[members.len() / 2] as usize];
    let reference = p.model.coords.len() as u32;
    p.model.node_ids.push(9001);
    p.model.coords.push([at[0], at[1] + 40.0, at[2]]);
    p.normals.push([0.0, 0.0, 1.0]);
    p.model.couplings.push(twinmorph_solver_api::Coupling {
        kind: twinmorph_solver_api::CouplingKind::Kinematic,
        reference,
        nodes: members.clone(),
        pinned: vec![],
        dofs: vec![1, 2, 3],
        rigid_body: true,
        rotation: None,
        location: "test".into(),
    });
    let rot = twinmorph_solver_api::inp_step::rotation_node_ids(&p.model)[0].unwrap();
    let ids: Vec<String> = members.iter().map(|&k| p.model.node_ids[k as usize].to_string()).collect();
    let x = p.model.coords[reference as usize];
    let deck = format!(
        "{}*NODE\n9001, {}, {}, {}\n{rot}, 0., 0., 0.\n*NSET, NSET=RB\n{}\n*RIGID BODY, NSET=RB, REF NODE=9001, ROT NODE={rot}\n",
        p.deck,
        x[0],
        x[1],
        x[2],
        ids.join(",\n")
    );
    let mut load = bump_load(&p, 2.0);
    load.prescribed.retain(|(k, _)| !members.contains(k));
    (p, load, deck)
}

#[test]
fn a_free_rigid_body_superposed_from_held_solves_equals_the_direct_solve() {
    let Some(ccx) = ccx() else { return };
    let (p, load, deck) = patch_with_free_rigid_edge();
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let solve = |members: usize, name: &str| {
        let solver = CalculixSolver { superposed_members: members, ..solver_in(&ccx, dir.path(), &deck) };
        let u = rt.block_on(solver.run_job(&job(name, &p, &load))).unwrap_or_else(|e| panic!("{name}: {e}"));
        let text = std::fs::read_to_string(dir.path().join(name).join(format!("{name}.inp"))).unwrap();
        (u.u, text.matches("*STEP").count())
    };
    let (direct, direct_steps) = solve(usize::MAX, "direct");
    let (superposed, steps) = solve(1, "held");
    assert_eq!((direct_steps, steps), (1, 7), "one step direct; held plus six unit steps superposed");
    let scale = direct.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = direct.iter().zip(&superposed).flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs())).fold(0.0, f64::max);
    eprintln!("free rigid edge: max |u| {scale:.4} mm, superposed against direct {worst:.2e} mm");
    // the members must move (the test would pass on a body held still)
    let moved = p.model.couplings[0].nodes.iter().map(|&k| dot(direct[k as usize], direct[k as usize]).sqrt()).fold(0.0, f64::max);
    assert!(moved > 0.05 * scale, "members moved {moved}");
    // the .dat prints 7 digits, and the superposition adds six scaled unit solutions
    assert!(worst < 5e-6 * scale, "superposed differs from direct by {worst:e}");
}
