//! Bad input: every case gives a typed error naming file:line and what is wrong, never a
//! panic; the CLI writes nothing and exits 3.

use std::path::{Path, PathBuf};
use twinmorph::deck::{DeckError, Dialect, ErrorKind, LoadedDeck, ParseOptions};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(d) = p.parent() {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p
}

fn load_err(text: &str) -> DeckError {
    load_err_with(text, &ParseOptions::default())
}

fn load_err_with(text: &str, opts: &ParseOptions) -> DeckError {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "m.inp", text);
    LoadedDeck::load(&p, opts).unwrap_err()
}

fn line_of(e: &DeckError) -> usize {
    e.location.as_ref().expect("error has a location").line
}

const NODES: &str = "*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n4, 0., 1., 0.\n";

#[test]
fn empty_and_comment_only_decks_have_no_nodes() {
    for text in ["", "** only a comment\n**\n", "\n\n", "*HEADING\nno mesh here\n"] {
        let e = load_err(text);
        assert_eq!(e.kind, ErrorKind::NoNodes, "{text:?}");
        assert!(e.to_string().contains("m.inp:") && e.to_string().contains("no nodes"), "{e}");
    }
}

#[test]
fn long_line_is_an_abaqus_error_and_a_ccx_warning() {
    let text = format!("{NODES}*ELEMENT, TYPE=S4R\n1, 1, 2, 3, 4{}\n", " ".repeat(260));
    let e = load_err_with(&text, &ParseOptions { dialect: Dialect::Abaqus, ..Default::default() });
    assert!(matches!(e.kind, ErrorKind::LineTooLong { len: 273, limit: 256 }), "{e}");
    assert_eq!(line_of(&e), 7);
    let dir = tempfile::tempdir().unwrap();
    let d = LoadedDeck::load(&write(dir.path(), "m.inp", &text), &ParseOptions::default()).unwrap();
    assert!(d.warnings().iter().any(|w| w.to_string().contains("m.inp:7: line has 273 characters")));
}

#[test]
fn non_ascii_outside_comments_is_refused() {
    let e = load_err("** Hüeber is fine in a comment\n*NODE\n1, 0., 0., 0.\n2, 1.0, 0., 0.\u{b5}\n");
    assert!(matches!(e.kind, ErrorKind::NonAscii { byte: 0xC2, column: 15 }), "{e}");
    assert_eq!(line_of(&e), 4);
}

#[test]
fn blank_inside_a_number() {
    let e = load_err("*NODE\n1, 0., 0., 0.\n2, 1 2.5, 0., 0.\n");
    assert_eq!(e.kind, ErrorKind::BlankInNumber { field: "1 2.5".into() });
    assert!(e.to_string().starts_with(&format!("{}", e.location.as_ref().unwrap())));
    assert_eq!(line_of(&e), 3);
}

#[test]
fn duplicate_node_warns_citing_both_lines_and_the_last_wins() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "m.inp", "*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n** again\n*NODE\n2, 5., 0., 0.\n");
    let d = LoadedDeck::load(&p, &ParseOptions::default()).unwrap();
    let w = d.model.warnings.iter().find(|w| w.message.contains("node 2 is defined again")).expect("a duplicate warning");
    assert_eq!(w.location.as_ref().unwrap().line, 6);
    assert!(w.message.contains("m.inp:3)"), "{}", w.message);
    let node2 = d.flat.nodes.iter().find(|n| n.id == 2).unwrap();
    assert_eq!(node2.xyz, [5.0, 0.0, 0.0]);
}

#[test]
fn element_with_undefined_node_cites_the_element() {
    let e = load_err(&format!("{NODES}*ELEMENT, TYPE=S4R\n7, 1, 2, 3, 99\n"));
    assert_eq!(e.kind, ErrorKind::UndefinedNode { element: 7, node: 99 });
    assert_eq!(line_of(&e), 7);
}

