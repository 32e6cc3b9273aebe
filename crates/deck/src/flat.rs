//! The flattened model the rest of the program uses: global node and element ids, instance
//! transforms applied, set/surface names resolved (instance-qualified as `INSTANCE.NAME`).
//!
//! Numbering: without `*Part`/`*Instance`, global ids are the deck ids. With instances, the
//! k-th instance's ids are shifted by the sum of the largest local ids of the instances
//! before it (so a single instance keeps its deck ids); assembly-level nodes/elements come
//! after all instances. Parts of a deck without `*Assembly` and `*Instance` (Neper, deal.II
//! exports) are read as instanced once at identity: their labels are the global ids.

use crate::error::{DeckError, ErrorKind, Warning};
use crate::model::{
    elements, CouplingDef, CouplingKind, CouplingMembers, MaterialDef, Mesh, Model, NodeRef, SectionKind, SetDef, SetItem, Src, SurfaceDef,
};
use crate::transform::Transform;
use crate::Deck;
use std::collections::{BTreeMap, HashMap};

/// Where a flat node was written and in which local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeOrigin {
    /// Instance whose transform places the node (`None`: written in global axes).
    pub instance: Option<usize>,
    /// Part index when the node is written in a `*Part` (shared by every instance of it).
    pub part: Option<usize>,
    pub local_id: i64,
    pub src: Src,
    pub coord_fields: usize,
    /// Made by `*NGEN`/`*NFILL`: `src` is that data line, not a line of this node's own.
    pub generated: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FlatNode {
    pub id: i64,
    pub xyz: [f64; 3],
    pub origin: NodeOrigin,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FlatElement {
    pub id: i64,
    pub type_name: String,
    pub nodes: Vec<i64>,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FlatSection {
    pub kind: SectionKind,
    pub elset: String,
    pub material: Option<String>,
    pub src: Src,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FlatTie {
    pub name: String,
    pub slave_nodes: Vec<i64>,
    pub master_faces: Vec<Vec<i64>>,
    /// The master surfaces' element faces (element, face label), to write the tie again.
    pub master_elements: Vec<(i64, String)>,
    pub position_tolerance: Option<f64>,
    pub adjust: bool,
    pub no_rotation: bool,
    pub src: Src,
}

/// A coupling or rigid body on global ids (see [`crate::model::CouplingDef`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FlatCoupling {
    pub kind: CouplingKind,
    pub name: String,
    /// `None`: the deck names none (a ccx `*RIGID BODY` without `REF NODE`).
    pub reference: Option<i64>,
    pub rotation_node: Option<i64>,
    /// Members that follow in all coupled DOFs, sorted.
    pub nodes: Vec<i64>,
    /// Members that follow in translation only (`PIN NSET`), sorted.
    pub pinned: Vec<i64>,
    /// Coupled DOFs 1..=6.
    pub dofs: Vec<u8>,
    /// Whether its members come from a `TYPE=NODE` surface.
    pub node_surface: bool,
    /// The element faces (element, face label) of its element-based surface members.
    pub faces: Vec<(i64, String)>,
    /// What could not be resolved (an undefined set or surface), for the refusal.
    pub unresolved: Vec<String>,
    pub src: Src,
}

/// The flattened model. Node and element ids are global.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlatModel {
    pub nodes: Vec<FlatNode>,
    /// Global node id → index into `nodes`.
    pub node_index: HashMap<i64, usize>,
    pub elements: Vec<FlatElement>,
    pub nsets: BTreeMap<String, Vec<i64>>,
    pub elsets: BTreeMap<String, Vec<i64>>,
    pub sections: Vec<FlatSection>,
    pub materials: Vec<MaterialDef>,
    /// (element, node, normal).
    pub normals: Vec<(i64, i64, [f64; 3])>,
    pub equations: Vec<Vec<(i64, u8, f64)>>,
    pub mpcs: Vec<(String, Vec<i64>)>,
    pub ties: Vec<FlatTie>,
    pub couplings: Vec<FlatCoupling>,
    /// Surfaces by name, qualified like sets (`INST.NAME`).
    pub surfaces: BTreeMap<String, FlatSurface>,
    pub nodal_thickness: Vec<(i64, f64)>,
    /// (node offset, element offset) per instance.
    pub instance_offsets: Vec<(i64, i64)>,
    /// Upper-cased instance names, in the order of `instance_offsets`.
    pub instance_names: Vec<String>,
    pub warnings: Vec<Warning>,
}

impl FlatModel {
    /// The global id of label `label` of instance `instance` (upper-cased): a node's
    /// (`nodes`) or an element's. `None` if there is no such instance.
    pub fn instance_id(&self, instance: &str, label: i64, nodes: bool) -> Option<i64> {
        let k = self.instance_names.iter().position(|n| n == instance)?;
        let (n, e) = self.instance_offsets[k];
        Some(label + if nodes { n } else { e })
    }
}

struct Scope<'m> {
    mesh: &'m Mesh,
    /// Qualifier for names (`INST.`), empty at top level.
    prefix: String,
    node_off: i64,
    elem_off: i64,
    transform: Transform,
    instance: Option<usize>,
    part: Option<usize>,
}

