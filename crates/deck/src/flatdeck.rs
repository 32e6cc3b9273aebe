//! Writing a flat model-definition deck: no `*STEP` blocks, includes inlined, parts and
//! instances flattened to global ids and coordinates. Solver adapters append their step.

use crate::edit::format_like;
use crate::flat::FlatModel;
use crate::model::{SectionKind, Src};
use crate::syntax::{Block, SourceFile};
use crate::{DataLine, Deck, Scope};
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;

fn push_line(out: &mut String, text: &[u8]) {
    out.push_str(&String::from_utf8_lossy(text));
    out.push('\n');
}

/// Line range of block `bi`: its keyword line up to the next block (or the end of file).
fn block_range(f: &SourceFile, bi: usize) -> std::ops::Range<usize> {
    let end = f.blocks.get(bi + 1).map_or(f.lines.len(), |b| b.line);
    f.blocks[bi].line..end
}

/// The keyword lines (file, line) of the blocks inside parts, instances or the assembly.
fn blocks_in_parts(deck: &Deck) -> HashSet<(usize, usize)> {
    deck.scoped_statements()
        .into_iter()
        .filter(|&(_, scope)| scope == Scope::InPart)
        .map(|(st, _)| (st.file, deck.block(st).line))
        .collect()
}

/// The block a definition read at `src` belongs to (a `*KINEMATIC COUPLING`'s src is a data line).
fn block_of(deck: &Deck, src: Src) -> Option<&Block> {
    deck.files[src.file].blocks.iter().rev().find(|b| b.line <= src.line)
}

/// Couplings and rigid bodies written inside parts or the assembly, on global ids in the forms
/// the deck's dialect reads (node sets, node or element-face surfaces, `*KINEMATIC` ranges).
fn write_couplings(deck: &Deck, flat: &FlatModel, out: &mut String) {
    use crate::model::CouplingKind;
    let inside = blocks_in_parts(deck);
    let written = flat.couplings.iter().filter(|c| c.pinned.is_empty() && !c.nodes.is_empty());
    for (k, c) in written.enumerate() {
        if !block_of(deck, c.src).is_some_and(|b| inside.contains(&(c.src.file, b.line))) {
            continue;
        }
        let refs = c.reference.map(|r| format!(", REF NODE={r}")).unwrap_or_default();
        if c.kind == CouplingKind::RigidBody {
            let _ = writeln!(out, "*NSET, NSET=TWINMORPH_COUPLED_{k}");
            write_ids(out, c.nodes.iter().copied());
            let rot = c.rotation_node.map(|r| format!(", ROT NODE={r}")).unwrap_or_default();
            // the node set is `NSET=` to ccx, `TIE NSET=` to Abaqus
            let nset = if deck.options.dialect == crate::Dialect::Abaqus { "TIE NSET" } else { "NSET" };
            let _ = writeln!(out, "*RIGID BODY, {nset}=TWINMORPH_COUPLED_{k}{refs}{rot}");
            continue;
        }
        // a distributing coupling keeps the element faces it was given, the form ccx reads
        let on_faces = c.kind == CouplingKind::Distributing && !c.node_surface && !c.faces.is_empty();
        if !on_faces {
            let _ = writeln!(out, "*NSET, NSET=TWINMORPH_COUPLED_{k}");
            write_ids(out, c.nodes.iter().copied());
            let _ = writeln!(out, "*SURFACE, NAME=TWINMORPH_COUPLED_{k}, TYPE=NODE\nTWINMORPH_COUPLED_{k}");
        } else {
            write_element_surface(out, &format!("TWINMORPH_COUPLED_{k}"), &c.faces);
        }
        let kind = if c.kind == CouplingKind::Distributing { "DISTRIBUTING" } else { "KINEMATIC" };
        let _ = writeln!(out, "*COUPLING, CONSTRAINT NAME=TWINMORPH_C{k}{refs}, SURFACE=TWINMORPH_COUPLED_{k}\n*{kind}");
        let mut dofs = c.dofs.iter().copied().peekable();
        while let Some(first) = dofs.next() {
            let mut last = first;
            while dofs.peek() == Some(&(last + 1)) {
                last = dofs.next().unwrap_or(last);
            }
            let _ = writeln!(out, "{first}, {last}");
        }
    }
}

