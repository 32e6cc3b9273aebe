//! From a parsed deck to the plain-array [`FeModel`] the solvers and the geometry use
//! (flattened: global ids, instance transforms applied; dense index = flat node order).

use crate::deck::flat::FlatModel;
use crate::deck::model::steps::StepItem;
use crate::deck::model::{CouplingKind, SectionKind};
use crate::deck::{LoadedDeck, ParseOptions};
use crate::solver_choice::SolverKind;
use std::collections::HashMap;
use std::path::Path;
use twinmorph_solver_api::{
    BeamProfile, Coupling, CouplingKind as FeCouplingKind, Element, ElementFamily, FeModel, LinearConstraint, Material, Mpc, Property, Tie,
    UnsupportedFeature,
};

/// Why a deck's model cannot be used; the message names the file and line.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Deck(#[from] twinmorph_deck::DeckError),
    #[error("{0}")]
    Refused(String),
}

/// Model-definition keywords that change stiffness but are not part of the plain arrays.
const STIFFNESS_KEYWORDS: &[&str] = &[
    "CONTACTPAIR",
    "DISTRIBUTINGCOUPLING",
    "DASHPOT",
    "GAP",
    "USERELEMENT",
    "ORIENTATION",
    "PRETENSIONSECTION",
    "SURFACEINTERACTION",
    "CONTACT",
];

/// Contact and load-history keywords, plasticity and creep (the morph step is linear elastic;
/// ccx would go incremental), and Abaqus' print control (ccx cannot read `*PREPRINT`): the
/// morph needs none of them, so they are left out of the solver's model deck (they stay in
/// the written deck).
pub const MORPH_LEAVES_OUT: &[&str] = &[
    "PREPRINT",
    "PLASTIC",
    "CYCLICHARDENING",
    "CREEP",
    "CONTACTPAIR",
    "CONTACT",
    "CONTACTINCLUSIONS",
    "CONTACTEXCLUSIONS",
    "CONTACTPROPERTYASSIGNMENT",
    "CONTACTCONTROLS",
    "CONTACTINTERFERENCE",
    "AMPLITUDE",
];

/// The model definition's own BCs and loads (outside steps): the morph's load case replaces
/// them, so an external solver's model deck leaves them out too, with [`MORPH_LEAVES_OUT`].
pub const MODEL_LOADS: &[&str] = &["BOUNDARY", "CLOAD", "DLOAD", "DSLOAD"];

/// Kept in the model deck (their options nest under them) but inert once no pair uses them.
const INERT_WITHOUT_CONTACT: &[&str] = &["SURFACEINTERACTION"];

/// (file, line) of the first statement of keyword `k` (squeezed upper case) in the deck.
pub fn first_site(deck: &LoadedDeck, k: &str) -> Option<(usize, usize)> {
    let st = deck.deck.statements().into_iter().find(|st| deck.deck.block(*st).keyword.name == k)?;
    Some((st.file, deck.deck.block(st).line))
}

/// Takes what the morph leaves out ([`MORPH_LEAVES_OUT`], the deck's own steps) off the
/// model's unsupported features, and says so: one warning per keyword, at its first line.
pub fn leave_out_for_morph(deck: &LoadedDeck, fe: &mut FeModel) -> Vec<String> {
    let model = &deck.model;
    let mut said = Vec::new();
    for k in MORPH_LEAVES_OUT.iter().chain(&["STEP"]) {
        let Some(&count) = model.keyword_counts.get(*k).filter(|&&n| n > 0) else { continue };
        let site = model.unmodelled_sites.get(*k).map(|s| (s.file, s.line)).or_else(|| first_site(deck, k));
        let at = site.map(|(file, line)| format!("{}: ", deck.deck.location(file, line))).unwrap_or_default();
        let what = if *k == "STEP" { "the deck's own steps".to_string() } else { format!("*{}", model.keyword_name(k)) };
        said.push(format!("{at}{what} (x{count}) left out of the morph's load case; kept in the written deck"));
    }
    let loads: Vec<twinmorph_deck::model::Src> = model
        .initial
        .iter()
        .filter_map(|i| match i {
            StepItem::Boundary(b) => Some(b.src),
            StepItem::Cload(c) => Some(c.src),
            _ => None,
        })
        .collect();
    if let Some(first) = loads.first() {
        let at = deck.deck.location(first.file, first.line);
        let n = loads.len();
        said.push(format!(
            "{at}: the model definition's *BOUNDARY/*CLOAD (x{n}) left out of the morph's load case; kept in the written deck"
        ));
    }
    fe.unsupported.retain(|u| !MORPH_LEAVES_OUT.contains(&u.keyword.as_str()) && !INERT_WITHOUT_CONTACT.contains(&u.keyword.as_str()));
    said
}