#[test]
fn wrong_node_count() {
    let e = load_err(&format!("{NODES}*ELEMENT, TYPE=S4R\n7, 1, 2, 3\n"));
    assert_eq!(e.kind, ErrorKind::WrongNodeCount { element: 7, type_name: "S4R".into(), expected: 4, got: 3 });
    let abq = ParseOptions { dialect: Dialect::Abaqus, ..Default::default() };
    let e = load_err_with(&format!("{NODES}*ELEMENT, TYPE=S3\n7, 1, 2, 3, 4\n"), &abq);
    assert!(matches!(e.kind, ErrorKind::WrongNodeCount { got: 4, expected: 3, .. }), "{e}");
}

#[test]
fn node_ids_out_of_range() {
    for (id, text) in [(0, "0"), (-4, "-4"), (2147483648, "2147483648")] {
        let e = load_err(&format!("*NODE\n{text}, 0., 0., 0.\n"));
        assert_eq!(e.kind, ErrorKind::IdOutOfRange { what: "node", id }, "{e}");
        assert_eq!(line_of(&e), 2);
    }
}

#[test]
fn generate_step_zero_and_huge_ranges_are_rejected_before_allocating() {
    let e = load_err(&format!("{NODES}*NSET, NSET=A, GENERATE\n1, 4, 0\n"));
    assert_eq!(e.kind, ErrorKind::GenerateStep { step: 0 });
    assert_eq!(line_of(&e), 7);
    let t = std::time::Instant::now();
    let e = load_err(&format!("{NODES}*ELSET, ELSET=A, GENERATE\n1, 2000000000, 1\n"));
    assert!(matches!(e.kind, ErrorKind::GenerateTooLarge { count: 2000000000, .. }), "{e}");
    assert!(t.elapsed().as_secs_f64() < 1.0);
}

#[test]
fn eof_or_keyword_inside_a_continued_record() {
    let e = load_err(&format!("{NODES}*ELEMENT, TYPE=S4R\n1, 1, 2,\n"));
    assert_eq!(e.kind, ErrorKind::EofInContinuation);
    assert_eq!(line_of(&e), 7);
    let e = load_err(&format!("{NODES}*ELEMENT, TYPE=S4R\n1, 1, 2,\n*STEP\n*END STEP\n"));
    assert_eq!(e.kind, ErrorKind::KeywordInContinuation);
    let abq = ParseOptions { dialect: Dialect::Abaqus, ..Default::default() };
    let e = load_err_with(&format!("{NODES}*NSET, NSET=A,\n"), &abq);
    assert_eq!(e.kind, ErrorKind::EofInContinuation);
}

#[test]
fn include_cycle_lists_the_chain() {
    let dir = tempfile::tempdir().unwrap();
    let root = write(dir.path(), "a.inp", &format!("{NODES}*INCLUDE, INPUT=sub/b.inp\n"));
    write(dir.path(), "sub/b.inp", "*INCLUDE, INPUT=c.inp\n");
    write(dir.path(), "sub/c.inp", "*INCLUDE, INPUT=../a.inp\n");
    let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
    let ErrorKind::IncludeCycle { chain } = &e.kind else { panic!("{e}") };
    let names: Vec<String> = chain.iter().map(|p| p.file_name().unwrap().to_string_lossy().into()).collect();
    assert_eq!(names, ["a.inp", "b.inp", "c.inp", "a.inp"]);
    assert!(e.to_string().contains("c.inp:1: *INCLUDE cycle: "), "{e}");
}

#[test]
fn include_depth_is_limited() {
    let dir = tempfile::tempdir().unwrap();
    let root = write(dir.path(), "d0.inp", &format!("{NODES}*INCLUDE, INPUT=d1.inp\n"));
    for k in 1..30 {
        write(dir.path(), &format!("d{k}.inp"), &format!("*INCLUDE, INPUT=d{}.inp\n", k + 1));
    }
    write(dir.path(), "d30.inp", "** end\n");
    let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
    assert_eq!(e.kind, ErrorKind::IncludeTooDeep { limit: 16 });
    let deep = ParseOptions { max_include_depth: 40, ..Default::default() };
    assert_eq!(LoadedDeck::load(&root, &deep).unwrap().deck.files.len(), 31);
}

