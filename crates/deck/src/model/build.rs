//! Walk the deck's blocks in document order and fill the typed [`Model`], tracking the scope
//! (top level, part, instance, assembly), the current material and the current step.

use super::elements::{allows_node_zero, expected_nodes};
use super::records::{self, element_records, err, id, int, line_records, real, set_items, Rec};
use super::steps;
use super::*;
use crate::deck::{DataLine, LogicalBlock};
use crate::error::{clip, DeckError, ErrorKind, Warning, QUOTE_MAX};
use crate::lex;
use crate::parse::Dialect;
use crate::syntax::Keyword;
use crate::Deck;
use std::collections::HashMap;

mod generate;

#[derive(Clone, Copy, PartialEq)]
enum Scope {
    Top,
    Part(usize),
    Instance(usize),
}

const MATERIAL_OPTIONS: &[&str] = &[
    "ELASTIC",
    "DENSITY",
    "EXPANSION",
    "CONDUCTIVITY",
    "SPECIFICHEAT",
    "PLASTIC",
    "CYCLICHARDENING",
    "CREEP",
    "DEFORMATIONPLASTICITY",
    "HYPERELASTIC",
    "HYPERFOAM",
    "USERMATERIAL",
    "DEPVAR",
    "USERDEFINEDFIELD",
    "DAMPING",
    "ELECTRICALCONDUCTIVITY",
    "MAGNETICPERMEABILITY",
    "FLUIDCONSTANTS",
    "SPECIFICGASCONSTANT",
    "VISCOELASTIC",
    "DAMAGEINITIATION",
    "DAMAGEEVOLUTION",
    "LATENTHEAT",
    "FAILSTRESS",
    "CONCRETE",
];

const MODELLED: &[&str] = &[
    "NODE",
    "ELEMENT",
    "NSET",
    "ELSET",
    "SHELLSECTION",
    "BEAMSECTION",
    "BEAMGENERALSECTION",
    "MATERIAL",
    "ELASTIC",
    "DENSITY",
    "NORMAL",
    "TIE",
    "EQUATION",
    "MPC",
    "SURFACE",
    "STEP",
    "ENDSTEP",
    "PART",
    "ENDPART",
    "INSTANCE",
    "ENDINSTANCE",
    "ASSEMBLY",
    "ENDASSEMBLY",
    "HEADING",
    "NODALTHICKNESS",
    "INCLUDE",
    "BOUNDARY",
    "CLOAD",
    "NODEPRINT",
    "COUPLING",
    "KINEMATIC",
    "DISTRIBUTING",
    "KINEMATICCOUPLING",
    "RIGIDBODY",
    "SPRING",
    "CONNECTORSECTION",
    "TRANSFORM",
];

/// Keywords without data lines: data spliced into them from an `*INCLUDE` is read by nothing.
const NO_DATA: &[&str] = &["MATERIAL", "PART", "ENDPART", "ENDINSTANCE", "ASSEMBLY", "ENDASSEMBLY", "STEP", "ENDSTEP"];

struct Builder<'d> {
    deck: &'d Deck,
    model: Model,
    scope: Scope,
    material: Option<usize>,
    step: Option<usize>,
    /// (scope, label) → where it was defined and its index in the scope's list.
    seen_nodes: HashMap<(usize, i64), (Src, usize)>,
    seen_elements: HashMap<(usize, i64), (Src, usize)>,
    warnings: Vec<Warning>,
    /// `*USER ELEMENT, TYPE=…, NODES=…`: node count by upper-cased type.
    user_elements: HashMap<String, usize>,
    /// The `*SYSTEM` block in effect for following `*NODE` data.
    system: Option<Src>,
    /// The `*COUPLING` just read, which its `*KINEMATIC`/`*DISTRIBUTING` option completes.
    coupling: Option<usize>,
}

fn scope_key(s: Scope) -> usize {
    match s {
        Scope::Top => 0,
        Scope::Part(p) => 1 + 2 * p,
        Scope::Instance(i) => 2 + 2 * i,
    }
}

