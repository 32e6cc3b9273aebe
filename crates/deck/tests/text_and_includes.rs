//! The text layer: indented keyword lines, the round trip as a pure text operation, data-only
//! includes spliced into the open block, includes that are not decks, and include confinement.

use std::path::{Path, PathBuf};
use twinmorph_deck::syntax::LineKind;
use twinmorph_deck::{Deck, ErrorKind, LoadedDeck, ParseOptions, Scope};

fn parse(text: &str) -> Deck {
    Deck::parse_bytes(Path::new("t.inp"), text.as_bytes(), &ParseOptions::default()).unwrap()
}

fn load(text: &str) -> Result<LoadedDeck, twinmorph_deck::DeckError> {
    LoadedDeck::from_bytes(Path::new("t.inp"), text.as_bytes(), &ParseOptions::default())
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(d) = p.parent() {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p
}

const TRI: &str = "*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n*ELEMENT, TYPE=S3, ELSET=E\n1, 1, 2, 3\n";

#[test]
fn every_statement_knows_whether_it_stands_in_a_part_a_step_or_the_model() {
    let text = "*HEADING\n*PART, NAME=P\n*NODE\n1, 0., 0., 0.\n*END PART\n*MATERIAL, NAME=M\n*ASSEMBLY, NAME=A\n\
                *INSTANCE, NAME=I, PART=P\n*END INSTANCE\n*TIE, NAME=T\n*END ASSEMBLY\n*STEP\n*STATIC\n*END STEP\n*ELASTIC\n";
    let deck = parse(text);
    let scopes: Vec<(String, Scope)> =
        deck.scoped_statements().into_iter().map(|(st, scope)| (deck.block(st).keyword.name.clone(), scope)).collect();
    let (top, part, step) = (Scope::TopLevel, Scope::InPart, Scope::InStep);
    let want = [
        ("HEADING", top),
        ("PART", part),
        ("NODE", part),
        ("ENDPART", part),
        ("MATERIAL", top),
        ("ASSEMBLY", part),
        ("INSTANCE", part),
        ("ENDINSTANCE", part),
        ("TIE", part),
        ("ENDASSEMBLY", part),
        ("STEP", step),
        ("STATIC", step),
        ("ENDSTEP", step),
        ("ELASTIC", top),
    ];
    assert_eq!(scopes, want.map(|(n, s)| (n.to_string(), s)));
}

#[test]
fn keyword_lines_indented_with_blanks_or_tabs_are_keywords() {
    let steps = "*STEP\n*STATIC\n    *END STEP\n".repeat(3);
    let text = format!(
        "{TRI}*NSET, NSET=FIX\n1, 2\n *BOUNDARY\nFIX, 1, 6\n*MATERIAL, NAME=M\n\t*ELASTIC\n210000., 0.3\n   ** still a comment\n{steps}"
    );
    let d = load(&text).unwrap();
    assert_eq!(d.model.steps.len(), 3);
    assert!(d.model.steps.iter().all(|s| s.keywords == ["STATIC"]), "{:?}", d.model.steps);
    assert_eq!(d.flat.nsets["FIX"], vec![1, 2], "` *BOUNDARY` is not data of the NSET");
    assert!(d.model.keyword_counts.contains_key("BOUNDARY"));
    assert_eq!(d.flat.materials[0].elastic, Some((210000.0, 0.3)));
    let f = &d.deck.files[0];
    let kind = |prefix: &str| f.lines.iter().find(|l| l.as_str().starts_with(prefix)).unwrap().kind;
    assert_eq!(kind("   **"), LineKind::Comment);
    assert_eq!(kind("\t*ELASTIC"), LineKind::Keyword);
    assert_eq!(d.write_files()[0].1, text.as_bytes(), "the round trip keeps the indentation");
}

#[test]
fn round_trip_is_a_text_operation_without_model_checks() {
    let decks = [
        "*NODE\n0, 0., 0., 0.\n",                                             // node id 0
        "*NODE\n1, 0., 0., 0.\n*ELEMENT, TYPE=S3\n1, 1, 2, 3\n",              // undefined nodes
        "*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n*ELEMENT, TYPE=B32\n1, 1, 2\n", // B32 with 2 nodes
        "*ELSET, ELSET=E\n1, 2\n*BOUNDARY\nE, 1\n",                           // fragment, no nodes
        "*RESTART, READ, STEP=1\n*STEP\n*STATIC\n*END STEP\n",                // restart, no *NODE
    ];
    let dir = tempfile::tempdir().unwrap();
    for text in decks {
        assert!(load(text).is_err(), "the model view refuses {text:?}");
        assert_eq!(parse(text).write_files()[0].1, text.as_bytes());
        let p = write(dir.path(), "in/m.inp", text);
        let deck = Deck::load(&p, &ParseOptions::default()).unwrap();
        let (placed, skipped) = deck.files_for_output(&dir.path().join("out/m.inp"));
        assert!(skipped.is_empty());
        assert_eq!(placed, vec![(dir.path().join("out/m.inp"), text.as_bytes().to_vec())]);
    }
}

#[test]
fn data_only_includes_continue_the_open_block() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "nodes.inp", "1, 0., 0., 0.\n2, 1., 0., 0.\n");
    write(dir.path(), "elems.inp", "** connectivity\n1, 1, 2, 3\n");
    write(dir.path(), "set.inp", "1, 3\n");
    write(dir.path(), "bc.inp", "A, 1, 6\n");
    let root = write(
        dir.path(),
        "m.inp",
        "*NODE\n*INCLUDE, INPUT=nodes.inp\n3, 1., 1., 0.\n*ELEMENT, TYPE=S3, ELSET=E\n*INCLUDE, INPUT=elems.inp\n\
         *NSET, NSET=A\n*INCLUDE, INPUT=set.inp\n*STEP\n*STATIC\n*BOUNDARY\n*INCLUDE, INPUT=bc.inp\n*END STEP\n",
    );
    let mut d = LoadedDeck::load(&root, &ParseOptions::default()).unwrap();
    assert_eq!(d.node_ids(), vec![1, 2, 3]);
    assert_eq!(d.flat.elements[0].nodes, vec![1, 2, 3]);
    assert_eq!(d.flat.nsets["A"], vec![1, 3]);
    assert!(d.warnings().is_empty(), "{:?}", d.warnings());
    d.set_coordinates(&[(2, [1.0, 0.0, 0.5])]).unwrap();
    let files = d.write_files();
    assert_eq!(files[1].1, b"1, 0., 0., 0.\n2, 1., 0., 0.5\n", "the edit lands in the included file");
    assert!(d.flat_model_deck().0.contains("*NODE\n** (included from "));
    assert!(d.flattened_deck().0.ends_with("*STEP\n*STATIC\n*BOUNDARY\nA, 1, 6\n*END STEP\n"), "{}", d.flattened_deck().0);
}

