//! The model view's rules: element records, un-instanced parts, redefined labels, keyword
//! names, node coordinate systems, non-finite reals and element node counts.

use std::path::Path;
use twinmorph_deck::{Deck, DeckError, Dialect, ErrorKind, LoadedDeck, ParseOptions};

fn load(text: &str) -> Result<LoadedDeck, DeckError> {
    LoadedDeck::from_bytes(Path::new("t.inp"), text.as_bytes(), &ParseOptions::default())
}

fn line_of(e: &DeckError) -> usize {
    e.location.as_ref().expect("error has a location").line
}

const NODES: &str = "*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n4, 0., 1., 0.\n";

#[test]
fn user_elements_take_their_node_count_from_user_element() {
    let text = format!(
        "{NODES}*USER ELEMENT, NODES=2, TYPE=U1, PROPERTIES=2, COORDINATES=3\n1, 2, 3\n\
         *ELEMENT, TYPE=U1, ELSET=BEAMS\n1, 1, 2,\n2, 2, 3,\n3, 3, 4,\n*UEL PROPERTY, ELSET=BEAMS\n1., 2.\n"
    );
    let d = load(&text).unwrap();
    let conn: Vec<Vec<i64>> = d.flat.elements.iter().map(|e| e.nodes.clone()).collect();
    assert_eq!(conn, vec![vec![1, 2], vec![2, 3], vec![3, 4]]);
    assert!(d.model.unmodelled.contains_key("USERELEMENT"), "still reported as not modelled");
}

#[test]
fn a_user_element_defined_after_its_elements_still_sets_their_node_count() {
    // As in CalculiX-Examples' Test/BeamSections/u1General.inp.
    let text = format!(
        "{NODES}*ELEMENT, TYPE=U1, ELSET=BEAMS\n1, 1, 2,\n2, 2, 3,\n3, 3, 4,\n\
         *USER ELEMENT, NODES=2, TYPE=U1, PROPERTIES=2, COORDINATES=3\n1, 2, 3\n"
    );
    assert_eq!(load(&text).unwrap().flat.elements.len(), 3);
}

#[test]
fn generation_parameter_errors_and_imported_instances_are_refused_at_the_line() {
    for (text, line, what) in [
        (format!("{NODES}*NSET, NSET=A\n1, 2\n*NCOPY, CHANGE NUMBER=10, OLD SET=A\n"), 8, "*NCOPY (generating nodes or elements) is not supported"),
        ("*PARAMETER\nE = 210000.\nL = sqrt(E)\n*NODE\n1, 0., 0., 0.\n".to_string(), 3, "`sqrt(…)`: functions are not read"),
        ("*PARAMETER\nL = 2.\n*NODE\n1, 0., 0., 0.\n2, <l>, 0., 0.\n".to_string(), 5, "parameter <l> is not defined"),
        ("*Part, name=P\n*Node\n1, 0., 0., 0.\n*End Part\n*Assembly, name=A\n*Instance, name=I, library=OLD\n*End Instance\n*End Assembly\n".to_string(), 6, "LIBRARY="),
    ] {
        let e = load(&text).unwrap_err();
        assert_eq!(line_of(&e), line, "{e}");
        assert!(e.to_string().contains(what), "{e}");
    }
}

#[test]
fn a_trailing_comma_before_a_keyword_or_the_end_ends_the_record() {
    for tail in ["*STEP\n*STATIC\n*END STEP\n", ""] {
        let d = load(&format!("{NODES}*ELEMENT, TYPE=U2\n1, 1, 2,\n{tail}")).unwrap();
        assert_eq!(d.flat.elements[0].nodes, vec![1, 2], "{tail:?}");
        let d = load(&format!("{NODES}*ELEMENT, TYPE=S4R\n1, 1, 2, 3, 4,\n{tail}")).unwrap();
        assert_eq!(d.flat.elements[0].nodes, vec![1, 2, 3, 4], "{tail:?}");
    }
    // A known type that still lacks nodes stays an error.
    let e = load(&format!("{NODES}*ELEMENT, TYPE=S4R\n1, 1, 2,\n*STEP\n*END STEP\n")).unwrap_err();
    assert_eq!(e.kind, ErrorKind::KeywordInContinuation);
}