/// Flatten `model` (read from `deck`, used for locations in messages).
pub fn flatten(deck: &Deck, model: &Model) -> Result<FlatModel, DeckError> {
    let mut flat = FlatModel { materials: model.materials.clone(), ..Default::default() };
    let mut scopes: Vec<Scope<'_>> = Vec::new();
    let (mut noff, mut eoff) = (0i64, 0i64);
    for (k, inst) in model.instances.iter().enumerate() {
        let Some(pi) = model.parts.iter().position(|p| p.name == inst.part) else {
            let src = inst.src;
            return Err(DeckError::at(
                deck.location(src.file, src.line),
                ErrorKind::Invalid(format!("*Instance {} refers to undefined part {}", inst.name, inst.part)),
            ));
        };
        let part = &model.parts[pi];
        let prefix = format!("{}.", inst.name);
        flat.instance_offsets.push((noff, eoff));
        flat.instance_names.push(inst.name.clone());
        let max_n = part.mesh.nodes.iter().chain(&inst.mesh.nodes).map(|n| n.id).max().unwrap_or(0);
        let max_e = part.mesh.elements.iter().chain(&inst.mesh.elements).map(|e| e.id).max().unwrap_or(0);
        let sc = |mesh, part| Scope {
            mesh,
            prefix: prefix.clone(),
            node_off: noff,
            elem_off: eoff,
            transform: inst.transform,
            instance: Some(k),
            part,
        };
        scopes.push(sc(&part.mesh, Some(pi)));
        scopes.push(sc(&inst.mesh, None));
        noff += max_n;
        eoff += max_e;
    }
    let implicit = model.instances.is_empty() && model.assembly.is_none();
    if implicit {
        for (pi, p) in model.parts.iter().enumerate() {
            scopes.push(Scope {
                mesh: &p.mesh,
                prefix: String::new(),
                node_off: 0,
                elem_off: 0,
                transform: Transform::default(),
                instance: None,
                part: Some(pi),
            });
        }
    }
    for (pi, p) in model.parts.iter().enumerate() {
        if !implicit && !model.instances.iter().any(|i| i.part == p.name) && !p.mesh.nodes.is_empty() {
            flat.warnings.push(Warning {
                location: Some(deck.location(p.src.file, p.src.line)),
                message: format!("part {} is not instanced; its {} nodes are not in the model", p.name, model.parts[pi].mesh.nodes.len()),
            });
        }
    }
    scopes.push(Scope {
        mesh: &model.top,
        prefix: String::new(),
        node_off: noff,
        elem_off: eoff,
        transform: Transform::default(),
        instance: None,
        part: None,
    });
    let asm_prefix = model.assembly.as_ref().filter(|a| !a.is_empty()).map(|a| format!("{a}."));
    let inst_offsets: HashMap<String, (i64, i64)> =
        model.instances.iter().zip(&flat.instance_offsets).map(|(i, &o)| (i.name.clone(), o)).collect();

    // Pass 1: nodes and elements of every scope.
    for sc in &scopes {
        for n in &sc.mesh.nodes {
            let id = n.id + sc.node_off;
            let origin = NodeOrigin {
                instance: sc.instance,
                part: sc.part,
                local_id: n.id,
                src: n.src,
                coord_fields: n.coord_fields,
                generated: n.generated,
            };
            let node = FlatNode { id, xyz: sc.transform.apply(n.xyz), origin };
            match flat.node_index.get(&id).copied() {
                Some(i) => {
                    let first = flat.nodes[i].origin;
                    redefined(deck, &mut flat.warnings, "node", n.id, (first.instance, first.src), (sc.instance, n.src))?;
                    flat.nodes[i] = node;
                }
                None => {
                    flat.node_index.insert(id, flat.nodes.len());
                    flat.nodes.push(node);
                }
            }
        }
    }
    let mut elem_seen: HashMap<i64, usize> = HashMap::new();
    for sc in &scopes {
        for e in &sc.mesh.elements {
            let zero_ok = elements::allows_node_zero(&e.type_name);
            let mut nodes = Vec::with_capacity(e.nodes.len());
            for (k, &n) in e.nodes.iter().enumerate() {
                if n == 0 && zero_ok {
                    nodes.push(0);
                    continue;
                }
                let g = match e.instance_nodes.iter().find(|(p, _)| *p == k) {
                    Some((_, inst)) => flat.instance_id(inst, n, true),
                    None => Some(n + sc.node_off),
                };
                match g.filter(|g| flat.node_index.contains_key(g)) {
                    Some(g) => nodes.push(g),
                    None => {
                        let kind = match e.instance_nodes.iter().find(|(p, _)| *p == k) {
                            Some((_, inst)) => {
                                ErrorKind::Invalid(format!("element {} names node {n} of instance {inst}, which is not defined", e.id))
                            }
                            None => ErrorKind::UndefinedNode { element: e.id, node: n },
                        };
                        return Err(DeckError::at(deck.location(e.src.file, e.src.line), kind));
                    }
                }
            }
            let id = e.id + sc.elem_off;
            let element = FlatElement { id, type_name: e.type_name.clone(), nodes, src: e.src };
            match elem_seen.get(&id).copied() {
                Some(i) => {
                    // Elements keep no instance; the scope's offset tells instances apart.
                    let first = flat.elements[i].src;
                    redefined(deck, &mut flat.warnings, "element", e.id, (sc.instance, first), (sc.instance, e.src))?;
                    flat.elements[i] = element;
                }
                None => {
                    elem_seen.insert(id, flat.elements.len());
                    flat.elements.push(element);
                }
            }
        }
    }
    // Pass 2: sets, in scope order (a set may name sets defined before it).
    for sc in &scopes {
        for s in &sc.mesh.nsets {
            resolve_set(deck, &mut flat, sc, s, true, &asm_prefix, &inst_offsets);
        }
        for s in &sc.mesh.elsets {
            resolve_set(deck, &mut flat, sc, s, false, &asm_prefix, &inst_offsets);
        }
    }
    // Pass 3: sections, surfaces, constraints.
    let elem_index: HashMap<i64, usize> = flat.elements.iter().enumerate().map(|(i, e)| (e.id, i)).collect();
    for sc in &scopes {
        for s in &sc.mesh.sections {
            flat.sections.push(FlatSection {
                kind: s.kind.clone(),
                elset: qualify(&sc.prefix, &s.elset),
                material: s.material.clone(),
                src: s.src,
            });
        }
        for s in &sc.mesh.surfaces {
            let surface = flat_surface(&flat, sc, s, &elem_index);
            let key = qualify(&sc.prefix, &s.name);
            if let Some(a) = &asm_prefix {
                flat.surfaces.insert(format!("{a}{key}"), surface.clone());
            }
            flat.surfaces.insert(key, surface);
        }
        for t in &sc.mesh.ties {
            let mut tie = FlatTie {
                name: t.name.clone(),
                slave_nodes: vec![],
                master_faces: vec![],
                master_elements: vec![],
                position_tolerance: t.position_tolerance,
                adjust: t.adjust,
                no_rotation: t.no_rotation,
                src: t.src,
            };
            for (slave, master) in &t.pairs {
                let get = |n: &str| flat.surfaces.get(&qualify(&sc.prefix, n)).or_else(|| flat.surfaces.get(n));
                match (get(slave), get(master)) {
                    (Some(s), Some(m)) => {
                        let mut nodes: Vec<i64> = s.faces.iter().flatten().copied().collect();
                        nodes.sort_unstable();
                        nodes.dedup();
                        tie.slave_nodes.extend(nodes);
                        tie.master_faces.extend(m.faces.iter().filter(|f| f.len() >= 3).cloned());
                        tie.master_elements.extend(m.elements.iter().cloned());
                    }
                    _ => flat.warnings.push(Warning {
                        location: Some(deck.location(t.src.file, t.src.line)),
                        message: format!("*TIE {}: surface {slave} or {master} is not defined", t.name),
                    }),
                }
            }
            flat.ties.push(tie);
        }
        for eq in &sc.mesh.equations {
            let terms: Option<Vec<_>> =
                eq.terms.iter().map(|(n, d, c)| global_node(&flat, sc, n, &inst_offsets).map(|g| (g, *d, *c))).collect();
            match terms {
                Some(t) => flat.equations.push(t),
                None => flat.warnings.push(unresolved(deck, eq.src, "*EQUATION")),
            }
        }
        for c in &sc.mesh.couplings {
            let fc = flat_coupling(&flat, sc, c, &elem_index);
            if fc.unresolved.is_empty() && fc.reference.is_none() && fc.nodes.is_empty() && fc.pinned.is_empty() {
                let what = if c.kind == CouplingKind::RigidBody { "*RIGID BODY" } else { "*COUPLING" };
                let message = format!("{what} names no node (no reference node, no members); it constrains nothing and is left out");
                flat.warnings.push(Warning { location: Some(deck.location(c.src.file, c.src.line)), message });
                continue;
            }
            flat.couplings.push(fc);
        }
        for m in &sc.mesh.mpcs {
            match m.nodes.iter().map(|n| global_node(&flat, sc, n, &inst_offsets)).collect::<Option<Vec<_>>>() {
                Some(nodes) => flat.mpcs.push((m.kind.clone(), nodes)),
                None => flat.warnings.push(unresolved(deck, m.src, "*MPC")),
            }
        }
        for n in &sc.mesh.normals {
            flat.normals.push((n.element + sc.elem_off, n.node + sc.node_off, n.n));
        }
        for t in &sc.mesh.nodal_thickness {
            let ids = match &t.item {
                SetItem::Id(i) => vec![i + sc.node_off],
                SetItem::Name(n) => lookup(&flat.nsets, &sc.prefix, n).cloned().unwrap_or_default(),
                SetItem::InstanceId(inst, i) => flat.instance_id(inst, *i, true).into_iter().collect(),
            };
            flat.nodal_thickness.extend(ids.into_iter().map(|i| (i, t.thickness)));
        }
    }
    Ok(flat)
}

