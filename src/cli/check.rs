//! `twinmorph check` (summary of a deck) and `twinmorph deck roundtrip` (parse and write
//! back, byte-identical unless edited). Input problems exit 3, bad arguments 2.

use super::dialect::DialectArg;
use super::{CliError, Outcome};
use crate::deck::model::SectionKind;
use crate::deck::{LoadedDeck, ParseOptions};
use anyhow::Context;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The deck (.inp) to read.
    pub model: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Input dialect (default: detected from the deck, and printed).
    #[arg(long, value_enum, default_value = "auto")]
    pub dialect: DialectArg,
    /// Permit *INCLUDE of absolute paths and files outside the deck's directory.
    #[arg(long)]
    pub allow_include_outside: bool,
}

#[derive(Debug, clap::Subcommand)]
pub enum DeckCommand {
    /// Parse a deck and write it back (byte-identical unless edited).
    Roundtrip {
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Permit *INCLUDE of absolute paths and files outside the deck's directory.
        #[arg(long)]
        allow_include_outside: bool,
        /// Input dialect (default: detected from the deck, and printed).
        #[arg(long, value_enum, default_value = "auto")]
        dialect: DialectArg,
        /// Write one flat deck instead (includes inlined, parts/instances flattened, steps kept).
        #[arg(long)]
        flatten: bool,
    },
}

/// The summary `check` prints.
pub fn summary(d: &LoadedDeck) -> serde_json::Value {
    let mut by_type: BTreeMap<&str, usize> = BTreeMap::new();
    for e in &d.flat.elements {
        *by_type.entry(e.type_name.as_str()).or_default() += 1;
    }
    let opaque: BTreeMap<&str, usize> = by_type.iter().filter(|(t, _)| !crate::deck::model::is_typed(t)).map(|(t, n)| (*t, *n)).collect();
    let mut sections: BTreeMap<String, usize> = BTreeMap::new();
    for s in &d.flat.sections {
        let k = match &s.kind {
            SectionKind::Shell { composite: true, .. } => "SHELL SECTION (composite)".to_string(),
            SectionKind::Shell { .. } => "SHELL SECTION".to_string(),
            SectionKind::Beam { general: true, .. } => "BEAM GENERAL SECTION".to_string(),
            SectionKind::Beam { .. } => "BEAM SECTION".to_string(),
            SectionKind::Spring { .. } => "SPRING".to_string(),
            SectionKind::Connector { .. } => "CONNECTOR SECTION".to_string(),
            SectionKind::Other(k) => d.model.keyword_name(k),
        };
        *sections.entry(k).or_default() += 1;
    }
    let mut couplings: BTreeMap<String, usize> = BTreeMap::new();
    for c in &d.flat.couplings {
        *couplings.entry(format!("{:?}", c.kind).to_ascii_lowercase()).or_default() += 1;
    }
    let includes: Vec<String> = d.deck.files.iter().skip(1).map(|f| f.path.display().to_string()).collect();
    serde_json::json!({
        "deck": d.deck.files[0].path.display().to_string(),
        "dialect": format!("{:?}", d.deck.options.dialect).to_ascii_lowercase(),
        "nodes": d.flat.nodes.len(),
        "elements": d.flat.elements.len(),
        "elements_by_type": by_type,
        "opaque_element_types": opaque,
        "unknown_element_types": d.model.unknown_element_types,
        "node_sets": d.flat.nsets.len(),
        "element_sets": d.flat.elsets.len(),
        "sections": sections,
        "couplings": couplings,
        "materials": d.flat.materials.iter().map(|m| m.name.clone()).collect::<Vec<_>>(),
        "parts": d.model.parts.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
        "instances": d.model.instances.iter().map(|i| serde_json::json!({"name": i.name, "part": i.part})).collect::<Vec<_>>(),
        "includes": includes,
        "steps": d.model.steps.iter().map(|s| s.name.clone().unwrap_or_default()).collect::<Vec<_>>(),
        "equations": d.flat.equations.len(),
        "mpcs": d.flat.mpcs.len(),
        "ties": d.flat.ties.len(),
        "normals": d.flat.normals.len(),
        "unknown_keywords": d.model.unmodelled.iter().map(|(k, n)| (d.model.keyword_name(k), *n)).collect::<BTreeMap<String, _>>(),
        "warnings": d.warnings().iter().map(|w| w.to_string()).collect::<Vec<_>>(),
    })
}