/// Ties written inside parts or the assembly, on global ids: the slave as a node surface, the
/// master as element faces, under the deck's own `*TIE` keyword line. A tie without slave
/// nodes or master faces is listed in `omitted` instead.
fn write_ties(deck: &Deck, flat: &FlatModel, out: &mut String, omitted: &mut Vec<String>) {
    let inside = blocks_in_parts(deck);
    for (k, t) in flat.ties.iter().enumerate() {
        let Some(b) = block_of(deck, t.src).filter(|b| inside.contains(&(t.src.file, b.line))) else { continue };
        if t.slave_nodes.is_empty() || t.master_elements.is_empty() {
            let side = if t.slave_nodes.is_empty() { "slave nodes" } else { "master element faces" };
            omitted.push(format!("*TIE {} without {side} (at {})", t.name, deck.location(t.src.file, b.line)));
            continue;
        }
        let _ = writeln!(out, "*NSET, NSET=TWINMORPH_TIE_S{k}");
        write_ids(out, t.slave_nodes.iter().copied());
        let _ = writeln!(out, "*SURFACE, NAME=TWINMORPH_TIE_S{k}, TYPE=NODE\nTWINMORPH_TIE_S{k}");
        write_element_surface(out, &format!("TWINMORPH_TIE_M{k}"), &t.master_elements);
        emit_lines(out, &deck.files[t.src.file], b.line..b.line + b.keyword_lines);
        let _ = writeln!(out, "TWINMORPH_TIE_S{k}, TWINMORPH_TIE_M{k}");
    }
}

/// Surfaces on global ids under their flat names. One whose members do not all resolve is
/// not written (a load on part of it would be silently wrong) and is listed in `omitted`.
fn write_surfaces(deck: &Deck, flat: &FlatModel, out: &mut String, omitted: &mut Vec<String>) {
    // a surface of the assembly has a second, assembly-qualified name: list it by the shorter
    let mut lost: std::collections::BTreeMap<(usize, usize), &str> = Default::default();
    for (name, s) in &flat.surfaces {
        if s.missed > 0 || s.faces.is_empty() {
            let e = lost.entry((s.src.file, s.src.line)).or_insert(name);
            if name.len() < e.len() {
                *e = name;
            }
        } else if s.node_based {
            let _ = writeln!(out, "*SURFACE, NAME={name}, TYPE=NODE");
            for f in &s.faces {
                let _ = writeln!(out, "{}", f[0]);
            }
        } else {
            write_element_surface(out, name, &s.elements);
        }
    }
    for ((file, line), name) in lost {
        let s = &flat.surfaces[name];
        let what = if s.node_based { "node" } else { "element face" };
        let at = deck.location(file, line);
        omitted.push(format!("*SURFACE {name}: {} member(s) name no {what} of the flat model (at {at})", s.missed.max(1)));
    }
}

fn write_element_surface(out: &mut String, name: &str, faces: &[(i64, String)]) {
    let _ = writeln!(out, "*SURFACE, NAME={name}, TYPE=ELEMENT");
    for (e, label) in faces {
        let _ = writeln!(out, "{e}, {label}");
    }
}

/// Flat deck of a deck without parts: every line outside `*STEP … *END STEP`, the files of
/// `*INCLUDE`s inserted in place of the include line. Coordinates are whatever the deck's
/// node lines hold now (see [`crate::edit::set_coordinates`]).
/// Blocks whose keyword is in `leave_out` (squeezed upper-case names) are left out.
pub fn inline_without_steps(deck: &Deck, leave_out: &[&str]) -> String {
    let map: HashMap<(usize, usize), usize> = deck.includes.iter().map(|i| ((i.from, i.block), i.to)).collect();
    let mut out = String::new();
    let mut in_step = false;
    // parameters are in place in a deck as read, and no solver reads `*PARAMETER`
    let leave_out: Vec<&str> = leave_out.iter().copied().chain(["PARAMETER"]).collect();
    emit_file(deck, 0, &map, &mut in_step, &mut out, 0, Emit { steps: false, leave_out: &leave_out, relabel: None });
    out
}

/// The `*STEP … *END STEP` blocks of the deck, includes inside them inlined (data lines an
/// included file adds to a step block too), in order.
pub fn steps_text(deck: &Deck) -> String {
    steps_text_emitted(deck, None)
}