/// Read a deck and keep it (for editing and writing) together with its [`FeModel`]. Dense
/// index `i` of the model is `deck.flat.nodes[i]`, global id `model.node_ids[i]`.
pub fn load_deck_and_model(path: &Path, opts: &ParseOptions) -> Result<(LoadedDeck, FeModel), ModelError> {
    let deck = LoadedDeck::load(path, opts)?;
    let fe = to_fe_model(&deck);
    Ok((deck, fe))
}

/// Dense index of each global node id.
pub fn dense_index(flat: &FlatModel) -> HashMap<i64, u32> {
    flat.nodes.iter().enumerate().map(|(i, n)| (n.id, i as u32)).collect()
}

/// Convert the flattened view of `d` to plain arrays.
pub fn to_fe_model(d: &LoadedDeck) -> FeModel {
    let flat = &d.flat;
    let index = dense_index(flat);
    let mut materials = materials(flat);
    let properties = properties(flat, &mut materials);
    // First section naming an element's elset wins (Abaqus rejects double assignment).
    let mut property_of: HashMap<i64, u32> = HashMap::new();
    for (pi, s) in flat.sections.iter().enumerate() {
        for &e in flat.elsets.get(&s.elset).map(Vec::as_slice).unwrap_or(&[]) {
            property_of.entry(e).or_insert(pi as u32);
        }
    }
    let elements = flat
        .elements
        .iter()
        .map(|e| Element {
            id: e.id,
            type_name: e.type_name.clone(),
            family: ElementFamily::of(&e.type_name),
            nodes: e.nodes.iter().filter_map(|n| index.get(n).copied()).collect(),
            property: property_of.get(&e.id).copied(),
        })
        .collect();
    let (mut equations, mpcs, ties) = constraints(flat, &index);
    let (couplings, rotation_rows, mut unsupported) = couplings(d, &index);
    equations.extend(rotation_rows);
    let nodal_thickness = (!flat.nodal_thickness.is_empty()).then(|| {
        let mut v = vec![None; flat.nodes.len()];
        for (n, t) in &flat.nodal_thickness {
            if let Some(&i) = index.get(n) {
                v[i as usize] = Some(*t);
            }
        }
        v
    });
    unsupported.extend(unmodelled_profiles(d, &properties));
    unsupported.extend(d.model.unmodelled_sites.iter().filter(|(k, _)| STIFFNESS_KEYWORDS.contains(&k.as_str())).map(|(k, src)| {
        UnsupportedFeature { keyword: k.clone(), location: d.deck.location(src.file, src.line).to_string(), instead: None }
    }));
    FeModel {
        node_ids: flat.nodes.iter().map(|n| n.id).collect(),
        coords: flat.nodes.iter().map(|n| n.xyz).collect(),
        elements,
        properties,
        materials,
        equations,
        mpcs,
        ties,
        couplings,
        nodal_thickness,
        unsupported,
    }
}

/// Beam sections of a profile the built-in solver has no constants for (BOX, PIPE …) that
/// some element uses, at their keyword lines: its refusal then names the line.
fn unmodelled_profiles(d: &LoadedDeck, properties: &[Property]) -> Vec<UnsupportedFeature> {
    let flat = &d.flat;
    flat.sections
        .iter()
        .zip(properties)
        .filter_map(|(s, p)| match p {
            Property::Beam { profile: BeamProfile::Other(name), .. } if flat.elsets.get(&s.elset).is_some_and(|e| !e.is_empty()) => {
                let location = d.deck.location(s.src.file, s.src.line).to_string();
                Some(UnsupportedFeature { keyword: format!("a beam section of profile {name}"), location, instead: None })
            }
            _ => None,
        })
        .collect()
}

/// Why ccx 2.20 cannot run a `*DISTRIBUTING` on a node-based surface.
const CCX_NEEDS_FACES: &str = "ccx 2.20 needs an element-face surface";

/// The deck's couplings and rigid bodies on dense indices; a `ROT NODE`'s translations become
/// equations for its reference node's rotations. One that does not resolve is unsupported.
fn couplings(d: &LoadedDeck, index: &HashMap<i64, u32>) -> (Vec<Coupling>, Vec<LinearConstraint>, Vec<UnsupportedFeature>) {
    let (mut out, mut rows, mut refused) = (Vec::new(), Vec::new(), Vec::new());
    let dense = |ids: &[i64]| -> Vec<u32> { ids.iter().filter_map(|n| index.get(n).copied()).collect() };
    for c in &d.flat.couplings {
        let location = d.deck.location(c.src.file, c.src.line).to_string();
        let what = if c.kind == CouplingKind::RigidBody { "RIGID BODY" } else { "COUPLING" };
        if let Some(why) = c.unresolved.first() {
            // ccx 2.20 cannot run a node-surface *DISTRIBUTING either: Abaqus is the one left
            let instead = (c.kind == CouplingKind::Distributing && c.node_surface)
                .then(|| format!("use `--solver abaqus` for this model ({CCX_NEEDS_FACES} here)"));
            refused.push(UnsupportedFeature { keyword: format!("{what} whose {why}"), location, instead });
            continue;
        }
        let mut nodes = dense(&c.nodes);
        let reference = match c.reference.and_then(|r| index.get(&r).copied()) {
            Some(r) => r,
            None if !nodes.is_empty() => nodes.remove(0),
            None => continue,
        };
        let rotation = c.rotation_node.and_then(|r| index.get(&r).copied());
        if let Some(rot) = rotation {
            rows.extend((0..3u8).map(|k| LinearConstraint { terms: vec![(reference, 4 + k, 1.0), (rot, 1 + k, -1.0)] }));
        }
        let kind = if c.kind == CouplingKind::Distributing { FeCouplingKind::Distributing } else { FeCouplingKind::Kinematic };
        let rigid_body = c.kind == CouplingKind::RigidBody;
        out.push(Coupling { kind, reference, nodes, pinned: dense(&c.pinned), dofs: c.dofs.clone(), rigid_body, rotation, location });
    }
    (out, rows, refused)
}