/// Build the typed view of `deck`.
pub fn build_model(deck: &Deck) -> Result<Model, DeckError> {
    let mut b = Builder {
        deck,
        model: Model::default(),
        scope: Scope::Top,
        material: None,
        step: None,
        seen_nodes: HashMap::new(),
        seen_elements: HashMap::new(),
        warnings: Vec::new(),
        user_elements: HashMap::new(),
        system: None,
        coupling: None,
    };
    let order = deck.read_order();
    if let Some(d) = order.outside.iter().find(|d| d.file != 0) {
        return Err(not_deck_text(deck, d));
    }
    // ccx and Abaqus read `*USER ELEMENT` wherever it stands; its node count decides how
    // `*ELEMENT` records of that type are read, so it is taken first.
    for lb in order.blocks.iter().filter(|lb| deck.block(lb.stmt).keyword.name == "USERELEMENT") {
        let block = deck.block(lb.stmt);
        b.user_element(&block.keyword, Src { file: lb.stmt.file, line: block.line })?;
    }
    let n = order.blocks.len();
    for (k, lb) in order.blocks.iter().enumerate() {
        b.statement(lb, k + 1 == n)?;
    }
    b.model.warnings = b.warnings;
    Ok(b.model)
}

fn not_deck_text(deck: &Deck, d: &DataLine) -> DeckError {
    let line = clip(deck.files[d.file].lines[d.line].as_str().trim(), QUOTE_MAX);
    DeckError::at(deck.location(d.file, d.line), ErrorKind::NotDeckText { line })
}

impl<'d> Builder<'d> {
    fn mesh(&mut self) -> &mut Mesh {
        match self.scope {
            Scope::Top => &mut self.model.top,
            Scope::Part(p) => &mut self.model.parts[p].mesh,
            Scope::Instance(i) => &mut self.model.instances[i].mesh,
        }
    }

