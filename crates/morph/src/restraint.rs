//! Keeps every mesh component held against rigid-body motion. Normal-only BCs leave the
//! in-plane rigid modes of a flat part free (a mechanism); when a component has no three
//! vector-BC nodes, three well-spread normal-BC nodes become full vectors (value·n, zero
//! tangential part), which fixes those modes without restraining in-plane deformation. A
//! component held by nothing but a coupling's reference node keeps that node (and the node
//! carrying its rotations) in place. A mode held only weakly gets one scalar support.

use twinmorph_fe::{FeModel, LoadCase, Prescribed};
use twinmorph_geom::vec::{dot, sub};

/// Returns the number of nodes converted.
pub fn ensure_restrained(model: &FeModel, coords: &[[f64; 3]], load: &mut LoadCase) -> usize {
    if twinmorph_fe::restraint::check_restrained(model, &model.coords, load).is_ok() {
        return 0;
    }
    let mut slot: std::collections::HashMap<u32, usize> = load.prescribed.iter().enumerate().map(|(k, (i, _))| (*i, k)).collect();
    let mut converted = 0;
    let links = twinmorph_fe::restraint::rotation_links(model);
    for comp in model.components() {
        let vectors = comp.iter().filter(|i| slot.get(i).is_some_and(|&k| matches!(load.prescribed[k].1, Prescribed::Vector(_)))).count();
        if vectors >= 3 {
            continue;
        }
        let normals: Vec<u32> = comp
            .iter()
            .copied()
            .filter(|i| slot.get(i).is_some_and(|&k| matches!(load.prescribed[k].1, Prescribed::Normal { .. })))
            .collect();
        if normals.is_empty() && vectors == 0 {
            // a rigid body whose nodes all follow its reference node: held where it is
            if let Some(c) = model.couplings.iter().find(|c| comp.binary_search(&c.reference).is_ok()) {
                let mut held = vec![c.reference];
                // a `ROT NODE` carries the body's rotations: hold it too
                held.extend(links.iter().filter(|l| l.0 == c.reference).map(|l| l.2));
                held.dedup();
                for k in held {
                    if let std::collections::hash_map::Entry::Vacant(e) = slot.entry(k) {
                        load.prescribed.push((k, Prescribed::Vector([0.0; 3])));
                        e.insert(load.prescribed.len() - 1);
                        converted += 1;
                    }
                }
            }
            continue;
        }
        for i in spread_three(&normals, coords) {
            let k = slot[&i];
            if let Prescribed::Normal { normal, value } = load.prescribed[k].1 {
                load.prescribed[k].1 = Prescribed::Vector([normal[0] * value, normal[1] * value, normal[2] * value]);
                converted += 1;
            }
        }
    }
    slot.clear();
    converted
}

/// Eigenvalue ratio below which a rigid mode counts as weakly held: normals tilted a few
/// degrees off a free direction hold it in theory, and the solution then slides along it.
const WEAK_MODE_REL: f64 = 1e-3;

/// Holds each rigid mode that the load case holds only weakly (an extrusion along its axis,
/// a flat flange in its plane) with one scalar support u·r = 0, where r is the mode's motion,
/// at the node without a BC that the mode moves most; the data cannot place the part along
/// such a mode, and one support per mode restrains no deformation. Returns the supports added.
pub fn hold_weak_modes(model: &FeModel, coords: &[[f64; 3]], load: &mut LoadCase) -> usize {
    // a node that a constraint moves (a rigid body's member …) cannot take a support
    let followers = model.follower_nodes();
    let free: Vec<bool> = model.nodes_in_elements().iter().zip(&followers).map(|(e, f)| *e && !f).collect();
    let mut prescribed: Vec<Option<Prescribed>> = vec![None; coords.len()];
    for (i, p) in &load.prescribed {
        prescribed[*i as usize] = Some(*p);
    }
    let mut added = 0;
    for comp in model.components() {
        if !comp.iter().any(|&k| free[k as usize]) || comp.iter().all(|&k| prescribed[k as usize].is_none()) {
            continue;
        }
        for _ in 0..6 {
            let held = twinmorph_fe::restraint::held_rotations(model, &prescribed);
            let gram = twinmorph_fe::restraint::rigid_mode_gram(coords, &comp, &prescribed, &held);
            let (ratio, mode) = gram.weakest();
            if ratio >= WEAK_MODE_REL || held_by_vectors(&comp, coords, &prescribed, |x| gram.motion_at(&mode, x)) {
                break;
            }
            let Some((node, r)) = support_node(&comp, coords, &prescribed, &free, |x| gram.motion_at(&mode, x)) else {
                break;
            };
            let l = dot(r, r).sqrt();
            if l <= 0.0 {
                break;
            }
            let support = Prescribed::Normal { normal: [r[0] / l, r[1] / l, r[2] / l], value: 0.0 };
            load.prescribed.push((node, support));
            prescribed[node as usize] = Some(support);
            added += 1;
        }
    }
    added
}

