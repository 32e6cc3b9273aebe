//! What stays fixed for a whole morph, and the node-to-scan matching with its one coverage
//! rule (used by the loop, its reports and `twinmorph compare`).

use crate::boundary::{self, ScanMatch};
use crate::report::{DistanceStats, PerimeterSummary};
use std::collections::HashSet;
use twinmorph_fe::FeModel;
use twinmorph_geom::topo::EdgeTable;
use twinmorph_geom::vec::{dot, sub};
use twinmorph_geom::{BvhIndex, ClosestPoint, Hit, QueryOptions, QueryOrder};

/// Below this fraction of covered measured nodes a morph is refused as an input problem: the
/// scan is of something else, or in another frame or unit, or of a small part of the model.
pub const MIN_COVERED_FRACTION: f64 = 0.1;

/// Everything fixed for the whole morph.
pub struct Problem<'a> {
    /// The nominal model (its coordinates are the start unless resuming).
    pub model: &'a FeModel,
    /// Shell faces of the morphable surface (dense node indices).
    pub faces: Vec<Vec<u32>>,
    /// Nodes of the measured sets.
    pub measured: Vec<bool>,
    /// Nodes on FE perimeters (seeds of "remove rows").
    pub fe_perimeter: Vec<bool>,
    pub scan: &'a BvhIndex,
    pub scan_outline: ScanOutline,
    /// Registered target positions of matched FE perimeter nodes.
    pub perimeter_targets: Vec<(u32, [f64; 3])>,
    pub perimeter_summary: PerimeterSummary,
    /// Findings of the setup, carried into the report's warnings.
    pub warnings: Vec<String>,
    /// Findings worth a log line but not a warning (elements numbered against their neighbours).
    pub notes: Vec<String>,
    /// The shell components of a model of several: a node behind another sheet is not covered.
    pub sheets: Option<crate::sheets::Sheets>,
    /// The scan's parts when it has several and the model several sheets.
    pub scan_parts: Option<crate::sheets::ScanParts>,
}

/// The scan's outline: its boundary vertices and edges (`(min, max)` vertex pairs).
#[derive(Debug, Clone, Default)]
pub struct ScanOutline {
    pub vertices: Vec<bool>,
    pub edges: HashSet<(u32, u32)>,
}

impl ScanOutline {
    pub fn of(vertex_count: usize, faces: &[[u32; 3]]) -> ScanOutline {
        let mut o = ScanOutline { vertices: vec![false; vertex_count], edges: HashSet::new() };
        for [a, b] in EdgeTable::new(faces).boundary_edges() {
            o.vertices[a as usize] = true;
            o.vertices[b as usize] = true;
            o.edges.insert((a.min(b), a.max(b)));
        }
        o
    }

    /// Does a closest point with barycentric `bary` in triangle `face` lie on the outline?
    /// On an edge when one coordinate is (near) zero, on a vertex when two are.
    pub fn holds(&self, face: [u32; 3], bary: [f64; 3]) -> bool {
        let tiny = 1e-9;
        let zero: Vec<usize> = (0..3).filter(|&k| bary[k] <= tiny).collect();
        match zero.len() {
            0 => false,
            1 => {
                let (a, b) = (face[(zero[0] + 1) % 3], face[(zero[0] + 2) % 3]);
                self.edges.contains(&(a.min(b), a.max(b)))
            }
            _ => {
                let v = (0..3).find(|k| !zero.contains(k)).unwrap_or(0);
                self.vertices[face[v] as usize]
            }
        }
    }

    /// The scan match of a closest-point hit.
    pub fn scan_match(&self, scan_faces: &[[u32; 3]], h: &Hit) -> ScanMatch {
        let on_boundary = self.holds(scan_faces[h.tri as usize], h.bary);
        ScanMatch { point: h.point, normal: h.normal, distance: h.distance, on_boundary }
    }
}

/// The coverage rule: a node at `x` (unit normal `normal`, mean edge `h`) is covered by its
/// match when the match is within `coverage_distance` and not off to the side of the scan's
/// outline. Returns (distance, signed distance along the node normal) of a covered node; for
/// a node just past the outline the distance is its offset from the scan's plane there, as the
/// rest is the outline's own position, which no BC of the node can change.
pub fn covered_sample(m: &ScanMatch, x: [f64; 3], normal: [f64; 3], h: f64, coverage_distance: f64) -> Option<(f64, f64)> {
    if m.distance > coverage_distance || boundary::is_uncovered(m, x, h) {
        return None;
    }
    let d = sub(m.point, x);
    let distance = if m.on_boundary { dot(d, m.normal).abs() } else { m.distance };
    Some((distance, dot(d, normal)))
}

