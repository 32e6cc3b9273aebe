//! Couplings, rigid bodies, `*MPC` PIN, springs and rigid connectors against constraints the
//! solver already honours, and against exact linear identities.
#![allow(clippy::needless_range_loop)]

use twinmorph_builtin::case::{NodeBc, StaticCase};
use twinmorph_builtin::engine::Engine;
use twinmorph_builtin::meshgen::{grid, node, regular, GridSpec};
use twinmorph_solver_api::*;

const NX: usize = 6;
const NY: usize = 4;

/// A 60 × 40 plate clamped at x = 0, and a reference node `at` (appended last).
fn plate_with_reference(at: [f64; 3]) -> (FeModel, GridSpec, u32) {
    let spec = GridSpec { nx: NX, ny: NY, triangles: false, young: 210e3, poisson: 0.3, thickness: 1.0 };
    let mut m = grid(&spec, |u, v| [60.0 * u, 40.0 * v, 0.0], regular);
    m.coords.push(at);
    m.node_ids = (1..=m.coords.len() as i64).collect();
    let r = m.coords.len() as u32 - 1;
    (m, spec, r)
}

fn tip(spec: &GridSpec) -> Vec<u32> {
    (0..=spec.ny).map(|j| node(spec, spec.nx, j)).collect()
}

fn clamped(spec: &GridSpec) -> Vec<(u32, NodeBc)> {
    (0..=spec.ny).map(|j| (node(spec, 0, j), NodeBc { frame: None, fixed: [Some(0.0); 6] })).collect()
}

fn solve(m: &FeModel, bcs: Vec<(u32, NodeBc)>, forces: Vec<(u32, [f64; 6])>) -> Vec<[f64; 6]> {
    Engine::new(1).solve(m, &StaticCase { bcs, forces }).expect("solves").u
}

fn coupling(kind: CouplingKind, reference: u32, nodes: Vec<u32>, dofs: &[u8]) -> Coupling {
    Coupling { kind, reference, nodes, pinned: vec![], dofs: dofs.to_vec(), rigid_body: false, rotation: None, location: "test".into() }
}

fn assert_same(a: &[[f64; 6]], b: &[[f64; 6]], what: &str) {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for (x, y) in a.iter().zip(b) {
        for k in 0..6 {
            assert!((x[k] - y[k]).abs() <= 1e-9 * scale, "{what}: {x:?} vs {y:?}");
        }
    }
}

#[test]
fn a_kinematic_coupling_and_a_rigid_connector_equal_rigid_mpc_links() {
    let (m, spec, r) = plate_with_reference([70.0, 20.0, 5.0]);
    let load = vec![(r, [20.0, -5.0, 10.0, 0.0, 300.0, 0.0])];
    let mut links = m.clone();
    links.mpcs = tip(&spec).into_iter().map(|t| Mpc::Beam { nodes: [r, t] }).collect();
    let reference = solve(&links, clamped(&spec), load.clone());
    assert!(reference[r as usize][2] > 0.1);
    let mut coupled = m.clone();
    coupled.couplings = vec![coupling(CouplingKind::Kinematic, r, tip(&spec), &[1, 2, 3, 4, 5, 6])];
    assert_same(&solve(&coupled, clamped(&spec), load.clone()), &reference, "kinematic coupling");
    let mut connected = m.clone();
    connected.properties.push(Property::Connector { types: vec!["BEAM".into()], elset: "C".into() });
    let p = connected.properties.len() as u32 - 1;
    for (k, t) in tip(&spec).into_iter().enumerate() {
        let e = Element {
            id: 900 + k as i64,
            type_name: "CONN3D2".into(),
            family: ElementFamily::Connector,
            nodes: vec![r, t],
            property: Some(p),
        };
        connected.elements.push(e);
    }
    assert_same(&solve(&connected, clamped(&spec), load), &reference, "BEAM connectors");
}