const NEPER: &str = "*Part, name=tess\n*Node\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 0., 1., 0.\n4, 0., 0., 1.\n\
*Element, type=C3D4, elset=poly1\n1, 1, 2, 3, 4\n*Nset, nset=base\n1, 2, 3\n*End Part\n";

#[test]
fn parts_without_an_assembly_are_read_as_instanced_once() {
    let mut d = load(NEPER).unwrap();
    assert_eq!(d.node_ids(), vec![1, 2, 3, 4]);
    assert_eq!(d.coords()[3], [0.0, 0.0, 1.0]);
    assert_eq!(d.flat.elements[0].nodes, vec![1, 2, 3, 4]);
    assert_eq!(d.flat.elsets["POLY1"], vec![1]);
    assert_eq!(d.flat.nsets["BASE"], vec![1, 2, 3]);
    assert!(d.warnings().is_empty(), "{:?}", d.warnings());
    assert_eq!(d.set_coordinates(&[(4, [0.0, 0.0, 1.5])]).unwrap(), 1);
    let text = String::from_utf8(d.write_files()[0].1.clone()).unwrap();
    assert_eq!(text, NEPER.replace("4, 0., 0., 1.", "4, 0., 0., 1.5"), "the edit lands in the part's *Node line");
    let (flat, _) = d.flat_model_deck();
    assert_eq!(load(&flat).unwrap().coords(), d.coords());
    // Two parts with their own labels make one model; reused labels are an error at the line.
    let two = format!("{NEPER}*Part, name=b\n*Node\n5, 2., 0., 0.\n*End Part\n");
    assert_eq!(load(&two).unwrap().node_ids(), vec![1, 2, 3, 4, 5]);
    let clash = format!("{NEPER}*Part, name=b\n*Node\n5, 2., 0., 0.\n2, 3., 0., 0.\n*End Part\n");
    let e = load(&clash).unwrap_err();
    assert_eq!(line_of(&e), 15);
    assert!(matches!(e.kind, ErrorKind::UninstancedPartLabel { what: "node", id: 2, ref first } if first.line == 4), "{e}");
}

#[test]
fn redefined_labels_warn_naming_both_lines_and_the_last_wins() {
    let text = format!("{NODES}** again\n*NODE\n2, 5., 0., 0.\n*ELEMENT, TYPE=S3\n1, 1, 2, 3\n*ELEMENT, TYPE=S3\n1, 1, 3, 4\n");
    let mut d = load(&text).unwrap();
    assert_eq!(d.node_ids(), vec![1, 2, 3, 4]);
    assert_eq!(d.coords()[1], [5.0, 0.0, 0.0]);
    assert_eq!(d.flat.elements.len(), 1);
    assert_eq!(d.flat.elements[0].nodes, vec![1, 3, 4]);
    let w: Vec<String> = d.warnings().iter().map(|w| w.to_string()).collect();
    assert!(w.iter().any(|w| w.starts_with("t.inp:8: node 2 is defined again (earlier at t.inp:3)")), "{w:?}");
    assert!(w.iter().any(|w| w.starts_with("t.inp:12: element 1 is defined again (earlier at t.inp:10)")), "{w:?}");
    // An edit goes to the line that is read.
    d.set_coordinates(&[(2, [6.0, 0.0, 0.0])]).unwrap();
    let out = String::from_utf8(d.write_files()[0].1.clone()).unwrap();
    assert!(out.contains("\n2, 1., 0., 0.\n") && out.contains("\n2, 6., 0., 0.\n"), "{out}");
}