/// A label defined in two scopes that share ids: an instance repeating its part's
/// definition (a warning; the instance's, read last, is used, as Abaqus takes the last
/// definition) or two un-instanced parts (an error: they would be one model).
fn redefined(
    deck: &Deck,
    warnings: &mut Vec<Warning>,
    what: &'static str,
    id: i64,
    first: (Option<usize>, Src),
    again: (Option<usize>, Src),
) -> Result<(), DeckError> {
    let at = deck.location(again.1.file, again.1.line);
    let first_at = deck.location(first.1.file, first.1.line);
    if first.0.is_some() && first.0 == again.0 {
        let message = format!("{what} {id} is defined again (earlier at {first_at}); the last definition is used, as Abaqus does");
        warnings.push(Warning { location: Some(at), message });
        return Ok(());
    }
    Err(DeckError::at(at, ErrorKind::UninstancedPartLabel { what, id, first: first_at }))
}

fn unresolved(deck: &Deck, src: Src, what: &str) -> Warning {
    Warning {
        location: Some(deck.location(src.file, src.line)),
        message: format!("{what} refers to a node set or an undefined node; it is left out of the flat model"),
    }
}

fn global_node(flat: &FlatModel, sc: &Scope<'_>, n: &NodeRef, inst: &HashMap<String, (i64, i64)>) -> Option<i64> {
    let g = match &n.instance {
        None => n.id + sc.node_off,
        Some(i) if i.starts_with('@') => return one_node(flat, sc, &i[1..]),
        Some(i) => n.id + inst.get(i)?.0,
    };
    flat.node_index.contains_key(&g).then_some(g)
}