/// [`steps_text`] of a deck with parts written flat: node and element labels written
/// `INSTANCE.LABEL` are put on the flat model's global ids. Labels that name no node or
/// element of the flat model stay as written and are listed in the second value.
pub fn flat_steps_text(deck: &Deck, flat: &FlatModel) -> (String, Vec<String>) {
    let relabel = Relabel::new(flat);
    let text = steps_text_emitted(deck, Some(&relabel));
    (text, relabel.unresolved.into_inner())
}

fn steps_text_emitted(deck: &Deck, relabel: Option<&Relabel<'_>>) -> String {
    let map: HashMap<(usize, usize), usize> = deck.includes.iter().map(|i| ((i.from, i.block), i.to)).collect();
    let mut out = String::new();
    let mut in_step = false;
    emit_file(deck, 0, &map, &mut in_step, &mut out, 0, Emit { steps: true, leave_out: &[], relabel });
    out
}

/// What [`emit_file`] writes: the step blocks or the rest, less the `leave_out` keywords,
/// with instance-qualified labels put on global ids where `relabel` is given.
#[derive(Clone, Copy)]
struct Emit<'a> {
    steps: bool,
    leave_out: &'a [&'a str],
    relabel: Option<&'a Relabel<'a>>,
}

/// Which data fields of a keyword's lines name nodes or elements by label.
#[derive(Clone, Copy, PartialEq)]
enum Labels {
    FirstNode,
    FirstElement,
    AllNodes,
    AllElements,
}

fn labels_of(b: &Block, dialect: crate::Dialect) -> Option<Labels> {
    Some(match b.keyword.name.as_str() {
        "BOUNDARY" | "CLOAD" | "TEMPERATURE" | "CFLUX" => Labels::FirstNode,
        "DLOAD" | "DFLUX" => Labels::FirstElement,
        "NSET" if !b.keyword.generates(dialect) => Labels::AllNodes,
        "ELSET" if !b.keyword.generates(dialect) => Labels::AllElements,
        _ => return None,
    })
}

/// Instance-qualified labels (`Part-1-1.40`) outside parts, put on the flat model's ids.
struct Relabel<'a> {
    flat: &'a FlatModel,
    elements: HashSet<i64>,
    unresolved: std::cell::RefCell<Vec<String>>,
}

impl<'a> Relabel<'a> {
    fn new(flat: &'a FlatModel) -> Self {
        let elements = flat.elements.iter().map(|e| e.id).collect();
        Relabel { flat, elements, unresolved: Default::default() }
    }

    fn global(&self, field: &str, nodes: bool) -> Option<Result<i64, String>> {
        let (inst, label) = crate::lex::instance_label(field)?;
        let g = self.flat.instance_id(&inst, label, nodes);
        let defined = |g: &i64| if nodes { self.flat.node_index.contains_key(g) } else { self.elements.contains(g) };
        let what = if nodes { "node" } else { "element" };
        Some(
            g.filter(defined)
                .ok_or_else(|| format!("{} names {what} {label} of instance {inst}, which the flat model does not hold", field.trim())),
        )
    }

    /// The line with its labels replaced, or `None` where nothing changes.
    fn line(&self, text: &str, labels: Labels, at: impl Fn() -> String) -> Option<String> {
        let nodes = matches!(labels, Labels::FirstNode | Labels::AllNodes);
        let all = matches!(labels, Labels::AllNodes | Labels::AllElements);
        let mut changed = false;
        let fields: Vec<String> = text
            .split(',')
            .enumerate()
            .map(|(k, f)| match (k == 0 || all).then(|| self.global(f, nodes)).flatten() {
                Some(Ok(g)) => {
                    changed = true;
                    let lead = &f[..f.len() - f.trim_start().len()];
                    let trail = &f[f.trim_end().len()..];
                    format!("{lead}{g}{trail}")
                }
                Some(Err(msg)) => {
                    self.unresolved.borrow_mut().push(format!("{}: {msg}; left as written", at()));
                    f.to_string()
                }
                None => f.to_string(),
            })
            .collect();
        changed.then(|| fields.join(","))
    }
}

/// The lines `r` of block `b` of file `fi`, relabelled where `relabel` is given.
fn emit_block(out: &mut String, deck: &Deck, fi: usize, b: &Block, r: std::ops::Range<usize>, relabel: Option<&Relabel<'_>>) {
    let f = &deck.files[fi];
    let Some((relabel, labels)) = relabel.zip(labels_of(b, deck.options.dialect)) else {
        return emit_lines(out, f, r);
    };
    for i in r {
        let l = &f.lines[i];
        let new = (l.kind == crate::syntax::LineKind::Data)
            .then(|| relabel.line(l.as_str(), labels, || deck.location(fi, i).to_string()))
            .flatten();
        match new {
            Some(t) => push_line(out, t.as_bytes()),
            None => push_line(out, &l.text),
        }
    }
}