fn materials(flat: &FlatModel) -> Vec<Material> {
    flat.materials
        .iter()
        .map(|m| Material {
            name: m.name.clone(),
            young: m.elastic.map(|e| e.0),
            poisson: m.elastic.map(|e| e.1),
            other_behaviours: m.other.clone(),
        })
        .collect()
}

/// One property per deck section, in deck order. A general beam section that carries its own
/// E and G (no `MATERIAL=`) gets a material of its own, appended to `materials`.
fn properties(flat: &FlatModel, materials: &mut Vec<Material>) -> Vec<Property> {
    let named = materials.len();
    let mut material_of = |name: &Option<String>, own: Option<(f64, f64)>, elset: &str| -> Option<u32> {
        if let Some(n) = name {
            return materials[..named].iter().position(|m| m.name.eq_ignore_ascii_case(n)).map(|i| i as u32);
        }
        let (young, shear) = own?;
        let poisson = young / (2.0 * shear) - 1.0;
        let name = format!("the *BEAM GENERAL SECTION on {elset}");
        materials.push(Material { name, young: Some(young), poisson: Some(poisson), other_behaviours: Vec::new() });
        Some(materials.len() as u32 - 1)
    };
    flat.sections
        .iter()
        .map(|s| match &s.kind {
            SectionKind::Shell { thickness, offset, composite } => Property::Shell {
                thickness: thickness.unwrap_or(0.0),
                material: material_of(&s.material, None, &s.elset),
                offset: *offset,
                opaque: *composite || thickness.is_none(),
                elset: s.elset.clone(),
            },
            SectionKind::Beam { section, dims, direction, general, elastic } => {
                let g = |k: usize| dims.get(k).copied().unwrap_or(0.0);
                let profile = match section.as_str() {
                    "RECT" => BeamProfile::Rect { a: g(0), b: g(1) },
                    "CIRC" => BeamProfile::Circ { r: g(0) },
                    "PIPE" => BeamProfile::Pipe { r: g(0), t: g(1) },
                    "GENERAL" if *general => BeamProfile::General { area: g(0), i11: g(1), i12: g(2), i22: g(3), j: g(4) },
                    other => BeamProfile::Other(other.to_string()),
                };
                let material = material_of(&s.material, *elastic, &s.elset);
                Property::Beam { profile, material, orientation: *direction, elset: s.elset.clone() }
            }
            SectionKind::Spring { dofs, stiffness } => {
                Property::Spring { dofs: dofs.clone(), stiffness: *stiffness, elset: s.elset.clone() }
            }
            SectionKind::Connector { types } => Property::Connector { types: types.clone(), elset: s.elset.clone() },
            SectionKind::Other(k) => Property::Other { keyword: k.clone(), elset: s.elset.clone() },
        })
        .collect()
}

/// The deck's `*EQUATION`s, `*MPC`s and `*TIE`s on dense node indices.
fn constraints(flat: &FlatModel, index: &HashMap<i64, u32>) -> (Vec<LinearConstraint>, Vec<Mpc>, Vec<Tie>) {
    let dense = |ids: &[i64]| -> Vec<u32> { ids.iter().filter_map(|n| index.get(n).copied()).collect() };
    let equations = flat
        .equations
        .iter()
        .map(|t| LinearConstraint { terms: t.iter().filter_map(|(n, d, c)| Some((*index.get(n)?, *d, *c))).collect() })
        .collect();
    let mpcs = flat
        .mpcs
        .iter()
        .map(|(kind, nodes)| {
            let n = dense(nodes);
            match (kind.as_str(), n.as_slice()) {
                ("BEAM", [a, b]) => Mpc::Beam { nodes: [*a, *b] },
                ("PIN", [a, b]) => Mpc::Pin { nodes: [*a, *b] },
                ("TIE", _) => Mpc::Tie { nodes: n },
                _ => Mpc::Other { kind: kind.clone(), nodes: n },
            }
        })
        .collect();
    let ties = flat
        .ties
        .iter()
        .map(|t| Tie {
            name: t.name.clone(),
            slave_nodes: dense(&t.slave_nodes),
            master_faces: t.master_faces.iter().map(|f| dense(f)).collect(),
            position_tolerance: t.position_tolerance,
            adjust: t.adjust,
            no_rotation: t.no_rotation,
        })
        .collect();
    (equations, mpcs, ties)
}