    fn statement(&mut self, lb: &LogicalBlock, at_end: bool) -> Result<(), DeckError> {
        let deck = self.deck;
        let s = lb.stmt;
        let block = deck.block(s);
        let kw = &block.keyword;
        let src = Src { file: s.file, line: block.line };
        let name = kw.name.as_str();
        *self.model.keyword_counts.entry(name.to_string()).or_default() += 1;
        self.model.keyword_names.entry(name.to_string()).or_insert_with(|| kw.display_name());
        if NO_DATA.contains(&name) {
            if let Some(d) = lb.data.iter().find(|d| d.file != s.file) {
                return Err(not_deck_text(deck, d));
            }
        }
        if let Some(st) = self.step {
            if name == "ENDSTEP" {
                self.step = None;
            } else {
                if let Some(item) = self.step_item(kw, &line_records(deck, &lb.data), src) {
                    self.model.steps[st].items.push(item);
                }
                self.model.steps[st].keywords.push(name.to_string());
                self.model.steps[st].keyword_sites.push(src);
                if !MODELLED.contains(&name) {
                    *self.model.unmodelled.entry(name.to_string()).or_default() += 1;
                }
            }
            return Ok(());
        }
        if !MATERIAL_OPTIONS.contains(&name) {
            self.material = None;
        }
        let coupling = self.coupling.take();
        if matches!(name, "NODE" | "ELEMENT" | "NSET" | "ELSET" | "EQUATION") && kw.has("INPUT") {
            return Err(err(deck, src, ErrorKind::InputParamUnsupported { keyword: kw.raw_name.trim().to_string() }));
        }
        let recs = || line_records(deck, &lb.data);
        match name {
            "NODE" => self.nodes(kw, recs(), src)?,
            "ELEMENT" => {
                let t = kw.value("TYPE").unwrap_or("").to_ascii_uppercase();
                let need = expected_nodes(&t).or_else(|| self.user_elements.get(&t).copied()).map(|n| n + 1);
                let recs = element_records(deck, &lb.data, need, at_end)?;
                self.elements(kw, &t, need, recs, src)?;
            }
            "USERELEMENT" => self.unmodelled(name, src),
            "BOUNDARY" | "CLOAD" => {
                if let Some(item) = self.step_item(kw, &recs(), src) {
                    self.model.initial.push(item);
                }
            }
            "TRANSFORM" => match steps::transform(deck, kw, &recs(), src) {
                Ok(t) => self.model.transforms.push(t),
                Err(e) => self.unreadable(e),
            },
            // the deck is read with the values in place (crate::parameters)
            "PARAMETER" => {}
            "NGEN" => self.node_generation(kw, recs(), src)?,
            "NFILL" => self.node_fill(kw, recs(), src)?,
            "ELGEN" => self.element_generation(kw, recs(), src)?,
            "NCOPY" | "NMAP" | "ELCOPY" => {
                let what = "generating nodes or elements";
                return Err(err(
                    deck,
                    src,
                    ErrorKind::Invalid(format!("*{} ({what}) is not supported; expand it into plain data first", kw.raw_name.trim())),
                ));
            }
            "SYSTEM" => {
                let defines = recs().iter().any(|r| r.fields.iter().any(|f| !f.is_empty()));
                self.system = defines.then_some(src);
                self.unmodelled(name, src);
            }
            "NSET" | "ELSET" => {
                let set_name = kw.value(name).unwrap_or("").to_ascii_uppercase();
                if set_name.is_empty() {
                    return Err(err(deck, src, ErrorKind::Invalid(format!("*{} without {name}=", kw.raw_name.trim()))));
                }
                let what = if name == "NSET" { "node" } else { "element" };
                let items = set_items(deck, &recs(), kw.generates(deck.options.dialect), what)?;
                let instance = kw.value("INSTANCE").map(str::to_ascii_uppercase);
                let def = SetDef { name: set_name, instance, items, src };
                if name == "NSET" {
                    self.mesh().nsets.push(def)
                } else {
                    self.mesh().elsets.push(def)
                }
            }
            "SHELLSECTION" | "BEAMSECTION" | "BEAMGENERALSECTION" => self.section(kw, name, recs(), src)?,
            "SPRING" => {
                let def = couplings::spring(deck, kw, &recs(), src)?;
                self.mesh().sections.push(def);
            }
            "CONNECTORSECTION" => {
                let def = couplings::connector_section(kw, &recs(), src);
                self.mesh().sections.push(def);
            }
            "COUPLING" => {
                let def = couplings::coupling(kw, src);
                self.mesh().couplings.push(def);
                self.coupling = Some(self.mesh().couplings.len() - 1);
            }
            "KINEMATIC" | "DISTRIBUTING" => {
                let Some(c) = coupling else {
                    return Err(err(deck, src, ErrorKind::Invalid(format!("*{} must follow a *COUPLING", kw.raw_name.trim()))));
                };
                let dofs = couplings::coupling_dofs(deck, &recs())?;
                let def = &mut self.mesh().couplings[c];
                def.dofs = dofs;
                if name == "DISTRIBUTING" {
                    def.kind = CouplingKind::Distributing;
                    def.weighting = kw
                        .value("WEIGHTINGMETHOD")
                        .filter(|w| !w.trim().eq_ignore_ascii_case("UNIFORM"))
                        .map(|w| w.trim().to_ascii_uppercase());
                }
            }
            "RIGIDBODY" => {
                let def = couplings::rigid_body(kw, src);
                self.mesh().couplings.push(def);
            }
            "KINEMATICCOUPLING" => {
                let defs = couplings::kinematic_coupling(deck, kw, &recs())?;
                self.mesh().couplings.extend(defs);
            }
            n if n.ends_with("SECTION") && kw.has("ELSET") => {
                let elset = kw.value("ELSET").unwrap_or("").to_ascii_uppercase();
                let material = kw.value("MATERIAL").map(str::to_string);
                self.mesh().sections.push(SectionDef { kind: SectionKind::Other(n.to_string()), elset, material, src });
                *self.model.unmodelled.entry(n.to_string()).or_default() += 1;
            }
            "MATERIAL" => {
                let mname = kw.value("NAME").unwrap_or("").to_string();
                self.model.materials.push(MaterialDef { name: mname, elastic: None, density: None, other: vec![], src });
                self.material = Some(self.model.materials.len() - 1);
            }
            n if MATERIAL_OPTIONS.contains(&n) => self.material_option(kw, n, recs(), src)?,
            "NORMAL" => {
                for r in recs() {
                    let f = |k: usize| r.fields.get(k).copied().unwrap_or("");
                    let element = id(deck, r.src, f(0), "element")?;
                    let node = id(deck, r.src, f(1), "node")?;
                    let n = [real(deck, r.src, f(2), "normal")?, real(deck, r.src, f(3), "normal")?, real(deck, r.src, f(4), "normal")?];
                    self.mesh().normals.push(NormalDef { element, node, n, src: r.src });
                }
            }
            "SURFACE" => {
                let sname = kw.value("NAME").unwrap_or("").to_ascii_uppercase();
                let node_based = kw.value("TYPE").is_some_and(|t| t.eq_ignore_ascii_case("NODE"));
                let items = recs()
                    .iter()
                    .filter_map(|r| {
                        let f0 = *r.fields.first()?;
                        let item = match (lex::parse_int(f0), lex::instance_label(f0)) {
                            (Ok(v), _) => SetItem::Id(v),
                            (_, Some((inst, label))) => SetItem::InstanceId(inst, label),
                            _ => SetItem::Name(lex::squeeze(f0).to_ascii_uppercase()),
                        };
                        Some((item, r.fields.get(1).map(|s| lex::squeeze(s).to_ascii_uppercase()).unwrap_or_default()))
                    })
                    .collect();
                self.mesh().surfaces.push(SurfaceDef { name: sname, node_based, items, src });
            }
            "TIE" => {
                let tname = kw.value("NAME").unwrap_or("").to_string();
                let position_tolerance = match kw.value("POSITIONTOLERANCE") {
                    Some(v) => Some(real(deck, src, v, "POSITION TOLERANCE")?),
                    None => None,
                };
                let adjust = kw.value("ADJUST").is_some_and(|v| v.eq_ignore_ascii_case("YES"));
                let pairs = recs()
                    .iter()
                    .filter(|r| r.fields.len() >= 2)
                    .map(|r| (lex::squeeze(r.fields[0]).to_ascii_uppercase(), lex::squeeze(r.fields[1]).to_ascii_uppercase()))
                    .collect();
                let no_rotation = kw.has("NOROTATION");
                self.mesh().ties.push(TieDef { name: tname, pairs, position_tolerance, adjust, no_rotation, src });
            }
            "EQUATION" => self.equations(recs())?,
            "MPC" => {
                for r in recs() {
                    let Some(kind) = r.fields.first() else { continue };
                    let nodes =
                        r.fields[1..].iter().filter(|f| !f.is_empty()).map(|f| node_ref(deck, r.src, f)).collect::<Result<_, _>>()?;
                    self.mesh().mpcs.push(MpcDef { kind: kind.to_ascii_uppercase(), nodes, src: r.src });
                }
            }
            "NODALTHICKNESS" => {
                for r in recs() {
                    let f0 = r.fields.first().copied().unwrap_or("");
                    let item = if lex::looks_integer(f0) {
                        SetItem::Id(id(deck, r.src, f0, "node")?)
                    } else {
                        SetItem::Name(lex::squeeze(f0).to_ascii_uppercase())
                    };
                    let thickness = real(deck, r.src, r.fields.get(1).copied().unwrap_or(""), "thickness")?;
                    self.mesh().nodal_thickness.push(NodalThicknessDef { item, thickness, src: r.src });
                }
            }
            "STEP" => {
                let nlgeom = kw.value("NLGEOM").is_some_and(|v| v.eq_ignore_ascii_case("YES"));
                self.model.steps.push(StepDef {
                    name: kw.value("NAME").map(str::to_string),
                    src,
                    keywords: vec![],
                    keyword_sites: vec![],
                    nlgeom,
                    items: vec![],
                });
                self.step = Some(self.model.steps.len() - 1);
            }
            "PART" => {
                let pname = kw.value("NAME").unwrap_or("").to_ascii_uppercase();
                self.model.parts.push(PartDef { name: pname, mesh: Mesh::default(), src });
                self.scope = Scope::Part(self.model.parts.len() - 1);
            }
            "INSTANCE" => {
                let iname = kw.value("NAME").unwrap_or("").to_ascii_uppercase();
                let part = kw.value("PART").unwrap_or("").to_ascii_uppercase();
                if kw.has("LIBRARY") || part.is_empty() {
                    let why = if kw.has("LIBRARY") { "imports a part from another analysis (LIBRARY=)" } else { "has no PART=" };
                    return Err(err(
                        deck,
                        src,
                        ErrorKind::Invalid(format!("*{} {iname} {why}; that is not supported", kw.raw_name.trim())),
                    ));
                }
                let transform = self.transform(&recs())?;
                self.model.instances.push(InstanceDef { name: iname, part, transform, mesh: Mesh::default(), src });
                self.scope = Scope::Instance(self.model.instances.len() - 1);
            }
            "ASSEMBLY" => {
                self.model.assembly = Some(kw.value("NAME").unwrap_or("").to_ascii_uppercase());
                self.scope = Scope::Top;
            }
            "ENDPART" | "ENDINSTANCE" | "ENDASSEMBLY" => self.scope = Scope::Top,
            "HEADING" | "ENDSTEP" => {}
            other => self.unmodelled(other, src),
        }
        Ok(())
    }