fn emit_lines(out: &mut String, f: &SourceFile, r: std::ops::Range<usize>) {
    for l in &f.lines[r] {
        push_line(out, &l.text);
    }
}

/// Write the lines of file `fi` that lie inside steps (`steps`) or outside them, includes
/// inlined in place of their `*INCLUDE` line.
fn emit_file(
    deck: &Deck,
    fi: usize,
    map: &HashMap<(usize, usize), usize>,
    in_step: &mut bool,
    out: &mut String,
    depth: usize,
    emit: Emit<'_>,
) {
    let steps = emit.steps;
    let f = &deck.files[fi];
    if depth > deck.options.max_include_depth + 1 {
        return;
    }
    let first = f.blocks.first().map_or(f.lines.len(), |b| b.line);
    if *in_step == steps {
        emit_lines(out, f, 0..first);
    }
    for (bi, b) in f.blocks.iter().enumerate() {
        let r = block_range(f, bi);
        let body = r.start + b.keyword_lines..r.end;
        if let Some(&to) = map.get(&(fi, bi)) {
            if !steps && !*in_step {
                let _ = writeln!(out, "** (included from {})", deck.files[to].path.display());
            }
            emit_file(deck, to, map, in_step, out, depth + 1, emit);
            if *in_step == steps {
                emit_lines(out, f, body);
            }
            continue;
        }
        match b.keyword.name.as_str() {
            "STEP" => *in_step = true,
            "ENDSTEP" if *in_step => {
                *in_step = false;
                // Comments after `*END STEP` belong to what follows.
                emit_lines(out, f, if steps { r.start..body.start } else { body });
                continue;
            }
            _ => {}
        }
        if *in_step == steps && !emit.leave_out.contains(&b.keyword.name.as_str()) {
            emit_block(out, deck, fi, b, r, emit.relabel);
        }
    }
}

fn write_ids(out: &mut String, ids: impl Iterator<Item = i64>) {
    let mut n = 0;
    for id in ids {
        if n > 0 {
            out.push_str(if n % 16 == 0 { ",\n" } else { ", " });
        }
        let _ = write!(out, "{id}");
        n += 1;
    }
    if n > 0 {
        out.push('\n');
    }
}

fn find_block(deck: &Deck, file: usize, line: usize) -> Option<&Block> {
    deck.files[file].blocks.iter().find(|b| b.line == line)
}

/// Keyword line of `b` with the value of parameter `param` replaced by `value`.
fn keyword_with(b: &Block, param: &str, value: &str) -> String {
    let mut s = format!("*{}", b.keyword.raw_name.trim());
    for p in &b.keyword.params {
        if p.name == param {
            let _ = write!(s, ", {}={value}", param);
        } else {
            let _ = write!(s, ",{}", p.raw);
        }
    }
    s
}