#[test]
fn an_instance_repeating_its_parts_nodes_warns_and_keeps_one_node() {
    let text = "*Part, name=P\n*Node\n1, 0., 0., 0.\n2, 1., 0., 0.\n*End Part\n*Assembly, name=A\n\
                *Instance, name=I, part=P\n*Node\n2, 1., 0.5, 0.\n*End Instance\n*End Assembly\n";
    let d = LoadedDeck::from_bytes(Path::new("t.inp"), text.as_bytes(), &ParseOptions { dialect: Dialect::Abaqus, ..Default::default() })
        .unwrap();
    assert_eq!(d.node_ids(), vec![1, 2]);
    assert_eq!(d.coords()[1], [1.0, 0.5, 0.0]);
    let w: Vec<String> = d.warnings().iter().map(|w| w.to_string()).collect();
    assert!(w.iter().any(|w| w.starts_with("t.inp:9: node 2 is defined again (earlier at t.inp:4)")), "{w:?}");
}

#[test]
fn keywords_have_a_human_name() {
    let text = format!("{NODES}*ELEMENT, TYPE=C3D4, ELSET=S\n1, 1, 2, 3, 4\n*Solid  Section, elset=S, material=M\n*MATERIAL, NAME=M\n");
    let d = load(&text).unwrap();
    assert_eq!(d.model.keyword_name("SOLIDSECTION"), "SOLID SECTION");
    assert_eq!(d.model.keyword_name("ELEMENT"), "ELEMENT");
    assert_eq!(d.model.keyword_name("NOTINDECK"), "NOTINDECK");
    let deck = Deck::parse_bytes(Path::new("t.inp"), b"*\tnode  print , nset=A\n", &ParseOptions::default()).unwrap();
    assert_eq!(deck.files[0].blocks[0].keyword.display_name(), "NODE PRINT");
}

#[test]
fn nodes_in_cylindrical_or_spherical_axes_are_refused_at_the_line() {
    for sys in ["C", "s"] {
        let e = load(&format!("*NODE, NSET=N\n1, 0., 0., 0.\n*NODE, SYSTEM={sys}\n2, 1., 90., 0.\n")).unwrap_err();
        assert_eq!(line_of(&e), 3);
        assert!(matches!(e.kind, ErrorKind::NodeSystem { .. }), "{e}");
        assert!(e.to_string().contains("not supported"), "{e}");
    }
    assert!(load("*NODE, SYSTEM=R\n1, 0., 0., 0.\n").is_ok());
    let e = load("*SYSTEM\n0., 0., 0., 0., 1., 0.\n*NODE\n1, 1., 0., 0.\n").unwrap_err();
    assert_eq!(line_of(&e), 1);
    assert!(matches!(e.kind, ErrorKind::LocalSystem { ref node_block } if node_block.line == 3), "{e}");
    // *SYSTEM without data lines returns to global axes.
    assert!(load("*SYSTEM\n0., 0., 0., 0., 1., 0.\n*SYSTEM\n*NODE\n1, 1., 0., 0.\n").is_ok());
}

#[test]
fn non_finite_reals_are_refused_in_the_model_view_only() {
    let cases = [
        ("*NODE\n1, 0., 1e400, 0.\n", 2),
        (&format!("{NODES}*ELEMENT, TYPE=S4R, ELSET=P\n1, 1, 2, 3, 4\n*SHELL SECTION, ELSET=P, MATERIAL=M\n-1.5e999\n"), 9),
        (&format!("{NODES}*MATERIAL, NAME=M\n*ELASTIC\n2.1e5, 0.3\n*DENSITY\n7.8D+400\n"), 10),
        ("*NODE\n1, 0., nan, 0.\n", 2),
    ];
    for (text, line) in cases {
        let e = load(text).unwrap_err();
        assert_eq!(line_of(&e), line, "{e}");
        assert!(e.to_string().contains("not a finite number") || e.to_string().contains("not a number"), "{e}");
        assert_eq!(
            Deck::parse_bytes(Path::new("t.inp"), text.as_bytes(), &ParseOptions::default()).unwrap().write_files()[0].1,
            text.as_bytes()
        );
    }
}