/// A text file that is not a deck, like /etc/passwd (written here, outside the model directory).
const PASSWD: &str = "root:x:0:0:root:/root:/bin/bash\n\
daemon:x:1:1:daemon,,,a gecos field that is very long indeed and goes on and on:/usr/sbin:/usr/sbin/nologin\n\
bin:x:2:2:bin:/bin:/usr/sbin/nologin\n";

fn with_passwd(root_text: &str) -> Result<LoadedDeck, twinmorph_deck::DeckError> {
    let outer = tempfile::tempdir().unwrap();
    let passwd = write(outer.path(), "passwd", PASSWD);
    let text = root_text.replace("PASSWD", &passwd.display().to_string());
    let root = write(outer.path(), "model/m.inp", &text);
    let allow = ParseOptions { allow_include_outside: true, ..Default::default() };
    assert_eq!(Deck::load(&root, &allow).unwrap().write_files()[1].1, PASSWD.as_bytes(), "the text view still follows it");
    LoadedDeck::load(&root, &allow)
}

#[test]
fn an_include_that_is_not_deck_text_is_one_error_at_its_first_line() {
    for (root, what) in [
        (format!("*INCLUDE, INPUT=PASSWD\n{TRI}"), "outside any keyword block"),
        (format!("{TRI}*INCLUDE, INPUT=PASSWD\n"), "is not an integer id (element)"),
        (format!("{TRI}*NSET, NSET=S\n*INCLUDE, INPUT=PASSWD\n"), "is not an integer id"),
        (format!("*NODE\n*INCLUDE, INPUT=PASSWD\n{}", &TRI[6..]), "is not an integer id"),
        (format!("{TRI}*MATERIAL, NAME=M\n*INCLUDE, INPUT=PASSWD\n"), "outside any keyword block"),
    ] {
        let e = with_passwd(&root).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("passwd:1: ") && msg.contains(what), "{msg}");
        assert!(msg.contains("root:x:0:0"), "{msg}");
    }
}

