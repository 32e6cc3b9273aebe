//! The step's judging rules on a small plate: the fixed set, roll-back of suspect BCs, the
//! rejected result, and a nominal model that already fits.

use twinmorph_fe::{Element, ElementFamily, FeModel, Material, Property};
use twinmorph_geom::{BvhIndex, TriMesh};
use twinmorph_morph::params::{MorphParams, PerimeterParams};
use twinmorph_morph::report::DistanceStats;
use twinmorph_morph::step::{Attempt, Morph, Solved};
use twinmorph_morph::Problem;

/// A 10 × 10 S4 plate of 5 mm elements at z = 0.
fn plate() -> FeModel {
    let n = 11;
    let mut m = FeModel::default();
    for j in 0..n {
        for i in 0..n {
            m.node_ids.push((j * n + i + 1) as i64);
            m.coords.push([5.0 * i as f64, 5.0 * j as f64, 0.0]);
        }
    }
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = (j * n + i) as u32;
            let nodes = vec![a, a + 1, a + n as u32 + 1, a + n as u32];
            m.elements.push(Element {
                id: m.elements.len() as i64 + 1,
                type_name: "S4".into(),
                family: ElementFamily::Shell4,
                nodes,
                property: Some(0),
            });
        }
    }
    m.materials.push(Material { name: "STEEL".into(), young: Some(210000.0), poisson: Some(0.3), other_behaviours: vec![] });
    m.properties.push(Property::Shell { thickness: 1.0, material: Some(0), offset: 0.0, opaque: false, elset: "EALL".into() });
    m
}

/// A finer scan of the same plate, `dz` above it.
fn scan(dz: f64) -> TriMesh {
    let n = 21;
    let vertices = (0..n * n).map(|k| [2.5 * (k % n) as f64, 2.5 * (k / n) as f64, dz]).collect();
    let mut faces = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = (j * n + i) as u32;
            faces.push([a, a + 1, a + n as u32 + 1]);
            faces.push([a, a + n as u32 + 1, a + n as u32]);
        }
    }
    TriMesh::new(vertices, faces).unwrap()
}

/// Run `f` on the morph of the plate onto a scan `dz` above it, without perimeter matching.
fn with_morph(dz: f64, f: impl FnOnce(&Problem<'_>, &Morph<'_, '_>)) {
    let model = plate();
    let mesh = scan(dz);
    let bvh = BvhIndex::build(&mesh);
    let perimeters = PerimeterParams { enabled: false, ..Default::default() };
    let problem = twinmorph_morph::setup::problem(&model, &vec![true; model.elements.len()], &bvh, &perimeters);
    let params = MorphParams { perimeters, ..MorphParams::default() };
    f(&problem, &Morph::new(&problem, &params).unwrap());
}

#[test]
fn the_fixed_set_judges_and_a_worse_iteration_is_suspected_then_rejected() {
    with_morph(2.0, |problem, morph| {
        assert_eq!(morph.fixed.iter().filter(|f| **f).count(), morph.nominal.stats.covered);
        let mut state = morph.start();
        assert_eq!(morph.next_iteration(&state), Some(1));
        let geometry = twinmorph_morph::step::Geometry::of(&state.coords, &problem.faces);
        let plan = morph.plan(&state, &geometry, &morph.nominal);
        assert!(plan.boundary.roles.contains(&twinmorph_morph::boundary::NodeRole::NormalClassC), "2 mm off: class (c) BCs");

        // A solve that pushes the plate away from the scan: 4 mm off instead of 2.
        let away: Vec<[f64; 3]> = state.coords.iter().map(|_| [0.0, 0.0, -2.0]).collect();
        let attempt: Attempt = morph.attempt(&state.coords, &away);
        let solved = Solved { attempt, retries: 0, damping: 1.0 };
        let g = twinmorph_morph::step::Geometry::of(&solved.attempt.coords, &problem.faces);
        let after = morph.match_scan(&solved.attempt.coords, &g);
        let record = morph.record(&plan, &solved, &g, &after);
        assert!((record.fixed.rms - 4.0).abs() < 1e-9, "{:?}", record.fixed);
        let (suspects, why) = morph.suspect(&state, &plan, &record).expect("a worse fixed set is suspected");
        assert!(suspects.far_normals && !suspects.perimeters, "no perimeter vectors here: the class (c) BCs are held back");
        assert!(why.contains("rose from 2.0000 to 4.0000") && why.contains("limited to 1 mm steps"), "{why}");
        state.suspects = suspects;
        // next, the removed rows next to the plate's outline take BCs too
        assert!(plan.boundary.roles.contains(&twinmorph_morph::boundary::NodeRole::FilteredRows));
        let (rows, why) = morph.suspect(&state, &plan, &record).expect("then the removed rows");
        assert!(rows.removed_rows && rows.far_normals && why.contains("removed rows too"), "{why}");
        let mut relaxed = state.clone();
        relaxed.suspects = rows;
        let planned = morph.plan(&relaxed, &geometry, &morph.nominal);
        assert!(!planned.boundary.roles.contains(&twinmorph_morph::boundary::NodeRole::FilteredRows), "no row is removed now");
        state.suspects = rows;
        assert!(morph.suspect(&state, &plan, &record).is_none(), "nothing left to suspect");
        // redone, the far nodes still get their BCs, by steps of the class (b) bound: dropped
        // whole, they would never come in
        let redo = morph.plan(&state, &geometry, &morph.nominal);
        let far: Vec<f64> = (0..redo.boundary.roles.len())
            .filter(|&i| redo.boundary.roles[i] == twinmorph_morph::boundary::NodeRole::NormalClassC)
            .map(|i| redo.boundary.values[i])
            .collect();
        assert!(!far.is_empty(), "the far nodes keep BCs");
        assert!(far.iter().all(|v| (v.abs() - 1.0).abs() < 1e-12), "each moves by a 1 mm step: {far:?}");

        morph.advance(&mut state, &plan, solved.attempt.coords.clone(), record);
        let report = morph.report(&state, "test");
        assert_eq!(report.best_iteration, 0);
        assert!(report.rejected.as_deref().is_some_and(|r| r.contains("no iteration came closer")), "{:?}", report.rejected);
    });
}

#[test]
fn a_nominal_model_on_the_scan_is_converged_not_rejected() {
    with_morph(0.0, |_, morph| {
        let state = morph.start();
        assert_eq!(morph.nominal.stats, DistanceStats { covered: 121, ..Default::default() });
        assert_eq!(morph.next_iteration(&state), None);
        let report = morph.report(&state, "test");
        assert_eq!(report.stop, twinmorph_morph::report::StopReason::Converged);
        assert!(report.rejected.is_none());
    });
}

/// The rows next to a perimeter are left to its vector BCs; once those are dropped as
/// suspects, nothing else would move the rows (a coarse plate cropped by a third of an element
/// stagnated 3.9 mm off the scan): they take normal BCs.
#[test]
fn without_the_perimeter_vectors_the_rows_next_to_the_perimeter_take_bcs() {
    use twinmorph_morph::boundary::NodeRole;
    with_morph(2.0, |problem, morph| {
        let mut state = morph.start();
        let geometry = twinmorph_morph::step::Geometry::of(&state.coords, &problem.faces);
        let plan = morph.plan(&state, &geometry, &morph.nominal);
        assert!(plan.boundary.roles.contains(&NodeRole::FilteredRows));
        state.suspects.perimeters = true;
        let redo = morph.plan(&state, &geometry, &morph.nominal);
        assert!(!redo.boundary.roles.contains(&NodeRole::FilteredRows), "rows removed without perimeter vectors");
    });
}
