//! Flattening and editing across scopes: rotated instances, sets inside sets, Abaqus keyword
//! continuation, the flat deck of an include-based deck.

use std::path::Path;
use twinmorph_deck::{Dialect, LoadedDeck, ParseOptions};

fn from(text: &str, dialect: Dialect) -> LoadedDeck {
    LoadedDeck::from_bytes(Path::new("t.inp"), text.as_bytes(), &ParseOptions { dialect, ..Default::default() }).unwrap()
}

const PARTS: &str = "*Part, name=P\n*Node\n1, 1., 0., 0.\n2, 2., 0., 0.\n3, 2., 1., 0.\n*Element, type=S3\n1, 1, 2, 3\n\
*Nset, nset=EDGE\n1, 2\n*Nset, nset=ALL\nEDGE, 3\n*Elset, elset=E\n1\n*Shell Section, elset=E, material=M\n2.\n*End Part\n\
*Assembly, name=A\n*Instance, name=I1, part=P\n 0., 0., 5.\n 0., 0., 0., 0., 0., 1., 90.\n*End Instance\n\
*Node\n1, 9., 9., 9.\n*Nset, nset=FIX, instance=I1\n3\n*End Assembly\n*Material, name=M\n*Elastic\n1000., 0.25\n";

#[test]
fn rotated_instance_flattens_and_edits_through_the_inverse() {
    let mut d = from(PARTS, Dialect::Abaqus);
    // Translation (0,0,5) then 90 degrees about z: (1,0,0) -> (0,1,5), (2,1,0) -> (-1,2,5).
    let g = |d: &LoadedDeck, id: i64| d.flat.nodes[d.flat.node_index[&id]].xyz;
    let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12);
    assert!(close(g(&d, 1), [0.0, 1.0, 5.0]), "{:?}", g(&d, 1));
    assert!(close(g(&d, 3), [-1.0, 2.0, 5.0]), "{:?}", g(&d, 3));
    // Assembly-level node 1 comes after the instance's ids (largest local id 3).
    assert_eq!(g(&d, 4), [9.0, 9.0, 9.0]);
    assert_eq!(d.flat.nsets["I1.ALL"], vec![1, 2, 3]);
    assert_eq!(d.flat.nsets["A.I1.EDGE"], vec![1, 2]);
    assert_eq!(d.flat.nsets["FIX"], vec![3]);
    assert_eq!(d.flat.sections[0].elset, "I1.E");
    d.set_coordinates(&[(1, [0.0, 1.5, 6.0]), (4, [9.0, 9.0, 10.0])]).unwrap();
    let text = String::from_utf8(d.write_files()[0].1.clone()).unwrap();
    let again = from(&text, Dialect::Abaqus);
    assert!(close(g(&again, 1), [0.0, 1.5, 6.0]), "{:?}", g(&again, 1));
    assert_eq!(g(&again, 4), [9.0, 9.0, 10.0]);
    // Part-local: inverse rotation of (0, 1.5, 6) minus translation = (1.5, 0, 1).
    let node1 = text.lines().nth(2).unwrap();
    let f: Vec<f64> = node1.split(',').skip(1).map(|s| s.trim().parse().unwrap()).collect();
    assert!(close([f[0], f[1], f[2]], [1.5, 0.0, 1.0]), "{node1}");
    // The flat deck of a part deck reads back with the same global coordinates and sets.
    let (flat, omitted) = again.flat_model_deck();
    assert!(omitted.is_empty(), "{omitted:?}");
    let re = from(&flat, Dialect::Calculix);
    assert_eq!(re.coords(), again.coords());
    assert_eq!(re.flat.nsets["FIX"], vec![3]);
    assert_eq!(re.flat.materials[0].elastic, Some((1000.0, 0.25)));
    assert_eq!(re.flat.sections[0].elset, "I1.E");
}

#[test]
fn abaqus_keyword_continuation() {
    let text = "*NODE\n1,0,0,0\n2,1,0,0\n3,0,1,0\n*ELEMENT, TYPE=S3,\n   ELSET=SKIN\n1, 1, 2, 3\n";
    let d = from(text, Dialect::Abaqus);
    assert_eq!(d.flat.elsets["SKIN"], vec![1]);
    assert_eq!(d.write_files()[0].1, text.as_bytes());
    // Under ccx rules the second line is data, which the element parser rejects by name.
    let e = LoadedDeck::from_bytes(Path::new("t.inp"), text.as_bytes(), &ParseOptions::default()).unwrap_err();
    assert_eq!(e.to_string(), "t.inp:6: `ELSET=SKIN` is not an integer id (element)");
}

#[test]
fn flat_deck_inlines_includes_and_drops_steps() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("mesh.inp"), "** mesh\n*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.").unwrap();
    std::fs::write(dir.path().join("step.inp"), "*STATIC\n*BOUNDARY\n1, 1, 6\n").unwrap();
    let root = dir.path().join("m.inp");
    std::fs::write(
        &root,
        "*INCLUDE, INPUT=mesh.inp\n*ELEMENT, TYPE=S3\n1, 1, 2, 3\n*STEP\n*INCLUDE, INPUT=step.inp\n*END STEP\n** after\n",
    )
    .unwrap();
    let mut d = LoadedDeck::load(&root, &ParseOptions::default()).unwrap();
    d.set_coordinates(&[(2, [1.0, 0.0, 0.125])]).unwrap();
    let (flat, _) = d.flat_model_deck();
    assert_eq!(
        flat,
        format!("** (included from {})\n** mesh\n*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.125\n3, 1., 1., 0.\n*ELEMENT, TYPE=S3\n1, 1, 2, 3\n** after\n", dir.path().join("mesh.inp").display())
    );
    // Only the mesh file changed on disk-to-be.
    let files = d.write_files();
    assert_eq!(files[1].1, b"** mesh\n*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.125\n3, 1., 1., 0.");
    assert_eq!(files[2].1, b"*STATIC\n*BOUNDARY\n1, 1, 6\n");
}