#[test]
fn elements_with_more_or_fewer_nodes_than_their_type_are_refused_or_said() {
    for dialect in [Dialect::Calculix, Dialect::Abaqus] {
        let opts = ParseOptions { dialect, ..Default::default() };
        let five = format!("{NODES}5, 2., 0., 0.\n*ELEMENT, TYPE=S4R\n7, 1, 2, 3, 4, 5\n");
        let read = LoadedDeck::from_bytes(Path::new("t.inp"), five.as_bytes(), &opts);
        if dialect == Dialect::Abaqus {
            let e = read.unwrap_err();
            assert_eq!(e.kind, ErrorKind::WrongNodeCount { element: 7, type_name: "S4R".into(), expected: 4, got: 5 });
            assert_eq!(line_of(&e), 8);
        } else {
            // ccx reads the first four nodes: accepted, never silently.
            let d = read.unwrap();
            let w = d.warnings().iter().map(|w| w.to_string()).collect::<Vec<_>>().join("\n");
            assert!(w.contains("t.inp:8") && w.contains("ccx uses the first 4"), "{w}");
        }
        let three = format!("{NODES}*ELEMENT, TYPE=S4R\n7, 1, 2, 3\n");
        let e = LoadedDeck::from_bytes(Path::new("t.inp"), three.as_bytes(), &opts).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::WrongNodeCount { got: 3, expected: 4, .. }), "{e}");
    }
}

#[test]
fn step_data_is_typed_with_the_decks_own_number_rules() {
    use twinmorph_deck::model::steps::{Dofs, NodeRef, StepItem, Totals};
    let text = format!(
        "{NODES}*NSET, NSET=FIX\n1, 4\n*BOUNDARY\nFIX, ENCASTRE\n*TRANSFORM, NSET=FIX\n1., 0., 0., 0., 1., 0.\n\
         *STEP, NLGEOM=YES\n*STATIC\n*BOUNDARY, OP=NEW\n2, 3, , 0.5D-1\nfix, 1, 3\n*CLOAD\n3, 3, -1.5d2\n\
         *NODE PRINT, NSET=FIX, TOTALS=ONLY\nU, RF\n*END STEP\n"
    );
    let d = load(&text).unwrap();
    let m = &d.model;
    assert!(matches!(&m.initial[..], [StepItem::Boundary(b)] if b.records[0].dofs == Dofs::Type("ENCASTRE".into())));
    assert_eq!((m.transforms[0].nset.as_str(), m.transforms[0].b), ("FIX", [0., 1., 0.]));
    let step = &m.steps[0];
    assert!(step.nlgeom);
    let [StepItem::Boundary(b), StepItem::Cload(c), StepItem::NodePrint(p)] = &step.items[..] else { panic!("{:?}", step.items) };
    assert!(b.op_new);
    assert_eq!((&b.records[0].target, &b.records[0].dofs, b.records[0].value), (&NodeRef::Id(2), &Dofs::Range(3, 3), 0.05));
    assert_eq!((&b.records[1].target, &b.records[1].dofs), (&NodeRef::Set("FIX".into()), &Dofs::Range(1, 3)));
    assert_eq!((c.records[0].dof, c.records[0].value), (3, -150.0));
    assert_eq!((p.nset.as_deref(), p.totals, p.vars.clone()), (Some("FIX"), Totals::Only, vec!["U".to_string(), "RF".to_string()]));
    // A block that does not read leaves the deck readable (a morph needs no step data) and
    // is kept for a solver to refuse, with a warning at its line.
    let d = load(&format!("{NODES}*STEP\n*CLOAD\n3, 3, 1e400\n*END STEP\n")).unwrap();
    assert!(matches!(&d.model.steps[0].items[..], [StepItem::Unreadable(e)] if line_of(e) == 8));
    assert!(d.model.warnings.iter().any(|w| w.location.as_ref().is_some_and(|l| l.line == 8)));
}