/// What the built-in solver will refuse, found before a morph or solve starts: sections,
/// materials, element types (its `prepare`) and every element's geometry, reported as an input
/// error at the element's deck line rather than as a failed first iteration.
pub fn check_builtin_solvable(deck: &LoadedDeck, fe: &FeModel) -> Result<(), ModelError> {
    use twinmorph_builtin::BuiltinError;
    let located = |id: i64, what: &str| -> ModelError {
        ModelError::Refused(match deck.flat.elements.iter().find(|e| e.id == id) {
            Some(e) => format!("{}: element {id} ({}): {what}", deck.deck.location(e.src.file, e.src.line), e.type_name),
            None => format!("element {id}: {what}"),
        })
    };
    let root = deck.deck.location(0, 0).file;
    let flat = &deck.flat;
    let mut section_of: HashMap<i64, usize> = HashMap::new();
    for (si, sec) in flat.sections.iter().enumerate() {
        let at = deck.deck.location(sec.src.file, sec.src.line);
        if let Some(m) = &sec.material {
            if !flat.materials.iter().any(|d| d.name.eq_ignore_ascii_case(m)) {
                let message = format!("{at}: section on element set {} names material {m}, which no *MATERIAL defines", sec.elset);
                return Err(ModelError::Refused(message));
            }
        }
        let Some((_, ids)) = flat.elsets.iter().find(|(k, _)| k.eq_ignore_ascii_case(&sec.elset)) else { continue };
        for &id in ids {
            if let Some(prev) = section_of.insert(id, si) {
                if prev != si {
                    let p = &flat.sections[prev];
                    return Err(ModelError::Refused(format!(
                        "{at}: element {id} already has a section (element set {}, {}); an element takes one section",
                        p.elset,
                        deck.deck.location(p.src.file, p.src.line)
                    )));
                }
            }
        }
    }
    twinmorph_builtin::BuiltinSolver::check(fe).map_err(|e| match e {
        BuiltinError::Element { id, message, .. } => located(id, &message),
        other => ModelError::Refused(format!("{}: {other}", root.display())),
    })
}

/// What the user of `solver` should know about the model's B31 spot welds (README, "Welded
/// models"): ccx and Abaqus take them as point joints; the built-in solver does where the
/// mesh is coarser than the weld.
pub fn point_weld_warning(fe: &FeModel, solver: SolverKind) -> Option<String> {
    let welds = twinmorph_builtin::spot_welds::of_model(fe)?;
    let all = welds.spread + welds.point;
    let softer = "12–28 % softer than solid lap joints in the project's measurements";
    match solver {
        _ if all == 0 => None,
        SolverKind::Builtin if welds.point == 0 => None,
        SolverKind::Builtin => Some(format!(
            "the built-in solver joins {} of the {all} B31 spot welds at single nodes, since the mesh is coarser than their section: point joints are {softer}",
            welds.point
        )),
        _ => {
            let spread = match welds.spread {
                0 => "; the mesh is coarser than the welds, so every solver here joins them at single nodes".to_string(),
                n => format!("; the built-in solver joins {n} of them over their nugget on this mesh (--solver builtin)"),
            };
            Some(format!("{} takes the {all} B31 spot welds as point joints, {softer}{spread}", solver.id()))
        }
    }
}

/// What ccx 2.20 makes of a `*DISTRIBUTING` on element faces, as measured on 2.20.
const CCX_LOSES_DISTRIBUTING: &str = "ccx 2.20 runs it without effect (measured: on shell faces no load reaches the members and every displacement reads 0; on solid faces the reference node reads 0)";