/// The node of a set that holds exactly one (a reference point, an `*MPC` set name).
fn one_node(flat: &FlatModel, sc: &Scope<'_>, nset: &str) -> Option<i64> {
    match lookup(&flat.nsets, &sc.prefix, nset).map(Vec::as_slice) {
        Some(&[n]) => Some(n),
        _ => None,
    }
}

/// Members of a node-based surface that carry weights of their own (the second field):
/// the morph weights every member alike.
fn uneven_node_weights(mesh: &Mesh, members: &[CouplingMembers]) -> Option<String> {
    members.iter().find_map(|m| {
        let CouplingMembers::Surface(name) = m else { return None };
        let def = mesh.surfaces.iter().find(|d| d.node_based && d.name == *name)?;
        let weights: Vec<f64> =
            def.items.iter().map(|(_, w)| if w.is_empty() { 1.0 } else { crate::lex::parse_real(w).unwrap_or(1.0) }).collect();
        let uneven = weights.windows(2).any(|p| p[0] != p[1]) || weights.first().is_some_and(|&w| w <= 0.0);
        uneven.then(|| {
            format!("surface {name} gives its members weights of their own, which are not modelled (members are weighted uniformly)")
        })
    })
}

fn flat_coupling(flat: &FlatModel, sc: &Scope<'_>, c: &CouplingDef, elem_index: &HashMap<i64, usize>) -> FlatCoupling {
    let mut unresolved = Vec::new();
    let node = |item: &Option<SetItem>, what: &str, unresolved: &mut Vec<String>| match item {
        None => None,
        Some(SetItem::Id(i)) => Some(i + sc.node_off).filter(|g| flat.node_index.contains_key(g)).or_else(|| {
            unresolved.push(format!("{what} {i} is not a defined node"));
            None
        }),
        Some(SetItem::Name(n)) => one_node(flat, sc, n).or_else(|| {
            unresolved.push(format!("{what} {n} is not a node set of one node"));
            None
        }),
        Some(SetItem::InstanceId(inst, i)) => flat.instance_id(inst, *i, true).filter(|g| flat.node_index.contains_key(g)).or_else(|| {
            unresolved.push(format!("{what} {inst}.{i} is not a defined node"));
            None
        }),
    };
    if let Some(w) = &c.weighting {
        unresolved.push(format!("WEIGHTING METHOD={w} is not modelled (members are weighted uniformly)"));
    }
    if c.kind == CouplingKind::Distributing {
        unresolved.extend(uneven_node_weights(sc.mesh, &c.members));
    }
    let reference = node(&c.reference, "REF NODE", &mut unresolved);
    let rotation_node = node(&c.rotation_node, "ROT NODE", &mut unresolved);
    let (mut nodes, mut pinned, mut node_surface, mut faces) = (Vec::new(), Vec::new(), false, Vec::new());
    for m in &c.members {
        match m {
            CouplingMembers::Surface(s) => match flat.surfaces.get(&qualify(&sc.prefix, s)).or_else(|| flat.surfaces.get(s)) {
                Some(surface) => {
                    node_surface |= surface.node_based;
                    nodes.extend(surface.faces.iter().flatten().copied());
                    faces.extend(surface.elements.iter().cloned());
                }
                None => unresolved.push(format!("surface {s} is not defined")),
            },
            CouplingMembers::Nodes { nset, pinned: pin } => {
                let ids = match lookup(&flat.nsets, &sc.prefix, nset) {
                    Some(v) => v.clone(),
                    None => match crate::lex::parse_int(nset) {
                        Ok(i) if flat.node_index.contains_key(&(i + sc.node_off)) => vec![i + sc.node_off],
                        _ => {
                            unresolved.push(format!("node set {nset} is not defined"));
                            continue;
                        }
                    },
                };
                if *pin {
                    pinned.extend(ids)
                } else {
                    nodes.extend(ids)
                }
            }
            CouplingMembers::Elements(e) => match lookup(&flat.elsets, &sc.prefix, e) {
                Some(ids) => {
                    nodes.extend(ids.iter().filter_map(|i| elem_index.get(i)).flat_map(|&k| flat.elements[k].nodes.iter().copied()))
                }
                None => unresolved.push(format!("element set {e} is not defined")),
            },
            CouplingMembers::Analytical(_) => {}
        }
    }
    for v in [&mut nodes, &mut pinned] {
        v.sort_unstable();
        v.dedup();
        v.retain(|n| Some(*n) != reference && Some(*n) != rotation_node);
    }
    let dofs = if c.dofs.is_empty() { (1..=6).collect() } else { c.dofs.clone() };
    FlatCoupling {
        kind: c.kind,
        name: c.name.clone(),
        reference,
        rotation_node,
        nodes,
        pinned,
        dofs,
        node_surface,
        faces,
        unresolved,
        src: c.src,
    }
}

