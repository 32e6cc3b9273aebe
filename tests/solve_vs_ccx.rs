//! `twinmorph solve` (built-in solver) against ccx on the public deck corpus: every deck the
//! built-in solver takes and ccx runs (decks with parts written flat) agrees within 2 % of the
//! largest displacement of its first static step, or is listed with its measured cause in
//! tests/corpus/solve-vs-ccx.tsv.
//! Needs `TWINMORPH_DECK_CORPUS` (tests/corpus/README.md) and ccx; without them it says so.

mod common;
use common::{bin, ccx_available};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The last displacement table of a ccx-format `.dat`: node → (ux, uy, uz).
fn displacements(dat: &Path) -> BTreeMap<i64, [f64; 3]> {
    let text = std::fs::read_to_string(dat).unwrap_or_default();
    let mut table = BTreeMap::new();
    let mut inside = false;
    for line in text.lines() {
        if line.trim_start().starts_with("displacements") {
            inside = true;
            table.clear();
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        match (inside, f.as_slice()) {
            (true, [id, x, y, z]) => match (id.parse(), x.parse(), y.parse(), z.parse()) {
                (Ok(id), Ok(x), Ok(y), Ok(z)) => {
                    table.insert(id, [x, y, z]);
                }
                _ => inside = false,
            },
            (true, []) => {}
            _ => inside = false,
        }
    }
    table
}

/// A copy of the deck (beside it, so includes resolve) whose first step prints every node's U;
/// a deck with parts is written flat first, so that both solvers print its global labels.
/// `None` for a deck without a step.
fn with_node_print(deck: &Path) -> Option<PathBuf> {
    let loaded = twinmorph::deck::LoadedDeck::load(deck, &twinmorph::deck::ParseOptions::default()).ok()?;
    let text = if loaded.has_parts() { loaded.flattened_deck().0 } else { std::fs::read_to_string(deck).ok()? };
    let upper = text.to_ascii_uppercase();
    let step = upper.find("\n*STEP")?;
    let end = step + upper[step..].find("\n*END STEP")?;
    let ids: Vec<String> = loaded.flat.nodes.iter().map(|n| n.id.to_string()).collect();
    let set = format!("*NSET, NSET=TWINMORPH_ALL\n{}\n", ids.chunks(16).map(|c| c.join(", ")).collect::<Vec<_>>().join(",\n"));
    let copy = deck.with_extension("solve-vs-ccx.inp");
    let body = format!("{}\n{set}{}\n*NODE PRINT, NSET=TWINMORPH_ALL\nU{}", &text[..step], &text[step..end], &text[end..]);
    std::fs::write(&copy, body).ok()?;
    Some(copy)
}

fn solve(deck: &Path, solver: &str) -> Option<BTreeMap<i64, [f64; 3]>> {
    let dat = deck.with_extension("dat");
    let _ = std::fs::remove_file(&dat);
    let out = bin().args(["solve", "--solver", solver, "--threads", "1"]).arg(deck).output().ok()?;
    out.status.success().then(|| displacements(&dat)).filter(|t| !t.is_empty())
}

#[test]
fn the_builtin_solver_agrees_with_ccx_on_the_public_decks_it_takes() {
    let Some(dir) = std::env::var_os("TWINMORPH_DECK_CORPUS").map(PathBuf::from) else {
        eprintln!("TWINMORPH_DECK_CORPUS is not set: the corpus comparison is skipped (tests/corpus/README.md)");
        return;
    };
    if !ccx_available() {
        eprintln!("no ccx: the corpus comparison is skipped");
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let known: BTreeMap<String, String> = std::fs::read_to_string(root.join("solve-vs-ccx.tsv"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| l.split_once('\t').map(|(f, c)| (f.to_string(), c.to_string())))
        .collect();
    let manifest = std::fs::read_to_string(root.join("manifest.tsv")).unwrap();
    let (mut compared, mut failures) = (Vec::new(), Vec::new());
    for file in manifest.lines().skip(1).filter_map(|l| l.split('\t').next()) {
        let deck = dir.join("decks").join(file);
        let Some(copy) = with_node_print(&deck) else { continue };
        let both = solve(&copy, "builtin").and_then(|b| solve(&copy, "calculix").map(|c| (b, c)));
        let _ = std::fs::remove_file(&copy);
        let _ = std::fs::remove_file(copy.with_extension("dat"));
        let Some((builtin, ccx)) = both else { continue };
        let norm = |u: &[f64; 3]| (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        let largest = ccx.values().map(norm).fold(0.0, f64::max);
        let worst =
            ccx.iter().filter_map(|(id, c)| builtin.get(id).map(|b| norm(&[b[0] - c[0], b[1] - c[1], b[2] - c[2]]))).fold(0.0, f64::max);
        let share = if largest > 0.0 { worst / largest } else { 0.0 };
        eprintln!("{file}: {} nodes, largest |u| {largest:.4e}, worst difference {:.3} %", ccx.len(), 100.0 * share);
        compared.push(file.to_string());
        if share > 0.02 && !known.contains_key(file) {
            failures.push(format!("{file}: {:.2} % of the largest displacement", 100.0 * share));
        }
    }
    eprintln!("{} decks compared", compared.len());
    assert!(!compared.is_empty(), "no corpus deck was solved by both solvers");
    assert!(failures.is_empty(), "outside 2 % and not listed in solve-vs-ccx.tsv:\n{}", failures.join("\n"));
}