/// What ccx 2.20 cannot run, or runs wrongly, found before a morph or a solve starts and named
/// at its line, with the solver that models it where there is one.
pub fn check_calculix_solvable(deck: &LoadedDeck, fe: &FeModel) -> Result<(), ModelError> {
    const BUILTIN: &str = "--solver builtin models it";
    let at = |src: twinmorph_deck::model::Src| deck.deck.location(src.file, src.line).to_string();
    // a deck with parts reaches ccx written flat, every node and element on a line of its own
    if let Some((k, (file, line))) =
        ["NGEN", "NFILL", "ELGEN"].iter().find_map(|k| first_site(deck, k).map(|s| (k, s))).filter(|_| !deck.has_parts())
    {
        let name = deck.model.keyword_name(k);
        let at = deck.deck.location(file, line);
        return Err(ModelError::Refused(format!("{at}: *{name}: ccx 2.20 does not generate nodes or elements; {BUILTIN}")));
    }
    for c in &deck.flat.couplings {
        let why = match c.kind {
            CouplingKind::Kinematic if c.dofs.iter().any(|&d| d > 3) => {
                Some("*KINEMATIC couples rotations (DOFs 4 to 6); ccx 2.20 reads DOFs 1 to 3 only".to_string())
            }
            CouplingKind::Distributing if c.node_surface => Some(format!("*DISTRIBUTING on a node-based surface; {CCX_NEEDS_FACES}")),
            CouplingKind::Distributing => Some(format!("*DISTRIBUTING: {CCX_LOSES_DISTRIBUTING}")),
            CouplingKind::RigidBody if !c.pinned.is_empty() || c.nodes.is_empty() => {
                Some("*RIGID BODY with PIN NSET or an analytical surface; ccx 2.20 reads NSET or ELSET only".to_string())
            }
            _ => None,
        };
        if let Some(why) = why {
            // what the built-in solver refuses in this coupling too, so that the advice is one
            let who = match c.unresolved.first() {
                Some(also) if also.contains("not modelled") => {
                    format!("the built-in solver does not model it either ({also}); --solver abaqus models both")
                }
                Some(also) => also.clone(),
                None => BUILTIN.to_string(),
            };
            return Err(ModelError::Refused(format!("{}: {why}; {who}", at(c.src))));
        }
    }
    for el in &fe.elements {
        if matches!(el.family, ElementFamily::Connector | ElementFamily::Rigid) {
            let src = deck.flat.elements.iter().find(|e| e.id == el.id).map(|e| e.src);
            let place = src.map(at).unwrap_or_default();
            return Err(ModelError::Refused(format!(
                "{place}: element {} is a {}, which ccx 2.20 has no element for; {BUILTIN}",
                el.id, el.type_name
            )));
        }
    }
    if let Some(refusal) = beam_profile_for_ccx(deck, fe) {
        return Err(ModelError::Refused(refusal));
    }
    if let Some(t) = deck.flat.ties.iter().find(|t| deck.has_parts() && (t.slave_nodes.is_empty() || t.master_elements.is_empty())) {
        return Err(ModelError::Refused(format!(
            "{}: *TIE {} has no slave nodes or no master element faces, so the flat deck twinmorph writes for ccx cannot carry it (a tie's master is an element-based surface)",
            at(t.src),
            t.name
        )));
    }
    if let Some(k) = hinged_seam(fe) {
        let t = &deck.flat.ties[k];
        return Err(ModelError::Refused(format!(
            "{}: *TIE {} joins shell edges to shell faces; ccx 2.20 ties shells in translation only, which makes that seam a hinge (add NO ROTATION if a hinge is meant); --solver builtin ties the rotations too, as Abaqus does",
            at(t.src),
            t.name
        )));
    }
    Ok(())
}

/// ccx 2.20 takes a PIPE or BOX beam section on B32R elements only: the refusal of the first
/// other element with one, at the section's line.
fn beam_profile_for_ccx(deck: &LoadedDeck, fe: &FeModel) -> Option<String> {
    fe.elements.iter().filter(|e| !e.type_name.eq_ignore_ascii_case("B32R")).find_map(|e| {
        let p = e.property? as usize;
        let (name, who) = match fe.properties.get(p)? {
            Property::Beam { profile: BeamProfile::Pipe { .. }, .. } => ("PIPE", "--solver builtin models it"),
            Property::Beam { profile: BeamProfile::Other(n), .. } if n == "BOX" => ("BOX", "--solver abaqus models it"),
            _ => return None,
        };
        let src = deck.flat.sections.get(p)?.src;
        let at = deck.deck.location(src.file, src.line);
        Some(format!(
            "{at}: a beam section of profile {name} on {} element {}: ccx 2.20 takes {name} on B32R elements only; {who}",
            e.type_name, e.id
        ))
    })
}

/// The first tie (index) that joins shell edges to shell faces with rotations tied: every
/// slave on a shell lies on the shells' outline, and every master face is a shell's.
fn hinged_seam(fe: &FeModel) -> Option<usize> {
    let faces: Vec<Vec<u32>> = fe.elements.iter().filter(|e| e.family.is_shell()).flat_map(|e| e.shell_faces()).collect();
    let n = fe.coords.len();
    // the shells' own boundary: a tied edge is a seam to the morph, but a boundary here
    let mut outline = vec![false; n];
    twinmorph_geom::topo::EdgeTable::new(&faces).boundary_edges().into_iter().flatten().for_each(|v| outline[v as usize] = true);
    let mut on_shell = vec![false; n];
    faces.iter().flatten().for_each(|&v| on_shell[v as usize] = true);
    let shell_face = |f: &Vec<u32>| f.iter().all(|&v| on_shell.get(v as usize).copied().unwrap_or(false));
    fe.ties.iter().position(|t| {
        let slaves: Vec<u32> = t.slave_nodes.iter().copied().filter(|&v| on_shell.get(v as usize).copied().unwrap_or(false)).collect();
        !t.no_rotation
            && !slaves.is_empty()
            && slaves.iter().all(|&v| outline[v as usize])
            && !t.master_faces.is_empty()
            && t.master_faces.iter().all(shell_face)
    })
}