/// A surface on global ids: each member's nodes (one node, or one element face), and for an
/// element-based surface its (element, face label) pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatSurface {
    pub node_based: bool,
    pub faces: Vec<Vec<i64>>,
    pub elements: Vec<(i64, String)>,
    /// Members that name no node, or no element face of the flat model.
    pub missed: usize,
    pub src: Src,
}

fn flat_surface(flat: &FlatModel, sc: &Scope<'_>, s: &SurfaceDef, elem_index: &HashMap<i64, usize>) -> FlatSurface {
    let mut surface = FlatSurface { node_based: s.node_based, faces: Vec::new(), elements: Vec::new(), missed: 0, src: s.src };
    for (item, label) in &s.items {
        let ids: Vec<i64> = match item {
            SetItem::Id(i) => vec![i + if s.node_based { sc.node_off } else { sc.elem_off }],
            SetItem::Name(n) => {
                let map = if s.node_based { &flat.nsets } else { &flat.elsets };
                lookup(map, &sc.prefix, n).cloned().unwrap_or_default()
            }
            SetItem::InstanceId(inst, i) => flat.instance_id(inst, *i, s.node_based).into_iter().collect(),
        };
        if ids.is_empty() {
            surface.missed += 1;
        }
        for id in ids {
            if s.node_based {
                surface.faces.push(vec![id]);
                continue;
            }
            let face = elem_index.get(&id).and_then(|&ei| Some((&flat.elements[ei], elements::face(&flat.elements[ei].type_name, label)?)));
            match face {
                Some((e, f)) => {
                    surface.faces.push(f.iter().filter_map(|&k| e.nodes.get(k).copied()).collect());
                    surface.elements.push((id, label.clone()));
                }
                None => surface.missed += 1,
            }
        }
    }
    surface
}

