//! `*COUPLING` with `*KINEMATIC`/`*DISTRIBUTING`, `*RIGID BODY` (Abaqus and ccx forms),
//! `*KINEMATIC COUPLING`, `*SPRING` and `*CONNECTOR SECTION` read onto global ids.

use std::path::Path;
use twinmorph_deck::model::{CouplingKind, SectionKind};
use twinmorph_deck::{LoadedDeck, ParseOptions};

const DECK: &str = "*NODE, NSET=NALL\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n4, 0., 1., 0.\n9, 2., 0.5, 0.\n8, 3., 0.5, 0.\n\
*ELEMENT, TYPE=S4R, ELSET=PLATE\n1, 1, 2, 3, 4\n*ELEMENT, TYPE=SPRING2, ELSET=SP\n5, 9, 8\n*ELEMENT, TYPE=CONN3D2, ELSET=CN\n6, 3, 8\n\
*NSET, NSET=EDGE\n2, 3\n*NSET, NSET=REF\n9\n*SURFACE, NAME=S, TYPE=NODE\nEDGE\n\
*COUPLING, CONSTRAINT NAME=C1, REF NODE=REF, SURFACE=S\n*KINEMATIC\n1, 3\n5\n\
*COUPLING, CONSTRAINT NAME=C2, REF NODE=9, SURFACE=S\n*DISTRIBUTING\n\
*RIGID BODY, REF NODE=8, PIN NSET=EDGE, TIE NSET=REF\n*RIGID BODY, NSET=EDGE, REF NODE=9, ROT NODE=8\n\
*KINEMATIC COUPLING, REF NODE=9\n1, 1, 3\n\
*SPRING, ELSET=SP\n1, 2\n250.\n*CONNECTOR SECTION, ELSET=CN\nJoin, Align\n\
*MATERIAL, NAME=M\n*ELASTIC\n1., 0.3\n*SHELL SECTION, ELSET=PLATE, MATERIAL=M\n1.\n*MPC\nPIN, REF, 4\n";

#[test]
fn couplings_rigid_bodies_springs_and_connectors_resolve_to_global_nodes() {
    let d = LoadedDeck::from_bytes(Path::new("c.inp"), DECK.as_bytes(), &ParseOptions::default()).unwrap();
    let c = &d.flat.couplings;
    assert_eq!(c.len(), 5, "{c:#?}");
    assert_eq!(
        (c[0].kind, c[0].reference, c[0].nodes.as_slice(), c[0].dofs.as_slice()),
        (CouplingKind::Kinematic, Some(9), &[2, 3][..], &[1, 2, 3, 5][..])
    );
    assert!(c[0].node_surface && c[0].name == "C1");
    assert_eq!((c[1].kind, c[1].dofs.len()), (CouplingKind::Distributing, 6));
    assert_eq!(
        (c[2].kind, c[2].reference, c[2].pinned.as_slice(), c[2].nodes.as_slice()),
        (CouplingKind::RigidBody, Some(8), &[2, 3][..], &[9][..])
    );
    assert_eq!((c[3].rotation_node, c[3].nodes.as_slice()), (Some(8), &[2, 3][..]));
    assert_eq!((c[4].reference, c[4].nodes.as_slice(), c[4].dofs.as_slice()), (Some(9), &[1][..], &[1, 2, 3][..]));
    assert!(c.iter().all(|c| c.unresolved.is_empty()));
    let kinds: Vec<&SectionKind> = d.flat.sections.iter().map(|s| &s.kind).collect();
    assert!(kinds.contains(&&SectionKind::Spring { dofs: vec![1, 2], stiffness: 250.0 }));
    assert!(kinds.contains(&&SectionKind::Connector { types: vec!["JOIN".into(), "ALIGN".into()] }));
    // an *MPC may name one-node sets
    assert_eq!(d.flat.mpcs, vec![("PIN".to_string(), vec![9, 4])]);
    // nothing here is left unmodelled, and the text round-trips
    assert!(d.model.unmodelled.keys().all(|k| !k.contains("COUPLING") && k != "RIGIDBODY" && k != "SPRING"), "{:?}", d.model.unmodelled);
    assert_eq!(d.write_files()[0].1, DECK.as_bytes());
}

#[test]
fn an_undefined_reference_or_a_stray_option_is_said_plainly() {
    let bad = DECK.replace("REF NODE=REF, SURFACE=S\n*KINEMATIC", "REF NODE=NOSUCH, SURFACE=S\n*KINEMATIC");
    let d = LoadedDeck::from_bytes(Path::new("c.inp"), bad.as_bytes(), &ParseOptions::default()).unwrap();
    assert_eq!(d.flat.couplings[0].unresolved, vec!["REF NODE NOSUCH is not a node set of one node".to_string()]);
    let stray = DECK.replace("*DISTRIBUTING\n", "*MATERIAL, NAME=X\n*DISTRIBUTING\n");
    let e = LoadedDeck::from_bytes(Path::new("c.inp"), stray.as_bytes(), &ParseOptions::default()).unwrap_err();
    assert!(e.to_string().contains("c.inp:") && e.to_string().contains("must follow a *COUPLING"), "{e}");
}