/// A node far outside its elements' scale (a typo such as `1e15`): found by the element edge
/// that exceeds 10⁴ × the median edge, naming its farther node. Every solver needs this.
pub fn check_node_placement(deck: &LoadedDeck, fe: &FeModel) -> Result<(), ModelError> {
    let dist = |a: u32, b: u32| twinmorph_geom::vec::norm(twinmorph_geom::vec::sub(fe.coords[a as usize], fe.coords[b as usize]));
    let longest = |e: &twinmorph_solver_api::Element| -> Option<(f64, u32, u32)> {
        let n = &e.nodes;
        (0..n.len()).map(|k| (dist(n[k], n[(k + 1) % n.len()]), n[k], n[(k + 1) % n.len()])).max_by(|a, b| a.0.total_cmp(&b.0))
    };
    let mut edges: Vec<f64> = fe.elements.iter().filter(|e| e.nodes.len() > 1).filter_map(|e| longest(e).map(|l| l.0)).collect();
    if edges.is_empty() {
        return Ok(());
    }
    let mid = edges.len() / 2;
    let median = *edges.select_nth_unstable_by(mid, f64::total_cmp).1;
    let centre = |i: u32| twinmorph_geom::vec::norm(fe.coords[i as usize]);
    for e in fe.elements.iter().filter(|e| e.nodes.len() > 1) {
        let Some((len, a, b)) = longest(e) else { continue };
        if len.is_nan() || len > 1e4 * median.max(f64::MIN_POSITIVE) {
            let far = if centre(a) >= centre(b) { a } else { b };
            let c = fe.coords[far as usize];
            let id = fe.node_ids[far as usize];
            let located = |src: Option<twinmorph_deck::model::Src>| {
                src.map(|s| deck.deck.location(s.file, s.line).to_string())
                    .unwrap_or_else(|| deck.deck.location(0, 0).file.display().to_string())
            };
            let node_at = located(deck.flat.node_index.get(&id).map(|&k| deck.flat.nodes[k].origin.src));
            let element_at = located(deck.flat.elements.iter().find(|x| x.id == e.id).map(|x| x.src));
            return Err(ModelError::Refused(format!(
                "{node_at}: node {id} at ({:e}, {:e}, {:e}) is misplaced: element {} ({element_at}) has an edge of {len:.3e} against a median element edge of {median:.3e}",
                c[0],
                c[1],
                c[2],
                e.id
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    const DECK: &str = "*NODE, NSET=NALL\n1, 0., 0.\n2, 1., 0.\n3, 1., 1.\n4, 0., 1., 0.5\n5, 2., 0.\n\
*ELEMENT, TYPE=S4R, ELSET=PLATE\n10, 1, 2, 3, 4\n*ELEMENT, TYPE=B31, ELSET=BAR\n11, 2, 5\n\
*MATERIAL, NAME=Steel\n*ELASTIC\n210000., 0.3\n*PLASTIC\n250., 0.\n\
*SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL, OFFSET=SPOS\n1.5\n\
*BEAM SECTION, ELSET=BAR, MATERIAL=STEEL, SECTION=RECT\n2., 3.\n0., 0., 1.\n\
*EQUATION\n2\n5, 3, 1., 4, 3, -1.\n*MPC\nBEAM, 3, 5\n*STEP\n*STATIC\n*END STEP\n";

    /// Two 2 × 2 S4 plates side by side; the right one's left edge tied to the left one's faces.
    fn tied_pair(tie_options: &str) -> String {
        let mut d = String::from("*NODE\n");
        for (k, x0) in [(0, 0), (100, 10)] {
            for j in 0..3 {
                for i in 0..3 {
                    d += &format!("{}, {}., {}., 0.\n", k + 1 + i + 3 * j, x0 + 5 * i, 5 * j);
                }
            }
        }
        d += "*ELEMENT, TYPE=S4, ELSET=ALL\n";
        for (k, e0) in [(0, 1), (100, 5)] {
            for j in 0..2 {
                for i in 0..2 {
                    let a = k + 1 + i + 3 * j;
                    d += &format!("{}, {a}, {}, {}, {}\n", e0 + i + 2 * j, a + 1, a + 4, a + 3);
                }
            }
        }
        d + &format!(
            "*NSET, NSET=EDGE\n101, 104, 107\n*SURFACE, NAME=S, TYPE=NODE\nEDGE\n*ELSET, ELSET=A\n1, 2, 3, 4\n\
*SURFACE, NAME=M, TYPE=ELEMENT\nA, SPOS\n*TIE, NAME=SEAM{tie_options}\nS, M\n\
*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*SHELL SECTION, ELSET=ALL, MATERIAL=STEEL\n1.\n"
        )
    }

    #[test]
    fn ccx_is_refused_for_a_shell_edge_tied_to_faces_unless_a_hinge_is_meant() {
        let check = |deck: &str| {
            let d = LoadedDeck::from_bytes(Path::new("t.inp"), deck.as_bytes(), &ParseOptions::default()).unwrap();
            check_calculix_solvable(&d, &to_fe_model(&d)).map_err(|e| e.to_string())
        };
        let e = check(&tied_pair("")).unwrap_err();
        assert!(e.starts_with("t.inp:37: *TIE SEAM joins shell edges to shell faces") && e.contains("hinge"), "{e}");
        check(&tied_pair(", NO ROTATION")).unwrap();
        // the same plates tied over an inner row of the right plate: not a seam
        check(&tied_pair("").replace("101, 104, 107", "102, 105, 108")).unwrap();
    }

    #[test]
    fn one_advice_for_a_coupling_that_neither_solver_here_models() {
        let deck = |distributing: &str| {
            format!(
                "*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n4, 0., 1., 0.\n9, 2., 0.5, 0.\n\
*ELEMENT, TYPE=S4R, ELSET=PLATE\n1, 1, 2, 3, 4\n*NSET, NSET=EDGE\n2, 3\n*SURFACE, NAME=S, TYPE=NODE\nEDGE\n\
*COUPLING, CONSTRAINT NAME=C, REF NODE=9, SURFACE=S\n{distributing}\n\
*MATERIAL, NAME=M\n*ELASTIC\n1., 0.3\n*SHELL SECTION, ELSET=PLATE, MATERIAL=M\n1.\n"
            )
        };
        let refusal = |text: &str| {
            let d = LoadedDeck::from_bytes(Path::new("c.inp"), text.as_bytes(), &ParseOptions::default()).unwrap();
            check_calculix_solvable(&d, &to_fe_model(&d)).unwrap_err().to_string()
        };
        let uniform = refusal(&deck("*DISTRIBUTING"));
        assert!(uniform.contains("node-based surface") && uniform.contains("--solver builtin models it"), "{uniform}");
        let cubic_deck = deck("*DISTRIBUTING, WEIGHTING METHOD=CUBIC");
        let cubic = refusal(&cubic_deck);
        assert!(cubic.contains("WEIGHTING METHOD=CUBIC") && cubic.contains("--solver abaqus"), "{cubic}");
        assert!(!cubic.contains("builtin models it"), "{cubic}");
        // on element faces ccx 2.20 reads it and loses it: refused all the same
        let faces = refusal(&deck("*DISTRIBUTING").replace("S, TYPE=NODE\nEDGE", "S, TYPE=ELEMENT\nPLATE, SPOS"));
        assert!(faces.contains("runs it without effect") && faces.contains("--solver builtin models it"), "{faces}");
        // and the built-in solver's own refusal points the same way
        let d = LoadedDeck::from_bytes(Path::new("c.inp"), cubic_deck.as_bytes(), &ParseOptions::default()).unwrap();
        let builtin = twinmorph_builtin::BuiltinSolver::check(&to_fe_model(&d)).unwrap_err().to_string();
        assert!(builtin.contains("c.inp:") && builtin.contains("--solver abaqus") && !builtin.contains("calculix"), "{builtin}");
    }

    #[test]
    fn point_welds_are_said_for_the_solvers_that_take_them() {
        use crate::cases::{generate, CaseKind, ScanVariant};
        let coarse = generate(CaseKind::Assembly, 5.0, ScanVariant::default()).fe_model();
        let w = point_weld_warning(&coarse, SolverKind::Calculix).unwrap();
        assert!(w.starts_with("calculix takes the 20 B31 spot welds as point joints") && w.contains("every solver here"), "{w}");
        let w = point_weld_warning(&coarse, SolverKind::Builtin).unwrap();
        assert!(w.starts_with("the built-in solver joins 20 of the 20 B31 spot welds at single nodes"), "{w}");
        let fine = generate(CaseKind::Assembly, 2.5, ScanVariant::default()).fe_model();
        let w = point_weld_warning(&fine, SolverKind::Abaqus).unwrap();
        assert!(w.contains("the built-in solver joins") && w.contains("of them over their nugget"), "{w}");
        assert_eq!(point_weld_warning(&fine, SolverKind::Builtin), None);
        // a beam from a shell node to a free node is no spot weld
        let d = LoadedDeck::from_bytes(Path::new("m.inp"), DECK.as_bytes(), &ParseOptions::default()).unwrap();
        assert_eq!(point_weld_warning(&to_fe_model(&d), SolverKind::Calculix), None);
    }

    #[test]
    fn a_general_beam_section_with_its_own_constants_is_its_own_material() {
        let deck = "*NODE\n1, 0., 0., 0.\n2, 100., 0., 0.\n3, 200., 0., 0.\n\
*ELEMENT, TYPE=B31, ELSET=CABLE\n1, 1, 2\n*ELEMENT, TYPE=B31, ELSET=TOWER\n2, 2, 3\n\
*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n\
*BEAM GENERAL SECTION, ELSET=CABLE, SECTION=GENERAL, DENSITY=7.85e-9\n10., 100., 0., 120., 200.\n0., 1., 0.\n2.0e5, 8.0e4\n\
*BEAM GENERAL SECTION, ELSET=TOWER, SECTION=GENERAL, MATERIAL=STEEL\n10., 100., 0., 120., 200.\n0., 1., 0.\n";
        let d = LoadedDeck::from_bytes(Path::new("g.inp"), deck.as_bytes(), &ParseOptions::default()).unwrap();
        let m = to_fe_model(&d);
        let material = |e: usize| match &m.properties[m.elements[e].property.unwrap() as usize] {
            Property::Beam { material, profile: BeamProfile::General { i22, .. }, .. } => {
                assert_eq!(*i22, 120.0);
                &m.materials[material.expect("a material") as usize]
            }
            other => panic!("{other:?}"),
        };
        let own = material(0);
        assert_eq!((own.young, own.poisson), (Some(2.0e5), Some(0.25)));
        assert!(own.name.contains("BEAM GENERAL SECTION on CABLE"), "{}", own.name);
        assert_eq!(material(1).name, "STEEL");
        assert_eq!(m.materials.len(), 2);
        assert!(m.unsupported.is_empty(), "{:?}", m.unsupported);
        // a profile without constants here is refused by the built-in solver at its line
        let boxed = deck
            .replace("SECTION=GENERAL, MATERIAL=STEEL\n10., 100., 0., 120., 200.", "SECTION=BOX, MATERIAL=STEEL\n10., 20., 1., 1., 1., 1.");
        let d = LoadedDeck::from_bytes(Path::new("g.inp"), boxed.as_bytes(), &ParseOptions::default()).unwrap();
        let u = &to_fe_model(&d).unsupported;
        assert_eq!(u.len(), 1, "{u:?}");
        assert_eq!((u[0].keyword.as_str(), u[0].location.as_str()), ("a beam section of profile BOX", "g.inp:16"));
    }

    #[test]
    fn a_pipe_on_b31_is_the_built_in_solvers_and_ccx_is_refused_at_the_section() {
        let deck = "*NODE\n1, 0., 0., 0.\n2, 50., 0., 0.\n*ELEMENT, TYPE=B31, ELSET=E\n1, 1, 2\n\
*MATERIAL, NAME=STEEL\n*ELASTIC\n210000., 0.3\n*BEAM SECTION, ELSET=E, MATERIAL=STEEL, SECTION=PIPE\n10., 1.\n0., 0., -1.\n";
        let d = LoadedDeck::from_bytes(Path::new("p.inp"), deck.as_bytes(), &ParseOptions::default()).unwrap();
        let m = to_fe_model(&d);
        assert!(matches!(m.properties[0], Property::Beam { profile: BeamProfile::Pipe { r: 10.0, t: 1.0 }, .. }));
        assert!(m.unsupported.is_empty());
        let e = check_calculix_solvable(&d, &m).unwrap_err().to_string();
        assert!(e.starts_with("p.inp:9: a beam section of profile PIPE on B31 element 1") && e.contains("--solver builtin"), "{e}");
    }

    #[test]
    fn plain_arrays_from_a_small_deck() {
        let d = LoadedDeck::from_bytes(Path::new("m.inp"), DECK.as_bytes(), &ParseOptions::default()).unwrap();
        let m = to_fe_model(&d);
        assert_eq!(m.node_ids, vec![1, 2, 3, 4, 5]);
        assert_eq!(m.coords[0], [0.0, 0.0, 0.0]);
        assert_eq!(m.coords[3], [0.0, 1.0, 0.5]);
        assert_eq!(m.elements.len(), 2);
        assert_eq!(m.elements[0].family, ElementFamily::Shell4);
        assert_eq!(m.elements[0].nodes, vec![0, 1, 2, 3]);
        assert_eq!(m.elements[1].nodes, vec![1, 4]);
        assert_eq!(m.materials[0].young, Some(210000.0));
        assert_eq!(m.materials[0].poisson, Some(0.3));
        assert_eq!(m.materials[0].other_behaviours, vec!["PLASTIC".to_string()]);
        match &m.properties[m.elements[0].property.unwrap() as usize] {
            Property::Shell { thickness, material, offset, opaque, elset } => {
                assert_eq!((*thickness, *material, *offset, *opaque, elset.as_str()), (1.5, Some(0), 0.5, false, "PLATE"));
            }
            p => panic!("{p:?}"),
        }
        match &m.properties[m.elements[1].property.unwrap() as usize] {
            Property::Beam { profile, orientation, .. } => {
                assert_eq!(*profile, BeamProfile::Rect { a: 2.0, b: 3.0 });
                assert_eq!(*orientation, Some([0.0, 0.0, 1.0]));
            }
            p => panic!("{p:?}"),
        }
        assert_eq!(m.equations, vec![LinearConstraint { terms: vec![(4, 3, 1.0), (3, 3, -1.0)] }]);
        assert_eq!(m.mpcs, vec![Mpc::Beam { nodes: [2, 4] }]);
        assert_eq!(m.components().len(), 1);
    }
}