#[test]
fn a_distributing_coupling_spreads_a_centred_force_evenly_and_follows_a_rigid_motion() {
    let centre = [60.0, 20.0, 0.0];
    let (m, spec, r) = plate_with_reference(centre);
    let members = tip(&spec);
    let mut coupled = m.clone();
    coupled.couplings = vec![coupling(CouplingKind::Distributing, r, members.clone(), &[1, 2, 3])];
    let f = [3.0, 4.0, 12.0];
    let u = solve(&coupled, clamped(&spec), vec![(r, [f[0], f[1], f[2], 0.0, 0.0, 0.0])]);
    let share = |v: f64| v / members.len() as f64;
    let spread: Vec<(u32, [f64; 6])> = members.iter().map(|&t| (t, [share(f[0]), share(f[1]), share(f[2]), 0.0, 0.0, 0.0])).collect();
    let v = solve(&m, clamped(&spec), spread);
    assert_same(&u[..m.coords.len() - 1], &v[..m.coords.len() - 1], "distributed force");
    // members held in a rigid motion (a, θ): an off-centre reference takes a + θ × (x_ref − c)
    let (mut m2, spec2, r2) = plate_with_reference([75.0, 30.0, 4.0]);
    let nodes: Vec<u32> = (0..=NY).flat_map(|j| [node(&spec2, NX - 1, j), node(&spec2, NX, j)]).collect();
    m2.couplings = vec![coupling(CouplingKind::Distributing, r2, nodes.clone(), &[1, 2, 3, 4, 5, 6])];
    let (a, th) = ([0.01, -0.02, 0.03], [1e-4, 2e-4, -3e-4]);
    let mut c = [0.0; 3];
    for &n in &nodes {
        (0..3).for_each(|k| c[k] += m2.coords[n as usize][k] / nodes.len() as f64);
    }
    let cross = |p: [f64; 3], q: [f64; 3]| [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]];
    let motion = |x: [f64; 3]| {
        let w = cross(th, [x[0] - c[0], x[1] - c[1], x[2] - c[2]]);
        [a[0] + w[0], a[1] + w[1], a[2] + w[2]]
    };
    let bcs: Vec<(u32, NodeBc)> =
        (0..m2.coords.len() as u32 - 1).map(|n| (n, NodeBc::translation(motion(m2.coords[n as usize])))).collect();
    let u = solve(&m2, bcs, vec![]);
    let want = motion(m2.coords[r2 as usize]);
    for k in 0..3 {
        assert!((u[r2 as usize][k] - want[k]).abs() < 1e-12, "{:?} vs {want:?}", u[r2 as usize]);
        assert!((u[r2 as usize][3 + k] - th[k]).abs() < 1e-12);
    }
}

#[test]
fn an_unloaded_reference_on_collinear_members_coupled_in_translation_solves() {
    // the reference may turn about the members' line unseen: held still, nothing else moves
    let (m, spec, r) = plate_with_reference([70.0, 20.0, 0.0]);
    let mut pinned = m.clone();
    pinned.couplings =
        vec![Coupling { pinned: tip(&spec), nodes: vec![], ..coupling(CouplingKind::Kinematic, r, vec![], &[1, 2, 3, 4, 5, 6]) }];
    let load = vec![(node(&spec, NX, NY), [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])];
    let u = solve(&pinned, clamped(&spec), load);
    // the pinned edge moves as a rigid line; the reference follows its translation
    assert!(u[node(&spec, NX, NY) as usize][2] > 0.0);
    assert!(u[r as usize][2].is_finite() && u[r as usize][2] > 0.0);
}

#[test]
fn a_ground_spring_adds_its_stiffness_and_pin_links_share_translations() {
    let (mut m, spec, _) = plate_with_reference([100.0, 100.0, 100.0]);
    m.coords.pop();
    m.node_ids.pop();
    let corner = node(&spec, NX, NY);
    let p = 2.0;
    let free = solve(&m, clamped(&spec), vec![(corner, [0.0, 0.0, p, 0.0, 0.0, 0.0])])[corner as usize][2];
    let k_plate = p / free;
    let k = 0.7 * k_plate;
    let mut sprung = m.clone();
    sprung.properties.push(Property::Spring { dofs: vec![3], stiffness: k, elset: "S".into() });
    let prop = Some(sprung.properties.len() as u32 - 1);
    sprung.elements.push(Element {
        id: 999,
        type_name: "SPRING1".into(),
        family: ElementFamily::Spring,
        nodes: vec![corner],
        property: prop,
    });
    let w = solve(&sprung, clamped(&spec), vec![(corner, [0.0, 0.0, p, 0.0, 0.0, 0.0])])[corner as usize][2];
    assert!((w - p / (k_plate + k)).abs() < 1e-9 * w, "{w} vs {}", p / (k_plate + k));
    // PIN between the tip nodes and coincident copies: the copies carry the same translations
    let mut pinned = m.clone();
    let tips = tip(&spec);
    for &t in &tips {
        pinned.coords.push(pinned.coords[t as usize]);
        pinned.node_ids.push(pinned.node_ids.len() as i64 + 1);
        pinned.mpcs.push(Mpc::Pin { nodes: [t, pinned.coords.len() as u32 - 1] });
    }
    let u = solve(&pinned, clamped(&spec), vec![(corner, [0.0, 0.0, p, 0.0, 0.0, 0.0])]);
    for (k, &t) in tips.iter().enumerate() {
        let copy = m.coords.len() + k;
        assert_eq!(u[copy][..3], u[t as usize][..3]);
    }
}