    fn unmodelled(&mut self, name: &str, src: Src) {
        *self.model.unmodelled.entry(name.to_string()).or_default() += 1;
        self.model.unmodelled_sites.entry(name.to_string()).or_insert(src);
    }

    /// Typed step data of a block; a block that does not read is kept as
    /// [`steps::StepItem::Unreadable`] with a warning.
    fn step_item(&mut self, kw: &Keyword, recs: &[Rec<'_>], src: Src) -> Option<steps::StepItem> {
        match steps::step_item(self.deck, kw, recs, src) {
            Ok(item) => item,
            Err(e) => {
                self.warnings.push(Warning {
                    location: e.location.clone(),
                    message: format!("{} (a solver that needs this block refuses the deck)", e.kind),
                });
                Some(steps::StepItem::Unreadable(e))
            }
        }
    }

    fn unreadable(&mut self, e: DeckError) {
        self.warnings.push(Warning {
            location: e.location.clone(),
            message: format!("{} (a solver that needs this block refuses the deck)", e.kind),
        });
        self.model.initial.push(steps::StepItem::Unreadable(e));
    }

    /// Record the node count of a user element type, so its `*ELEMENT` lines are read whole.
    fn user_element(&mut self, kw: &Keyword, src: Src) -> Result<(), DeckError> {
        let deck = self.deck;
        let t = kw.value("TYPE").unwrap_or("").to_ascii_uppercase();
        let Some(n) = kw.value("NODES") else {
            return Err(err(deck, src, ErrorKind::Invalid("*USER ELEMENT without NODES=".into())));
        };
        let n = int(deck, src, n, "NODES of *USER ELEMENT")?;
        if t.is_empty() || !(1..=10_000).contains(&n) {
            return Err(err(deck, src, ErrorKind::Invalid(format!("*USER ELEMENT needs TYPE= and NODES= in 1..=10000 (got NODES={n})"))));
        }
        self.user_elements.insert(t, n as usize);
        Ok(())
    }

    /// Refuse node data in axes other than global Cartesian (read as Cartesian, the geometry
    /// would be silently wrong).
    fn check_node_axes(&self, kw: &Keyword, src: Src) -> Result<(), DeckError> {
        let deck = self.deck;
        if let Some(sys) = kw.value("SYSTEM").map(str::to_ascii_uppercase).filter(|v| v != "R") {
            return Err(err(deck, src, ErrorKind::NodeSystem { system: clip(&sys, QUOTE_MAX) }));
        }
        if let Some(sys) = self.system {
            return Err(err(deck, sys, ErrorKind::LocalSystem { node_block: deck.location(src.file, src.line) }));
        }
        Ok(())
    }

    fn nodes(&mut self, kw: &Keyword, recs: Vec<Rec<'_>>, src: Src) -> Result<(), DeckError> {
        let deck = self.deck;
        self.check_node_axes(kw, src)?;
        let mut ids = Vec::with_capacity(recs.len());
        for r in recs {
            // `id` alone is accepted (ccx: coordinates 0; planestress3 in the ccx suite).
            if r.fields.is_empty() {
                continue;
            }
            let nid = id(deck, r.src, r.fields[0], "node")?;
            let mut xyz = [0.0; 3];
            for (k, c) in xyz.iter_mut().enumerate() {
                if let Some(f) = r.fields.get(k + 1) {
                    *c = real(deck, r.src, f, "node coordinate")?;
                }
            }
            let coord_fields = (r.fields.len() - 1).min(3);
            self.put_node(NodeDef { id: nid, xyz, src: r.src, coord_fields, generated: false });
            ids.push(SetItem::Id(nid));
        }
        if let Some(set) = kw.value("NSET") {
            self.mesh().nsets.push(SetDef { name: set.to_ascii_uppercase(), instance: None, items: ids, src });
        }
        Ok(())
    }

    /// A node into the current scope: Abaqus and ccx take the last definition of a label.
    fn put_node(&mut self, def: NodeDef) {
        let key = (scope_key(self.scope), def.id);
        match self.seen_nodes.get(&key).copied() {
            Some((first, i)) => {
                self.warn_redefined("node", def.id, def.src, first);
                self.seen_nodes.insert(key, (def.src, i));
                self.mesh().nodes[i] = def;
            }
            None => {
                let i = self.mesh().nodes.len();
                self.seen_nodes.insert(key, (def.src, i));
                self.mesh().nodes.push(def);
            }
        }
    }

    fn put_element(&mut self, def: ElementDef) {
        let key = (scope_key(self.scope), def.id);
        match self.seen_elements.get(&key).copied() {
            Some((first, i)) => {
                self.warn_redefined("element", def.id, def.src, first);
                self.seen_elements.insert(key, (def.src, i));
                self.mesh().elements[i] = def;
            }
            None => {
                let i = self.mesh().elements.len();
                self.seen_elements.insert(key, (def.src, i));
                self.mesh().elements.push(def);
            }
        }
    }

    fn elements(&mut self, kw: &Keyword, t: &str, need: Option<usize>, recs: Vec<Rec<'_>>, src: Src) -> Result<(), DeckError> {
        let deck = self.deck;
        if t.is_empty() {
            return Err(err(deck, src, ErrorKind::Invalid("*ELEMENT without TYPE=".into())));
        }
        let zero_ok = allows_node_zero(t);
        let mut ids = Vec::with_capacity(recs.len());
        for r in recs {
            let eid = id(deck, r.src, r.fields.first().copied().unwrap_or(""), "element")?;
            let mut nodes = Vec::with_capacity(r.fields.len().saturating_sub(1));
            let mut instance_nodes = Vec::new();
            for f in r.fields[1..].iter().filter(|f| !f.is_empty()) {
                let qualified = lex::instance_label(f).filter(|_| self.scope == Scope::Top);
                let n = match qualified {
                    Some((inst, label)) => {
                        instance_nodes.push((nodes.len(), inst));
                        label
                    }
                    None => int(deck, r.src, f, "node id")?,
                };
                if !(n == 0 && zero_ok) && (n <= 0 || n > records::MAX_ID) {
                    return Err(err(deck, r.src, ErrorKind::IdOutOfRange { what: "node", id: n }));
                }
                nodes.push(n);
            }
            if let Some(need) = need {
                // ccx reads the first `need - 1` nodes and ignores extra entries (suite decks
                // beampsensfreq, dloadlinI give C3D8 ten nodes); Abaqus rejects them. Either
                // way it is said, never silent.
                if nodes.len() > need - 1 && deck.options.dialect == Dialect::Calculix {
                    self.warnings.push(Warning {
                        location: Some(deck.location(r.src.file, r.src.line)),
                        message: format!("element {eid} of type {t} lists {} nodes; ccx uses the first {}", nodes.len(), need - 1),
                    });
                    nodes.truncate(need - 1);
                }
                if nodes.len() != need - 1 {
                    let k = ErrorKind::WrongNodeCount { element: eid, type_name: t.to_string(), expected: need - 1, got: nodes.len() };
                    return Err(err(deck, r.src, k));
                }
            } else {
                *self.model.unknown_element_types.entry(t.to_string()).or_default() += 1;
            }
            self.put_element(ElementDef { id: eid, type_name: t.to_string(), nodes, instance_nodes, src: r.src });
            ids.push(SetItem::Id(eid));
        }
        if let Some(set) = kw.value("ELSET") {
            self.mesh().elsets.push(SetDef { name: set.to_ascii_uppercase(), instance: None, items: ids, src });
        }
        Ok(())
    }

    fn warn_redefined(&mut self, what: &str, id: i64, at: Src, first: Src) {
        let deck = self.deck;
        self.warnings.push(Warning {
            location: Some(deck.location(at.file, at.line)),
            message: format!(
                "{what} {id} is defined again (earlier at {}); the last definition is used, as Abaqus does",
                deck.location(first.file, first.line)
            ),
        });
    }

    fn section(&mut self, kw: &Keyword, name: &str, recs: Vec<Rec<'_>>, src: Src) -> Result<(), DeckError> {
        let deck = self.deck;
        let elset = kw.value("ELSET").unwrap_or("").to_ascii_uppercase();
        let material = kw.value("MATERIAL").map(str::to_string);
        let first = recs.first();
        let kind = if name == "SHELLSECTION" {
            let composite = kw.has("COMPOSITE");
            let thickness = match first.and_then(|r| Some((r.src, *r.fields.first()?))) {
                Some((at, f)) if !composite => Some(real(deck, at, f, "shell thickness")?),
                _ => None,
            };
            let offset = match kw.value("OFFSET").map(str::to_ascii_uppercase).as_deref() {
                None => 0.0,
                Some("SPOS") => 0.5,
                Some("SNEG") => -0.5,
                Some(v) => real(deck, src, v, "OFFSET")?,
            };
            SectionKind::Shell { thickness, offset, composite }
        } else {
            let general = name == "BEAMGENERALSECTION";
            let section = kw.value("SECTION").unwrap_or(if general { "GENERAL" } else { "" }).to_ascii_uppercase();
            let dims = match first {
                Some(r) => r.fields.iter().map(|f| real(deck, r.src, f, "beam dimension")).collect::<Result<_, _>>()?,
                None => vec![],
            };
            let direction = match recs.get(1) {
                Some(r) if r.fields.len() >= 3 => Some([
                    real(deck, r.src, r.fields[0], "beam direction")?,
                    real(deck, r.src, r.fields[1], "beam direction")?,
                    real(deck, r.src, r.fields[2], "beam direction")?,
                ]),
                _ => None,
            };
            let elastic = match recs.get(2) {
                Some(r) if general && r.fields.len() >= 2 => {
                    Some((real(deck, r.src, r.fields[0], "Young's modulus")?, real(deck, r.src, r.fields[1], "shear modulus")?))
                }
                _ => None,
            };
            SectionKind::Beam { section, dims, direction, general, elastic }
        };
        self.mesh().sections.push(SectionDef { kind, elset, material, src });
        Ok(())
    }

    fn material_option(&mut self, kw: &Keyword, name: &str, recs: Vec<Rec<'_>>, src: Src) -> Result<(), DeckError> {
        let deck = self.deck;
        let Some(m) = self.material else {
            return Err(err(deck, src, ErrorKind::Invalid(format!("*{} outside a *MATERIAL", kw.raw_name.trim()))));
        };
        let first = recs.first().map(|r| (r.src, r.fields.clone()));
        let iso = kw.value("TYPE").is_none_or(|t| t.eq_ignore_ascii_case("ISO") || t.eq_ignore_ascii_case("ISOTROPIC"));
        match (name, first) {
            ("ELASTIC", Some((s, f))) if iso && f.len() >= 2 => {
                let e = real(deck, s, f[0], "Young's modulus")?;
                let nu = real(deck, s, f[1], "Poisson's ratio")?;
                self.model.materials[m].elastic = Some((e, nu));
            }
            ("DENSITY", Some((s, f))) if !f.is_empty() => {
                self.model.materials[m].density = Some(real(deck, s, f[0], "density")?);
            }
            _ => {
                let label = match kw.value("TYPE") {
                    Some(t) => format!("{name},TYPE={}", t.to_ascii_uppercase()),
                    None => name.to_string(),
                };
                self.model.materials[m].other.push(label);
            }
        }
        Ok(())
    }

    fn equations(&mut self, recs: Vec<Rec<'_>>) -> Result<(), DeckError> {
        let deck = self.deck;
        let mut it = recs.into_iter();
        while let Some(head) = it.next() {
            let n = int(deck, head.src, head.fields.first().copied().unwrap_or(""), "number of equation terms")?;
            if !(1..=10_000).contains(&n) {
                return Err(err(deck, head.src, ErrorKind::Invalid(format!("*EQUATION with {n} terms"))));
            }
            let mut terms = Vec::with_capacity(n as usize);
            while terms.len() < n as usize {
                let Some(r) = it.next() else {
                    return Err(err(
                        deck,
                        head.src,
                        ErrorKind::Invalid(format!("*EQUATION announces {n} terms, the data ends after {}", terms.len())),
                    ));
                };
                for t in r.fields.chunks(3) {
                    if t.len() < 3 {
                        return Err(err(deck, r.src, ErrorKind::Invalid("*EQUATION term needs node, dof, coefficient".into())));
                    }
                    let node = node_ref(deck, r.src, t[0])?;
                    let dof = int(deck, r.src, t[1], "degree of freedom")?;
                    if !(1..=8).contains(&dof) {
                        return Err(err(deck, r.src, ErrorKind::Invalid(format!("degree of freedom {dof} (must be 1..=8)"))));
                    }
                    terms.push((node, dof as u8, real(deck, r.src, t[2], "coefficient")?));
                }
            }
            self.mesh().equations.push(EquationDef { terms, src: head.src });
        }
        Ok(())
    }

    fn transform(&self, recs: &[Rec<'_>]) -> Result<Transform, DeckError> {
        let deck = self.deck;
        let mut t = Transform::default();
        let v = |r: &Rec<'_>, k: usize| real(deck, r.src, r.fields.get(k).copied().unwrap_or(""), "instance placement");
        if let Some(r) = recs.first() {
            t.translation = [v(r, 0)?, v(r, 1)?, v(r, 2)?];
        }
        if let Some(r) = recs.get(1) {
            t.rotation = Some(([v(r, 0)?, v(r, 1)?, v(r, 2)?], [v(r, 3)?, v(r, 4)?, v(r, 5)?], v(r, 6)?));
        }
        Ok(t)
    }
}

/// `12` or `Instance.12` (assembly-level constraints); a set name is kept as id 0 with the
/// name in `instance` prefixed by `@` so that flattening can report it.
fn node_ref(deck: &Deck, src: Src, field: &str) -> Result<NodeRef, DeckError> {
    if lex::looks_integer(field) {
        return Ok(NodeRef { instance: None, id: id(deck, src, field, "node")? });
    }
    if let Some((inst, n)) = field.rsplit_once('.') {
        if lex::looks_integer(n.trim()) {
            return Ok(NodeRef { instance: Some(lex::squeeze(inst).to_ascii_uppercase()), id: id(deck, src, n.trim(), "node")? });
        }
    }
    Ok(NodeRef { instance: Some(format!("@{}", lex::squeeze(field).to_ascii_uppercase())), id: 0 })
}