/// `*NGEN`, `*NFILL` and `*ELGEN` give the mesh that the same grid written out gives: 3 rows
/// of 5 nodes and 2 rows of 4 S4 elements, with the sets they name.
#[test]
fn generated_nodes_and_elements_equal_the_grid_written_out() {
    let generated = "*NODE\n1, 0., 0., 0.\n5, 4., 0., 0.\n*NGEN, NSET=LOW\n1, 5, 1\n*NODE\n21, 0., 2., 1.\n25, 4., 2., 1.\n\
*NGEN, NSET=HIGH\n21, 25\n*NFILL, NSET=ALL\nLOW, HIGH, 2, 10\n*ELEMENT, TYPE=S4\n1, 1, 2, 12, 11\n*ELGEN, ELSET=E\n1, 4, 1, 1, 2, 10, 4\n";
    let mut written = String::from("*NODE\n");
    for (row, y, z) in [(0, 0.0, 0.0), (1, 1.0, 0.5), (2, 2.0, 1.0)] {
        for i in 0..5 {
            written.push_str(&format!("{}, {i}., {y}, {z}\n", 10 * row + i + 1));
        }
    }
    written.push_str("*ELEMENT, TYPE=S4, ELSET=E\n");
    for row in 0..2 {
        for i in 0..4 {
            let a = 10 * row + i + 1;
            written.push_str(&format!("{}, {a}, {}, {}, {}\n", 4 * row + i + 1, a + 1, a + 11, a + 10));
        }
    }
    let mut g = load(generated).unwrap();
    let w = load(&written).unwrap();
    let nodes = |d: &LoadedDeck| {
        let mut v: Vec<(i64, [f64; 3])> = d.flat.nodes.iter().map(|n| (n.id, n.xyz)).collect();
        v.sort_by_key(|n| n.0);
        v
    };
    let elements = |d: &LoadedDeck| {
        let mut v: Vec<(i64, Vec<i64>)> = d.flat.elements.iter().map(|e| (e.id, e.nodes.clone())).collect();
        v.sort();
        v
    };
    assert_eq!(nodes(&g), nodes(&w));
    assert_eq!(elements(&g), elements(&w));
    let mut e = g.flat.elsets["E"].clone();
    e.sort();
    assert_eq!(e, (1..=8).collect::<Vec<i64>>());
    let mut all = g.flat.nsets["ALL"].clone();
    all.sort();
    assert_eq!(all, nodes(&w).iter().map(|n| n.0).collect::<Vec<_>>());
    assert_eq!(g.flat.nsets["LOW"], vec![1, 2, 3, 4, 5]);
    // a written node is edited on its line; a generated one has no line to edit
    g.set_coordinates(&[(5, [4.0, 0.0, 0.25])]).unwrap();
    let e = g.set_coordinates(&[(13, [2.0, 1.0, 0.75])]).unwrap_err();
    assert!(e.to_string().contains("t.inp:12: node 13 is generated (*NGEN/*NFILL)"), "{e}");
    for (bad, line, says) in [
        ("*NODE\n1, 0., 0., 0.\n*NGEN\n1, 5\n", 4, "end node 5 is not defined"),
        ("*NODE\n1, 0., 0., 0.\n5, 1., 0., 0.\n*NGEN\n1, 5, 3\n", 5, "not reached in steps of 3"),
        ("*NODE\n1, 0., 0., 0.\n5, 1., 0., 0.\n*NGEN, LINE=C\n1, 5\n", 4, "LINE=C"),
        ("*NODE\n1, 0., 0., 0.\n*ELGEN\n2, 3\n", 4, "master element 2 is not defined"),
    ] {
        let e = load(bad).unwrap_err();
        assert_eq!(line_of(&e), line, "{e}");
        assert!(e.to_string().contains(says), "{e}");
    }
}

#[test]
fn abaqus_reads_an_abbreviated_generate_and_ccx_does_not() {
    let text = format!("{NODES}*NODE\n5, 2., 0., 0.\n*NSET, NSET=L, GEN\n1, 5, 2\n");
    let abaqus = ParseOptions { dialect: Dialect::Abaqus, ..Default::default() };
    let d = LoadedDeck::from_bytes(Path::new("t.inp"), text.as_bytes(), &abaqus).unwrap();
    assert_eq!(d.flat.nsets["L"], vec![1, 3, 5]);
    // ccx reads GENERATE spelled out only, and so the line as three labels
    let e = load(&text).unwrap();
    assert_eq!(e.flat.nsets["L"], vec![1, 5, 2]);
}