/// The closest scan point of every measured node, and the distance statistics over the covered ones.
#[derive(Clone)]
pub struct Matches {
    pub matches: Vec<Option<ScanMatch>>,
    pub stats: DistanceStats,
    /// For nodes on a sharp FE fold where the scan is sharp too: the point of the scan's fold.
    pub folds: Vec<Option<[f64; 3]>>,
    /// Nodes whose closest point lay on another sheet's scan part, matched on their own.
    pub strays: usize,
}

/// How far (element sizes) the meeting line of a fold's two scan planes may lie off the scan
/// for the scan's fold to count as sharp there: a rounded scan bend lies farther inside.
const FOLD_ON_SCAN: f64 = 0.02;

impl Problem<'_> {
    /// Match the nodes at `coords` to the scan (`order`: the query order of the model's nodes).
    pub fn match_scan(&self, coords: &[[f64; 3]], order: &QueryOrder, geometry: &crate::step::Geometry, coverage_distance: f64) -> Matches {
        let (normals, mean_edge) = (&geometry.normals, &geometry.mean_edge);
        let mut hits = self.scan.closest_batch(coords, order, &QueryOptions::default(), None, true);
        let strays = match (&self.sheets, &self.scan_parts) {
            (Some(sheets), Some(parts)) => parts.keep_to_own_parts(sheets, coords, &self.measured, &mut hits),
            _ => 0,
        };
        let faces = &self.scan.mesh().faces;
        let matches: Vec<Option<ScanMatch>> = hits
            .iter()
            .enumerate()
            .map(|(i, h)| if self.measured[i] { h.as_ref().map(|h| self.scan_outline.scan_match(faces, h)) } else { None })
            .collect();
        let matches = self.without_hidden(coords, matches);
        let samples: Vec<(f64, f64)> = matches
            .iter()
            .enumerate()
            .filter_map(|(i, m)| covered_sample(m.as_ref()?, coords[i], normals[i], mean_edge[i], coverage_distance))
            .collect();
        let folds = (0..coords.len()).map(|i| self.fold_point(coords, geometry, &matches, i, coverage_distance)).collect();
        Matches { stats: DistanceStats::from_samples(&samples), matches, folds, strays }
    }

    /// `matches` with the nodes now hidden behind another sheet taken out: they are not covered.
    fn without_hidden(&self, coords: &[[f64; 3]], mut matches: Vec<Option<ScanMatch>>) -> Vec<Option<ScanMatch>> {
        let Some(sheets) = &self.sheets else { return matches };
        let seen: Vec<(u32, [f64; 3], f64)> =
            matches.iter().enumerate().filter_map(|(i, m)| m.map(|m| (i as u32, m.point, m.distance))).collect();
        for (s, hidden) in seen.iter().zip(sheets.hidden(coords, &seen)) {
            if hidden {
                matches[s.0 as usize] = None;
            }
        }
        matches
    }

    /// The scan's fold next to fold node `i`: where the scan planes at its two partners' matches
    /// meet, nearest to the node, taken onto the scan. None unless the planes meet at 45° or
    /// more and that line lies on the scan (a sharp scan fold, not a rounded bend).
    fn fold_point(
        &self,
        coords: &[[f64; 3]],
        g: &crate::step::Geometry,
        matches: &[Option<ScanMatch>],
        i: usize,
        reach: f64,
    ) -> Option<[f64; 3]> {
        let [a, b] = g.folds.get(i).copied().flatten()?;
        matches[i]?;
        let plane = |j: u32| {
            covered_sample(matches[j as usize].as_ref()?, coords[j as usize], g.normals[j as usize], g.mean_edge[j as usize], reach)
                .and(matches[j as usize])
        };
        let (pa, pb) = (plane(a)?, plane(b)?);
        let c = dot(pa.normal, pb.normal);
        if c.abs() > 45f64.to_radians().cos() {
            return None;
        }
        let x = coords[i];
        let (ra, rb) = (dot(sub(pa.point, x), pa.normal), dot(sub(pb.point, x), pb.normal));
        let det = 1.0 - c * c;
        let (alpha, beta) = ((ra - c * rb) / det, (rb - c * ra) / det);
        let line: [f64; 3] = std::array::from_fn(|k| x[k] + alpha * pa.normal[k] + beta * pb.normal[k]);
        let hit = self.scan.closest(line, &QueryOptions::default(), None)?;
        (hit.distance <= FOLD_ON_SCAN * g.mean_edge[i]).then_some(hit.point)
    }
}

/// Signed node-to-scan distance along the node normal; NaN where not measured or not covered.
pub fn signed_distances(
    matches: &[Option<ScanMatch>],
    coords: &[[f64; 3]],
    normals: &[[f64; 3]],
    mean_edge: &[f64],
    coverage_distance: f64,
) -> Vec<f64> {
    (0..coords.len())
        .map(|i| {
            matches[i]
                .as_ref()
                .and_then(|m| covered_sample(m, coords[i], normals[i], mean_edge[i], coverage_distance))
                .map_or(f64::NAN, |s| s.1)
        })
        .collect()
}