#[test]
fn shared_part_is_written_flattened_on_request() {
    let text = PARTS.replace("*Assembly, name=A\n", "*Assembly, name=A\n*Instance, name=I0, part=P\n*End Instance\n")
        + "*Step\n*Static\n*Boundary\nFIX, 1, 6\n*End Step\n";
    let mut d = from(&text, Dialect::Abaqus);
    assert_eq!(d.flat.nodes.len(), 7);
    let before = d.write_files();
    assert!(d.set_coordinates(&[(2, [5.0, 5.0, 5.0])]).unwrap_err().to_string().contains("part P is used by 2 instances (I0, I1)"));
    assert_eq!(d.write_files(), before);
    d.set_flat_coordinates(&[(2, [5.0, 5.0, 5.0])]).unwrap();
    let (flat, _) = d.flattened_deck();
    let re = from(&flat, Dialect::Calculix);
    assert_eq!(re.coords(), d.coords());
    assert_eq!(re.flat.nodes[1].xyz, [5.0, 5.0, 5.0]);
    assert_eq!(re.model.steps.len(), 1);
    assert_eq!(re.model.steps[0].keywords, vec!["STATIC", "BOUNDARY"]);
    assert_eq!(re.flat.nsets["FIX"], vec![3 + 3]);
}

#[test]
fn part_deck_flat_deck_lists_what_it_leaves_out() {
    let surfaces = "*Surface, type=NODE, name=S\nFIX\n*Surface, name=TOP\nI1.1, SPOS\n*Surface, name=BAD\nI1.E, SPOS\nNOSUCH, S1\n";
    let text = PARTS.replace("*End Assembly", &format!("{surfaces}*Tie, name=T\nS, S\n*End Assembly"));
    let d = from(&text, Dialect::Abaqus);
    let (flat, omitted) = d.flat_model_deck();
    assert_eq!(omitted.len(), 2, "{omitted:?}");
    // surfaces are written on global ids, unless a member is lost
    assert!(flat.contains("\n*SURFACE, NAME=S, TYPE=NODE\n3\n*SURFACE, NAME=TOP, TYPE=ELEMENT\n1, SPOS\n"), "{flat}");
    assert!(omitted[0].starts_with("*SURFACE BAD: 1 member(s) name no element face of the flat model (at t.inp:"), "{omitted:?}");
    // a tie is written again on global ids, but this one's master is a node surface
    assert!(omitted[1].starts_with("*TIE T without master element faces (at t.inp:"), "{omitted:?}");
    assert!(flat.contains("** Not carried over to the flat deck:\n**   *SURFACE BAD") && flat.contains("\n**   *TIE T"), "{flat}");
}

#[test]
fn empty_fields_are_zero_and_editable() {
    let text = "*NODE\n1, 1.5, , 2.\n2,,1.\n3, 0., 1., 0.\n*ELEMENT, TYPE=S3\n1, 1, 2, 3\n";
    let mut d = from(text, Dialect::Calculix);
    assert_eq!(d.coords()[..2], [[1.5, 0.0, 2.0], [0.0, 1.0, 0.0]]);
    d.set_coordinates(&[(1, [1.5, 0.25, 2.0]), (2, [0.0, 1.0, -3.0])]).unwrap();
    let out = String::from_utf8(d.write_files()[0].1.clone()).unwrap();
    assert_eq!(out, "*NODE\n1, 1.5, 0.25, 2.\n2,,1., -3.\n3, 0., 1., 0.\n*ELEMENT, TYPE=S3\n1, 1, 2, 3\n");
}

#[test]
fn instance_qualified_labels_in_steps_are_written_on_global_ids() {
    let two = PARTS.replace("*Assembly, name=A\n", "*Assembly, name=A\n*Instance, name=I0, part=P\n*End Instance\n");
    let steps =
        "*Step\n*Static\n*Cload\nI1.2, 3, 1.\n i1.3 ,1, 2.\nI1.7, 1, 1.\nI9.1, 2, 1.\nI1.EDGE, 1, 2.\n*Dload\nI1.1, P, 0.5\n*End Step\n";
    let d = from(&(two + steps), Dialect::Abaqus);
    let (flat, omitted) = d.flattened_deck();
    // I0 holds nodes 1–3 and element 1, so I1's node 2 is 5 and its element 1 is 2
    let tail = &flat[flat.find("*Step").unwrap()..];
    assert!(tail.contains("\n5, 3, 1.\n 6 ,1, 2.\nI1.7, 1, 1.\nI9.1, 2, 1.\nI1.EDGE, 1, 2.\n*Dload\n2, P, 0.5\n"), "{tail}");
    assert_eq!(omitted.len(), 2, "{omitted:?}");
    assert!(omitted[0].starts_with("t.inp:") && omitted[0].contains("I1.7 names node 7 of instance I1"), "{omitted:?}");
    assert!(omitted[1].contains("I9.1 names node 1 of instance I9, which the flat model does not hold; left as written"), "{omitted:?}");
}
