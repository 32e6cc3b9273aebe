//! A rigid body whose rotations live on a `ROT NODE` (as ccx writes it): held only when the
//! reference node and the rotation node are both held, and the morph holds both.

use twinmorph_fe::restraint::check_restrained;
use twinmorph_fe::{Coupling, CouplingKind, Element, ElementFamily, FeModel, LinearConstraint, LoadCase, Prescribed};
use twinmorph_morph::restraint::ensure_restrained;

const REFERENCE: u32 = 16;
const ROTATION: u32 = 17;

/// A 3 × 3 S4 plate made rigid by a coupling to a reference node above it; with
/// `rot_node`, the reference's rotations are the translations of a second node.
fn rigid_plate(rot_node: bool) -> FeModel {
    let mut m = FeModel::default();
    for j in 0..4 {
        for i in 0..4 {
            m.node_ids.push(m.coords.len() as i64 + 1);
            m.coords.push([10.0 * i as f64, 10.0 * j as f64, 0.0]);
        }
    }
    for j in 0..3u32 {
        for i in 0..3u32 {
            let a = 4 * j + i;
            m.elements.push(Element {
                id: m.elements.len() as i64 + 1,
                type_name: "S4".into(),
                family: ElementFamily::Shell4,
                nodes: vec![a, a + 1, a + 5, a + 4],
                property: None,
            });
        }
    }
    m.node_ids.extend([100, 101]);
    m.coords.extend([[15.0, 15.0, 5.0], [0.0, 0.0, 0.0]]);
    m.couplings.push(Coupling {
        kind: CouplingKind::Kinematic,
        reference: REFERENCE,
        nodes: (0..16).collect(),
        pinned: Vec::new(),
        dofs: (1..=6).collect(),
        rigid_body: true,
        rotation: rot_node.then_some(ROTATION),
        location: "rigid.inp:7".into(),
    });
    if rot_node {
        m.equations.extend((0..3u8).map(|k| LinearConstraint { terms: vec![(REFERENCE, 4 + k, 1.0), (ROTATION, 1 + k, -1.0)] }));
    }
    m
}

fn held(nodes: &[u32]) -> LoadCase {
    LoadCase { prescribed: nodes.iter().map(|&k| (k, Prescribed::Vector([0.0; 3]))).collect() }
}

#[test]
fn a_rot_node_body_held_at_its_reference_alone_is_free_to_turn() {
    let m = rigid_plate(true);
    let e = check_restrained(&m, &m.coords, &held(&[REFERENCE])).unwrap_err();
    assert!(e.contains("3 rigid-body mode(s) free") && e.contains("rotation"), "{e}");
}

#[test]
fn a_rot_node_body_held_at_reference_and_rotation_node_is_held() {
    let m = rigid_plate(true);
    check_restrained(&m, &m.coords, &held(&[REFERENCE, ROTATION])).unwrap();
    // one rotation node component held is one rotation held: two stay free
    let mut one = held(&[REFERENCE]);
    one.prescribed.push((ROTATION, Prescribed::Normal { normal: [0.0, 0.0, 1.0], value: 0.0 }));
    assert!(check_restrained(&m, &m.coords, &one).is_err());
}

#[test]
fn the_morph_holds_a_rigid_body_at_its_reference_and_its_rotation_node() {
    let m = rigid_plate(true);
    let mut load = LoadCase::default();
    let added = ensure_restrained(&m, &m.coords, &mut load);
    let mut nodes: Vec<u32> = load.prescribed.iter().map(|p| p.0).collect();
    nodes.sort_unstable();
    assert_eq!((added, nodes), (2, vec![REFERENCE, ROTATION]));
    check_restrained(&m, &m.coords, &load).unwrap();
}

#[test]
fn a_rigid_body_without_a_rot_node_is_held_at_its_reference() {
    let m = rigid_plate(false);
    let mut load = LoadCase::default();
    assert_eq!(ensure_restrained(&m, &m.coords, &mut load), 1);
    assert_eq!(load.prescribed.len(), 1);
    assert_eq!(load.prescribed[0].0, REFERENCE);
}