/// Flat deck of a deck with parts/instances: generated from the flattened model. Returns
/// the text and the features that could not be carried over (listed in its header too).
pub fn generate_flat(deck: &Deck, flat: &FlatModel, leave_out: &[&str]) -> (String, Vec<String>) {
    let mut out = String::new();
    let mut omitted = Vec::new();
    let _ = writeln!(out, "** Flat model definition of {} (parts and instances flattened)", deck.files[0].path.display());
    out.push_str("*NODE\n");
    for n in &flat.nodes {
        let _ =
            writeln!(out, "{}, {}, {}, {}", n.id, format_like("0.", n.xyz[0]), format_like("0.", n.xyz[1]), format_like("0.", n.xyz[2]));
    }
    let mut i = 0;
    while i < flat.elements.len() {
        let t = &flat.elements[i].type_name;
        let _ = writeln!(out, "*ELEMENT, TYPE={t}");
        while i < flat.elements.len() && flat.elements[i].type_name == *t {
            let e = &flat.elements[i];
            write_ids(&mut out, std::iter::once(e.id).chain(e.nodes.iter().copied()));
            i += 1;
        }
    }
    for (name, ids) in &flat.nsets {
        let _ = writeln!(out, "*NSET, NSET={name}");
        write_ids(&mut out, ids.iter().copied());
    }
    for (name, ids) in &flat.elsets {
        let _ = writeln!(out, "*ELSET, ELSET={name}");
        write_ids(&mut out, ids.iter().copied());
    }
    write_surfaces(deck, flat, &mut out, &mut omitted);
    let order = deck.read_order();
    let data_of: HashMap<(usize, usize), &[DataLine]> =
        order.blocks.iter().map(|lb| ((lb.stmt.file, deck.block(lb.stmt).line), lb.data.as_slice())).collect();
    for s in &flat.sections {
        let Some(b) = find_block(deck, s.src.file, s.src.line) else { continue };
        out.push_str(&keyword_with(b, "ELSET", &s.elset));
        out.push('\n');
        if matches!(&s.kind, SectionKind::Spring { dofs, .. } if dofs.is_empty()) {
            // a SPRINGA's first data line is blank (Abaqus reads the stiffness from the second)
            out.push('\n');
        }
        for d in data_of.get(&(s.src.file, s.src.line)).copied().unwrap_or_default() {
            push_line(&mut out, &deck.files[d.file].lines[d.line].text);
        }
    }
    for eq in &flat.equations {
        let _ = writeln!(out, "*EQUATION\n{}", eq.len());
        for (k, (n, d, c)) in eq.iter().enumerate() {
            let _ = write!(out, "{}{n}, {d}, {}", if k % 4 == 0 { "" } else { ", " }, format_like("0.", *c));
            if k % 4 == 3 || k + 1 == eq.len() {
                out.push('\n');
            }
        }
    }
    for (kind, nodes) in &flat.mpcs {
        let _ = write!(out, "*MPC\n{kind}, ");
        write_ids(&mut out, nodes.iter().copied());
    }
    write_couplings(deck, flat, &mut out);
    write_ties(deck, flat, &mut out, &mut omitted);
    if !flat.normals.is_empty() {
        out.push_str("*NORMAL\n");
        for (e, n, v) in &flat.normals {
            let _ = writeln!(out, "{e}, {n}, {}, {}, {}", format_like("0.", v[0]), format_like("0.", v[1]), format_like("0.", v[2]));
        }
    }
    // Blocks inside parts/instances/the assembly that are not regenerated above.
    const REGENERATED: &[&str] = &[
        "NODE",
        "ELEMENT",
        "NSET",
        "ELSET",
        "EQUATION",
        "MPC",
        "NORMAL",
        "TIE",
        "SURFACE",
        "RIGIDBODY",
        "COUPLING",
        "KINEMATIC",
        "DISTRIBUTING",
        "KINEMATICCOUPLING",
        "PART",
        "ENDPART",
        "INSTANCE",
        "ENDINSTANCE",
        "ASSEMBLY",
        "ENDASSEMBLY",
    ];
    let scoped = deck.scoped_statements();
    let mut left_out: std::collections::BTreeMap<String, (usize, String)> = Default::default();
    for &(s, scope) in &scoped {
        let b = deck.block(s);
        let name = b.keyword.name.as_str();
        let is_section = (name.ends_with("SECTION") || name == "SPRING") && b.keyword.has("ELSET");
        if scope == Scope::InPart && !REGENERATED.contains(&name) && !is_section {
            let e = left_out.entry(name.to_string()).or_insert((0, deck.location(s.file, b.line).to_string()));
            e.0 += 1;
        }
    }
    for (kw, (count, first)) in left_out {
        omitted.push(format!("*{kw} x{count} (first at {first})"));
    }
    // Top-level blocks outside parts, the assembly and steps (materials, ...).
    let relabel = Relabel::new(flat);
    for &(s, scope) in &scoped {
        let b = deck.block(s);
        let name = b.keyword.name.as_str();
        if scope == Scope::TopLevel && !matches!(name, "HEADING" | "PARAMETER") && !leave_out.contains(&name) {
            emit_block(&mut out, deck, s.file, b, block_range(&deck.files[s.file], s.block), Some(&relabel));
        }
    }
    omitted.extend(relabel.unresolved.into_inner());
    if !omitted.is_empty() {
        let mut head = String::from("** Not carried over to the flat deck:\n");
        for o in &omitted {
            let _ = writeln!(head, "**   {o}");
        }
        out.insert_str(out.find('\n').map_or(0, |p| p + 1), &head);
    }
    (out, omitted)
}