#[test]
fn long_non_deck_lines_are_quoted_short() {
    let dir = tempfile::tempdir().unwrap();
    let long = "x".repeat(200);
    write(dir.path(), "junk.inp", &format!("{long}\n{long}\n"));
    let root = write(dir.path(), "m.inp", &format!("*INCLUDE, INPUT=junk.inp\n{TRI}"));
    let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::NotDeckText { ref line } if line.chars().count() <= 61), "{e}");
    assert!(e.to_string().contains("junk.inp:1:"), "{e}");
    // The syntax view reports it as one warning, not one per line.
    let d = Deck::load(&root, &ParseOptions::default()).unwrap();
    assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
    // A long field where a number is expected is quoted short too.
    let root = write(dir.path(), "n.inp", "*NODE\n*INCLUDE, INPUT=junk.inp\n");
    let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::BadInteger { ref field, .. } if field.chars().count() <= 61), "{e}");
    assert!(!e.to_string().contains(&"x".repeat(61)), "{e}");
}

#[test]
fn outside_paths_get_one_answer_whether_or_not_they_exist() {
    let outer = tempfile::tempdir().unwrap();
    let model = outer.path().join("model");
    write(outer.path(), "exists.inp", "*NSET, NSET=X\n1\n");
    write(&model, "sub/inside.inp", "*NSET, NSET=Y\n1\n");
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(outer.path(), model.join("up")).unwrap();
        std::os::unix::fs::symlink(outer.path().join("missing.inp"), model.join("dangling.inp")).unwrap();
    }
    let try_include = |spec: &str| {
        let root = write(&model, "m.inp", &format!("{TRI}*INCLUDE, INPUT={spec}\n"));
        LoadedDeck::load(&root, &ParseOptions::default()).map(|_| ()).unwrap_err()
    };
    let mut specs = vec!["../exists.inp", "../missing.inp", "sub/../../exists.inp", "../../../../../../../../etc/passwd"];
    if cfg!(unix) {
        specs.extend(["up/exists.inp", "up/missing.inp", "up/nodir/missing.inp", "dangling.inp"]);
    }
    for spec in specs {
        let e = try_include(spec);
        assert!(matches!(e.kind, ErrorKind::IncludeOutsideRoot { .. }), "{spec}: {e}");
        assert!(!e.to_string().contains("not found"), "{spec}: {e}");
    }
    // Inside paths are still told apart.
    assert!(matches!(try_include("sub/missing.inp").kind, ErrorKind::IncludeMissing { .. }));
    let root = write(&model, "m.inp", &format!("{TRI}*INCLUDE, INPUT=sub/x/../inside.inp\n"));
    assert!(matches!(LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err().kind, ErrorKind::IncludeMissing { .. }));
    let root = write(&model, "m.inp", &format!("{TRI}*INCLUDE, INPUT=sub/./inside.inp\n"));
    assert_eq!(LoadedDeck::load(&root, &ParseOptions::default()).unwrap().flat.nsets["Y"], vec![1]);
}