fn text_summary(v: &serde_json::Value) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let map = |k: &str| -> String {
        v[k].as_object().map(|o| o.iter().map(|(k, n)| format!("{k} {n}")).collect::<Vec<_>>().join(", ")).unwrap_or_default()
    };
    let list = |k: &str| -> String {
        let items = v[k]
            .as_array()
            .map(|a| a.iter().map(|x| x.as_str().map(str::to_string).unwrap_or_else(|| x.to_string())).collect::<Vec<_>>().join(", "))
            .unwrap_or_default();
        if items.is_empty() {
            "none".to_string()
        } else {
            items
        }
    };
    let _ = writeln!(s, "deck: {} (read as {})", v["deck"].as_str().unwrap_or(""), v["dialect"].as_str().unwrap_or(""));
    let _ = writeln!(s, "nodes: {}", v["nodes"]);
    let _ = writeln!(s, "elements: {} ({})", v["elements"], map("elements_by_type"));
    if v["opaque_element_types"].as_object().is_some_and(|o| !o.is_empty()) {
        let _ = writeln!(s, "element types kept opaque (counted, not typed): {}", map("opaque_element_types"));
    }
    if v["unknown_element_types"].as_object().is_some_and(|o| !o.is_empty()) {
        let _ = writeln!(s, "unknown element types (kept, not modelled): {}", map("unknown_element_types"));
    }
    let _ = writeln!(s, "sets: {} node sets, {} element sets", v["node_sets"], v["element_sets"]);
    let _ = writeln!(s, "sections: {}", map("sections"));
    let _ = writeln!(s, "materials: {}", list("materials"));
    let _ = writeln!(s, "parts: {}; instances: {}", list("parts"), v["instances"].as_array().map_or(0, |a| a.len()));
    let _ = writeln!(s, "includes: {}", list("includes"));
    let _ = writeln!(s, "steps: {}", v["steps"].as_array().map_or(0, |a| a.len()));
    let _ = writeln!(s, "constraints: {} equations, {} MPCs, {} ties", v["equations"], v["mpcs"], v["ties"]);
    let _ = writeln!(s, "keywords not modelled: {}", map("unknown_keywords"));
    for w in v["warnings"].as_array().into_iter().flatten() {
        let _ = writeln!(s, "warning: {}", w.as_str().unwrap_or(""));
    }
    s
}

pub fn run_check(args: CheckArgs) -> Result<Outcome, CliError> {
    let opts = super::dialect::options(args.dialect, &args.model, None, args.allow_include_outside);
    let d = LoadedDeck::load(&args.model, &opts).map_err(|e| CliError::Input(e.into()))?;
    let v = summary(&d);
    if args.json {
        super::exit::print_stdout(&(serde_json::to_string_pretty(&v).map_err(|e| CliError::Output(e.into()))? + "\n"))?;
    } else {
        super::exit::print_stdout(&text_summary(&v))?;
    }
    Ok(Outcome::Ok)
}

pub fn run_deck(cmd: DeckCommand) -> Result<Outcome, CliError> {
    match cmd {
        DeckCommand::Roundtrip { input, output, allow_include_outside, dialect, flatten } => {
            roundtrip(&input, &output, &super::dialect::options(dialect, &input, None, allow_include_outside), flatten)
        }
    }
}

fn roundtrip(input: &Path, output: &Path, opts: &ParseOptions, flatten: bool) -> Result<Outcome, CliError> {
    if output.is_dir() {
        return Err(CliError::Usage(anyhow::anyhow!("-o {}: is a directory, give a file name", output.display())));
    }
    let refuse = |outputs: &[PathBuf], inputs: Vec<PathBuf>| {
        crate::outdir::refuse_replacing_inputs(outputs, &inputs).map_err(|e| CliError::Usage(anyhow::anyhow!("{e}")))
    };
    if !flatten {
        // A text operation: any tokenisable deck, whatever its model checks would say.
        let deck = crate::deck::Deck::load(input, opts).map_err(|e| CliError::Input(e.into()))?;
        let (targets, skipped) = deck.files_for_output(output);
        refuse(&targets.iter().map(|t| t.0.clone()).collect::<Vec<_>>(), deck.write_files().into_iter().map(|f| f.0).collect())?;
        return write_planned(&targets, &skipped);
    }
    let d = LoadedDeck::load(input, opts).map_err(|e| CliError::Input(e.into()))?;
    refuse(std::slice::from_ref(&output.to_path_buf()), d.write_files().into_iter().map(|f| f.0).collect())?;
    let (text, omitted) = d.flattened_deck();
    for o in &omitted {
        eprintln!("note: not carried over to the flat deck: {o}");
    }
    write_planned(&[(output.to_path_buf(), text.into_bytes())], &[])
}

/// Writes the planned files (every target known before the first is written).
fn write_planned(targets: &[(PathBuf, Vec<u8>)], skipped: &[PathBuf]) -> Result<Outcome, CliError> {
    for path in skipped {
        eprintln!("note: include {} lies outside the deck's directory; not written", path.display());
    }
    for (path, bytes) in targets {
        if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display())).map_err(CliError::Output)?;
        }
        crate::atomic::write_atomic(path, bytes).with_context(|| format!("writing {}", path.display())).map_err(CliError::Output)?;
    }
    Ok(Outcome::Ok)
}
