//! A verification scan made from any deck: its shells moved by a known smooth field, split
//! once (the scan at half the element size), with the floor of the truth mesh.

use super::field::KnownField;
use crate::morph::scan_to_model::{node_regions, scan_to_model, ModelIndex, ScanToModel};
use std::collections::HashMap;
use twinmorph_solver_api::FeModel;

/// The scan of a deck's shells after a known field, and what the truth mesh reaches on it.
pub struct DeckScan {
    pub coords: Vec<[f64; 3]>,
    pub tris: Vec<[u32; 3]>,
    /// The nominal (unmoved) position of each scan vertex.
    pub nominal: Vec<[f64; 3]>,
    pub floor: ScanToModel,
    pub amplitude: f64,
}

/// The shell faces of `model` as triangles (quads split along 0–2), less the shells whose
/// nodes all follow a constraint (a tool made rigid is no part of the scanned part).
fn shell_triangles(model: &FeModel) -> Vec<[u32; 3]> {
    let followers = model.follower_nodes();
    let mut tris = Vec::new();
    for e in model.elements.iter().filter(|e| e.family.is_shell() && !e.nodes.iter().all(|&n| followers[n as usize])) {
        for f in e.shell_faces() {
            match *f.as_slice() {
                [a, b, c] => tris.push([a, b, c]),
                [a, b, c, d] => tris.extend([[a, b, c], [a, c, d]]),
                _ => {}
            }
        }
    }
    tris
}

/// Each triangle split into four at its edge midpoints, shared between neighbours.
fn split_once(coords: &mut Vec<[f64; 3]>, tris: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut at = |a: u32, b: u32, coords: &mut Vec<[f64; 3]>| {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (coords[a as usize], coords[b as usize]);
            coords.push([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])]);
            coords.len() as u32 - 1
        })
    };
    let mut out = Vec::with_capacity(4 * tris.len());
    for &[a, b, c] in tris {
        let (ab, bc, ca) = (at(a, b, coords), at(b, c, coords), at(c, a, coords));
        out.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    out
}

/// The scan of `model`'s shells under a springback field of `amplitude` mm (default: 1 % of
/// the shells' diagonal); `None` when the model has no shells.
pub fn scan_of(model: &FeModel, amplitude: Option<f64>) -> Option<DeckScan> {
    let faces = shell_triangles(model);
    if faces.is_empty() {
        return None;
    }
    let mut used = vec![false; model.coords.len()];
    faces.iter().flatten().for_each(|&n| used[n as usize] = true);
    let shell_nodes: Vec<[f64; 3]> = model.coords.iter().zip(&used).filter(|(_, u)| **u).map(|(p, _)| *p).collect();
    let mut field = KnownField::for_points(&shell_nodes, 0.0);
    let diagonal = twinmorph_geom::vec::dist(field.lo, field.hi);
    field.amplitude = amplitude.unwrap_or(0.01 * diagonal);
    let mut nominal = model.coords.clone();
    let tris = split_once(&mut nominal, &faces);
    let coords: Vec<[f64; 3]> = nominal.iter().map(|&p| field.apply(p)).collect();
    let truth: Vec<[f64; 3]> = model.coords.iter().map(|&p| field.apply(p)).collect();
    let shells: Vec<Vec<u32>> = model.elements.iter().flat_map(|e| e.shell_faces()).collect();
    let h = crate::morph::mesh_info::median_edge(&truth, &shells);
    let scan = twinmorph_geom::TriMesh { vertices: coords.clone(), faces: tris.clone() };
    let points: Vec<[f64; 3]> = scan.vertices.iter().zip(scan.used_vertices()).filter(|(_, u)| *u).map(|(p, _)| *p).collect();
    let floor = scan_to_model(&points, 1, &truth, &ModelIndex::new(&truth, &shells, points.len()), &node_regions(&truth, &shells), h);
    Some(DeckScan { coords, tris, nominal, floor, amplitude: field.amplitude })
}