/// A part deck: its rigid body and kinematic coupling (in the assembly) are written into the
/// flat deck an external solver runs, on global ids, in the forms ccx reads.
#[test]
fn the_flat_deck_of_a_part_deck_carries_its_rigid_bodies_and_couplings() {
    let deck = "*Part, name=P\n*Node\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n4, 0., 1., 0.\n\
*Element, type=S4R\n1, 1, 2, 3, 4\n*Nset, nset=EDGE\n2, 3\n*Elset, elset=ALL\n1\n\
*Shell Section, elset=ALL, material=M\n1.\n*End Part\n*Assembly, name=A\n*Instance, name=P-1, part=P\n*End Instance\n\
*Node\n1, 2., 0.5, 0.\n*Nset, nset=RP\n1\n*Nset, nset=E, instance=P-1\n2, 3\n\
*Rigid Body, ref node=RP, tie nset=E\n*Surface, type=NODE, name=S\nE\n\
*Coupling, constraint name=C, ref node=RP, surface=S\n*Kinematic\n1, 2\n*End Assembly\n\
*Material, name=M\n*Elastic\n1., 0.3\n";
    let d = LoadedDeck::from_bytes(Path::new("p.inp"), deck.as_bytes(), &ParseOptions::default()).unwrap();
    let reference = d.flat.couplings[0].reference.unwrap();
    assert_eq!(d.flat.couplings[0].nodes, vec![2, 3]);
    let (text, omitted) = d.flat_model_deck();
    assert!(omitted.iter().all(|o| !o.contains("RIGID") && !o.contains("COUPLING")), "{omitted:?}");
    assert!(text.contains(&format!("*RIGID BODY, NSET=TWINMORPH_COUPLED_0, REF NODE={reference}\n")), "{text}");
    assert!(
        text.contains(&format!(
            "*COUPLING, CONSTRAINT NAME=TWINMORPH_C1, REF NODE={reference}, SURFACE=TWINMORPH_COUPLED_1\n*KINEMATIC\n1, 2\n"
        )),
        "{text}"
    );
    assert!(text.contains("*NSET, NSET=TWINMORPH_COUPLED_1\n2, 3\n"), "{text}");
    // read for Abaqus, the rigid body's node set is a TIE NSET
    let abaqus = ParseOptions { dialect: twinmorph_deck::Dialect::Abaqus, ..ParseOptions::default() };
    let d = LoadedDeck::from_bytes(Path::new("p.inp"), deck.as_bytes(), &abaqus).unwrap();
    assert!(d.flat_model_deck().0.contains(&format!("*RIGID BODY, TIE NSET=TWINMORPH_COUPLED_0, REF NODE={reference}\n")));
}

#[test]
fn a_rigid_body_that_names_no_node_is_left_out_with_a_warning() {
    let deck = DECK.replace("*MATERIAL, NAME=M", "*NSET, NSET=NOTHING\n*RIGID BODY, NSET=NOTHING\n*MATERIAL, NAME=M");
    let d = LoadedDeck::from_bytes(Path::new("c.inp"), deck.as_bytes(), &ParseOptions::default()).unwrap();
    assert_eq!(d.flat.couplings.len(), 5);
    let w: Vec<String> = d.warnings().iter().map(|w| w.to_string()).collect();
    assert!(w.iter().any(|w| w.contains("c.inp:36: *RIGID BODY names no node")), "{w:?}");
}

#[test]
fn distributing_weights_the_morph_does_not_model_are_named() {
    let d = |deck: &str| LoadedDeck::from_bytes(Path::new("c.inp"), deck.as_bytes(), &ParseOptions::default()).unwrap();
    let cubic = d(&DECK.replace("*DISTRIBUTING\n", "*DISTRIBUTING, WEIGHTING METHOD=CUBIC\n"));
    assert_eq!(
        cubic.flat.couplings[1].unresolved,
        vec!["WEIGHTING METHOD=CUBIC is not modelled (members are weighted uniformly)".to_string()]
    );
    assert!(d(&DECK.replace("*DISTRIBUTING\n", "*DISTRIBUTING, WEIGHTING METHOD=UNIFORM\n")).flat.couplings[1].unresolved.is_empty());
    let weighted = d(&DECK.replace("*SURFACE, NAME=S, TYPE=NODE\nEDGE\n", "*SURFACE, NAME=S, TYPE=NODE\n2, 1.\n3, 3.\n"));
    assert!(
        weighted.flat.couplings[1].unresolved[0].contains("surface S gives its members weights of their own"),
        "{:?}",
        weighted.flat.couplings[1]
    );
    // the kinematic coupling on the same surface does not care
    assert!(weighted.flat.couplings[0].unresolved.is_empty());
}