/// Whether the vector BCs alone hold `motion` at least as firmly as one support at its
/// longest lever would: data-placed points fix the mode, however small its share of the
/// whole Gram matrix (a long tube's spin, held by the rings at its ends, is a tiny share).
fn held_by_vectors(comp: &[u32], coords: &[[f64; 3]], prescribed: &[Option<Prescribed>], motion: impl Fn([f64; 3]) -> [f64; 3]) -> bool {
    let moved = |k: u32| {
        let r = motion(coords[k as usize]);
        dot(r, r)
    };
    let by_vectors: f64 = comp.iter().filter(|&&k| matches!(prescribed[k as usize], Some(Prescribed::Vector(_)))).map(|&k| moved(k)).sum();
    let lever = comp.iter().map(|&k| moved(k)).fold(0.0, f64::max);
    lever > 0.0 && by_vectors >= lever
}

/// The `free` node (in an element, moved by no constraint) without a BC that `motion` moves
/// farthest, where one scalar support holds the mode with the longest lever.
fn support_node(
    comp: &[u32],
    coords: &[[f64; 3]],
    prescribed: &[Option<Prescribed>],
    free: &[bool],
    motion: impl Fn([f64; 3]) -> [f64; 3],
) -> Option<(u32, [f64; 3])> {
    comp.iter()
        .copied()
        .filter(|&k| free[k as usize] && prescribed[k as usize].is_none())
        .map(|k| (k, motion(coords[k as usize])))
        .max_by(|a, b| dot(a.1, a.1).total_cmp(&dot(b.1, b.1)))
}

/// Three nodes far apart and not collinear: farthest from the centroid, farthest from that,
/// farthest from the line through both.
fn spread_three(nodes: &[u32], coords: &[[f64; 3]]) -> Vec<u32> {
    if nodes.len() <= 3 {
        return nodes.to_vec();
    }
    let p = |i: u32| coords[i as usize];
    let mut c = [0.0; 3];
    for &i in nodes {
        for (ck, pk) in c.iter_mut().zip(p(i)) {
            *ck += pk / nodes.len() as f64;
        }
    }
    let far = |from: [f64; 3]| {
        *nodes
            .iter()
            .max_by(|&&a, &&b| {
                let (da, db) = (sub(p(a), from), sub(p(b), from));
                dot(da, da).total_cmp(&dot(db, db))
            })
            .unwrap_or(&nodes[0])
    };
    let a = far(c);
    let b = far(p(a));
    let ab = sub(p(b), p(a));
    let lab = dot(ab, ab).max(1e-300);
    let off_line = |i: u32| {
        let d = sub(p(i), p(a));
        let t = dot(d, ab) / lab;
        let r = [d[0] - t * ab[0], d[1] - t * ab[1], d[2] - t * ab[2]];
        dot(r, r)
    };
    let third = *nodes.iter().max_by(|&&x, &&y| off_line(x).total_cmp(&off_line(y))).unwrap_or(&nodes[0]);
    vec![a, b, third]
}