fn qualify(prefix: &str, name: &str) -> String {
    format!("{prefix}{name}")
}

fn lookup<'a>(map: &'a BTreeMap<String, Vec<i64>>, prefix: &str, name: &str) -> Option<&'a Vec<i64>> {
    map.get(&qualify(prefix, name)).or_else(|| map.get(name))
}

fn resolve_set(
    deck: &Deck,
    flat: &mut FlatModel,
    sc: &Scope<'_>,
    s: &SetDef,
    nodes: bool,
    asm_prefix: &Option<String>,
    inst: &HashMap<String, (i64, i64)>,
) {
    let (prefix, off) = match &s.instance {
        Some(i) => match inst.get(i) {
            Some(&(n, e)) => (format!("{i}."), if nodes { n } else { e }),
            None => {
                flat.warnings.push(Warning {
                    location: Some(deck.location(s.src.file, s.src.line)),
                    message: format!("set {} refers to undefined instance {i}", s.name),
                });
                return;
            }
        },
        None => (sc.prefix.clone(), if nodes { sc.node_off } else { sc.elem_off }),
    };
    let mut ids = Vec::with_capacity(s.items.len());
    for item in &s.items {
        match item {
            SetItem::Id(i) => ids.push(i + off),
            SetItem::InstanceId(i, label) => match flat.instance_id(i, *label, nodes) {
                Some(g) => ids.push(g),
                None => flat.warnings.push(Warning {
                    location: Some(deck.location(s.src.file, s.src.line)),
                    message: format!("set {} names {i}.{label}, and {i} is not a defined instance", s.name),
                }),
            },
            SetItem::Name(n) => {
                let map = if nodes { &flat.nsets } else { &flat.elsets };
                match lookup(map, &prefix, n) {
                    Some(v) => ids.extend_from_slice(v),
                    None => flat.warnings.push(Warning {
                        location: Some(deck.location(s.src.file, s.src.line)),
                        message: format!("set {} names {n}, which is not a defined {} set", s.name, if nodes { "node" } else { "element" }),
                    }),
                }
            }
        }
    }
    // An assembly-level set keeps its own name; part/instance sets are qualified.
    let key = if s.instance.is_some() { s.name.clone() } else { qualify(&sc.prefix, &s.name) };
    let map = if nodes { &mut flat.nsets } else { &mut flat.elsets };
    if let Some(a) = asm_prefix {
        if !sc.prefix.is_empty() && s.instance.is_none() {
            map.entry(format!("{a}{key}")).or_default().extend_from_slice(&ids);
        }
    }
    map.entry(key).or_default().extend(ids);
}