#[test]
fn includes_escaping_the_root_are_refused_unless_allowed() {
    let outer = tempfile::tempdir().unwrap();
    let model = outer.path().join("model");
    write(outer.path(), "outside.inp", "*NSET, NSET=X\n1\n");
    let root = write(&model, "m.inp", &format!("{NODES}*INCLUDE, INPUT=../outside.inp\n"));
    let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::IncludeOutsideRoot { .. }), "{e}");
    assert!(e.to_string().contains("m.inp:6:") && e.to_string().contains("--allow-include-outside"), "{e}");
    let allow = ParseOptions { allow_include_outside: true, ..Default::default() };
    assert_eq!(LoadedDeck::load(&root, &allow).unwrap().flat.nsets["X"], vec![1]);

    let abs = outer.path().join("outside.inp");
    let root = write(&model, "abs.inp", &format!("{NODES}*INCLUDE, INPUT={}\n", abs.display()));
    let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::IncludeAbsolute { .. }), "{e}");
    assert!(LoadedDeck::load(&root, &allow).is_ok());

    let e = load_err(&format!("{NODES}*INCLUDE, INPUT=../../../../../../../../etc/passwd\n"));
    assert!(matches!(e.kind, ErrorKind::IncludeOutsideRoot { .. }), "{e}");
}

#[cfg(unix)]
#[test]
fn symlinks_out_of_the_root_and_special_files_are_refused_without_hanging() {
    let outer = tempfile::tempdir().unwrap();
    let model = outer.path().join("model");
    write(outer.path(), "outside.inp", "*NSET, NSET=X\n1\n");
    std::fs::create_dir_all(&model).unwrap();
    std::os::unix::fs::symlink(outer.path().join("outside.inp"), model.join("link.inp")).unwrap();
    let root = write(&model, "m.inp", &format!("{NODES}*INCLUDE, INPUT=link.inp\n"));
    let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::IncludeOutsideRoot { .. }), "{e}");

    std::fs::create_dir_all(model.join("adir")).unwrap();
    let root = write(&model, "d.inp", &format!("{NODES}*INCLUDE, INPUT=adir\n"));
    let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::IncludeNotAFile { what: "directory", .. }), "{e}");

    let fifo = model.join("pipe.inp");
    let ok = std::process::Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    if ok {
        let root = write(&model, "f.inp", &format!("{NODES}*INCLUDE, INPUT=pipe.inp\n"));
        let e = LoadedDeck::load(&root, &ParseOptions::default()).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::IncludeNotAFile { what: "FIFO", .. }), "{e}");
        // The root itself being a FIFO is refused too.
        assert!(LoadedDeck::load(&fifo, &ParseOptions::default()).unwrap_err().to_string().contains("FIFO"));
    } else {
        eprintln!("SKIPPED FIFO case: mkfifo unavailable");
    }
    std::os::unix::fs::symlink("/dev/null", model.join("null.inp")).unwrap();
    let root = write(&model, "n.inp", &format!("{NODES}*INCLUDE, INPUT=null.inp\n"));
    let allow = ParseOptions { allow_include_outside: true, ..Default::default() };
    let e = LoadedDeck::load(&root, &allow).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::IncludeNotAFile { what: "character device", .. }), "{e}");
}

#[test]
fn unknown_element_type_is_kept_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "m.inp", &format!("{NODES}*ELEMENT, TYPE=U1, ELSET=USR\n1, 1, 2, 3, 4\n2, 2, 3\n"));
    let d = LoadedDeck::load(&p, &ParseOptions::default()).unwrap();
    assert_eq!(d.model.unknown_element_types["U1"], 2);
    assert_eq!(d.flat.elements.len(), 2);
    assert_eq!(d.flat.elements[1].nodes, vec![2, 3]);
    assert!(d.warnings().iter().any(|w| w.message.contains("unknown element type U1 (2 elements)")));
}

#[test]
fn cli_writes_nothing_and_exits_3_on_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "m.inp", "*NODE\n1, 0., 0., 0.\n2, 1., 0.\u{b5}, 0.\n");
    let out = dir.path().join("out.inp");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_twinmorph"))
        .args(["deck", "roundtrip"])
        .arg(&p)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("m.inp:3:") && err.contains("non-ASCII"), "{err}");
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temp files left");
}
