//! The public deck corpus (tests/corpus/manifest.tsv: source, commit, licence, independent
//! counts): every deck round-trips byte for byte and reads with the counts of the manifest.
//! The decks are not in the repository; `TWINMORPH_DECK_CORPUS` names a local copy
//! (tests/corpus/README.md says how to make one). Without it this test says so and passes.

use std::collections::BTreeMap;
use std::path::Path;
use twinmorph_deck::{Deck, Dialect, LoadedDeck, ParseOptions};

struct Entry {
    file: String,
    nodes: usize,
    elements: usize,
    nonstandard: bool,
}

fn manifest() -> Vec<Entry> {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus/manifest.tsv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split('\t').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap_or_else(|| panic!("manifest has no column {name}"));
    let (file, nodes, elements, notes) = (col("file"), col("nodes"), col("elements"), col("notes"));
    lines
        .map(|l| l.split('\t').collect::<Vec<_>>())
        .map(|f| Entry {
            file: f[file].to_string(),
            nodes: f[nodes].parse().unwrap(),
            elements: f[elements].parse().unwrap(),
            nonstandard: f.get(notes).is_some_and(|n| n.contains("NONSTANDARD")),
        })
        .collect()
}

/// What went wrong with one deck, or `None`.
fn examine(path: &Path, e: &Entry) -> Option<String> {
    let bytes = std::fs::read(path).ok()?;
    let opts = ParseOptions { dialect: Dialect::detect(&bytes).dialect, ..ParseOptions::default() };
    let deck = match Deck::load(path, &opts) {
        Ok(d) => d,
        Err(err) => return Some(format!("does not tokenise: {err}")),
    };
    for f in &deck.files {
        if f.to_bytes() != std::fs::read(&f.path).unwrap_or_default() {
            return Some(format!("{} does not round-trip", f.path.display()));
        }
    }
    match LoadedDeck::load(path, &opts) {
        Err(err) => Some(format!("not read: {err}")),
        Ok(d) if (d.flat.nodes.len(), d.flat.elements.len()) != (e.nodes, e.elements) => Some(format!(
            "read {} nodes / {} elements, the independent count is {} / {}",
            d.flat.nodes.len(),
            d.flat.elements.len(),
            e.nodes,
            e.elements
        )),
        Ok(_) => None,
    }
}

/// Decks refused on purpose (tests/corpus/known-refusals.tsv): file → words of the refusal.
fn known_refusals() -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus/known-refusals.tsv")).unwrap();
    text.lines()
        .skip(1)
        .filter_map(|l| l.split_once('\t'))
        .map(|(f, rest)| (f.to_string(), rest.split('\t').next().unwrap_or("").to_string()))
        .collect()
}

#[test]
fn public_decks_round_trip_and_read_with_independent_counts() {
    let Some(root) = std::env::var_os("TWINMORPH_DECK_CORPUS") else {
        eprintln!("\n*** deck corpus not checked: set TWINMORPH_DECK_CORPUS (tests/corpus/README.md) ***\n");
        return;
    };
    let entries = manifest();
    let known = known_refusals();
    let mut failures: BTreeMap<String, String> = BTreeMap::new();
    let (mut missing, mut nonstandard_refused, mut refused_as_known) = (0, 0, 0);
    for e in &entries {
        let path = Path::new(&root).join("decks").join(&e.file);
        if !path.is_file() {
            missing += 1;
            continue;
        }
        match (examine(&path, e), known.get(&e.file)) {
            (Some(why), Some(words)) if why.starts_with("not read") && why.contains(words.as_str()) => refused_as_known += 1,
            (Some(why), _) if e.nonstandard && why.starts_with("not read") => nonstandard_refused += 1,
            (Some(why), _) => {
                failures.insert(e.file.clone(), why);
            }
            (None, Some(words)) => {
                failures.insert(e.file.clone(), format!("now read: drop it from known-refusals.tsv (was refused with `{words}`)"));
            }
            (None, None) => {}
        }
    }
    eprintln!(
        "corpus: {} decks in the manifest, {missing} missing locally, {} failed, {refused_as_known} refused as listed, {nonstandard_refused} non-standard decks refused",
        entries.len(),
        failures.len()
    );
    let report: String = failures.iter().map(|(f, why)| format!("  {f}: {why}\n")).collect();
    assert!(failures.is_empty(), "{} decks failed:\n{report}", failures.len());
}
