//! Every deck of the CalculiX test suite (Debian package `calculix-ccx-test`): byte-identical
//! round trip and a typed parse without error; node/element counts of a few pinned to ccx.

use std::path::{Path, PathBuf};
use std::process::Command;
use twinmorph_deck::{flat::flatten, model::build_model, Deck, ErrorKind, LoadedDeck, ParseOptions};

const SUITE: &str = "/usr/share/doc/calculix-ccx-test/examples/test";

/// The suite's decks, decompressed into `dir`; `None` (skip) when the package is missing
/// and CI is unset.
fn suite_decks(dir: &Path) -> Option<Vec<PathBuf>> {
    let src = Path::new(SUITE);
    if !src.is_dir() {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("{SUITE} missing: install calculix-ccx-test (.ci/run does)");
        }
        eprintln!("SKIPPED: {SUITE} missing (apt-get install calculix-ccx-test); CI unset, so not failing");
        return None;
    }
    let mut out = Vec::new();
    for e in std::fs::read_dir(src).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if let Some(stem) = name.strip_suffix(".inp.gz") {
            let o = Command::new("gzip").arg("-dc").arg(&p).output().expect("run gzip");
            assert!(o.status.success(), "gzip -dc {}", p.display());
            let dst = dir.join(format!("{stem}.inp"));
            std::fs::write(&dst, o.stdout).unwrap();
            out.push(dst);
        } else if name.ends_with(".inp") {
            let dst = dir.join(&name);
            std::fs::copy(&p, &dst).unwrap();
            out.push(dst);
        }
    }
    out.sort();
    Some(out)
}

/// (deck, nodes, elements) as ccx 2.20 itself read them: `ccx <deck>` run by hand in a
/// scratch directory, counts taken from the `2C` (nodes) and `3C` (elements) headers of the
/// `.frd` it wrote. Only decks whose every node belongs to an element (ccx writes used nodes
/// only; beampsensfreq, which gives C3D8 ten nodes, shows 81 of its 261) and no shells or
/// beams (ccx expands those: the shell deck induction shows 3473 nodes for 3013 in the deck).
const CCX_COUNTS: &[(&str, usize, usize)] =
    &[("beamp", 261, 32), ("beamnlp", 261, 32), ("achtel2", 98, 8), ("planestress3", 9, 4), ("segment1", 81, 8)];

#[test]
fn all_suite_decks_round_trip_and_parse() {
    let tmp = tempfile::tempdir().unwrap();
    let Some(decks) = suite_decks(tmp.path()) else { return };
    assert_eq!(decks.len(), 355, "the survey counted 355 decks");
    let mut failures = Vec::new();
    let mut pinned = 0;
    let (mut nodes, mut elements) = (0usize, 0usize);
    for p in &decks {
        let original = std::fs::read(p).unwrap();
        let deck = match Deck::load(p, &ParseOptions::default()) {
            Ok(d) => d,
            Err(e) => {
                failures.push(e.to_string());
                continue;
            }
        };
        let files = deck.write_files();
        assert_eq!(files.len(), 1, "no suite deck uses *INCLUDE");
        if files[0].1 != original {
            failures.push(format!("{}: round trip differs", p.display()));
        }
        let typed = build_model(&deck).and_then(|m| flatten(&deck, &m));
        let flat = match typed {
            Ok(f) => f,
            Err(e) => {
                failures.push(e.to_string());
                continue;
            }
        };
        nodes += flat.nodes.len();
        elements += flat.elements.len();
        let stem = p.file_stem().unwrap().to_string_lossy().to_string();
        if let Some(&(_, n, e)) = CCX_COUNTS.iter().find(|c| c.0 == stem) {
            assert_eq!((flat.nodes.len(), flat.elements.len()), (n, e), "{stem}: counts differ from ccx");
            pinned += 1;
        }
        if stem == "beamread" {
            // Restart read: the mesh comes from beamwrite's restart file, so the deck itself
            // has no nodes; the typed parse succeeds, the loader refuses it as "no nodes".
            assert!(flat.nodes.is_empty());
            let err = LoadedDeck::from_deck(deck).unwrap_err();
            assert_eq!(err.kind, ErrorKind::NoNodes);
        }
    }
    assert!(failures.is_empty(), "{} decks failed:\n{}", failures.len(), failures.join("\n"));
    assert_eq!(pinned, CCX_COUNTS.len());
    eprintln!("355 decks: {nodes} nodes, {elements} elements");
}
