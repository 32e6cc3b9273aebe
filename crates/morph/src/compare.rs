//! `twinmorph compare`'s core: node-to-scan distances under the loop's coverage rule, Table-4
//! quality and the perimeters of both sides, as a report and per-node fields for a VTU.

use crate::problem::{covered_sample, ScanOutline};
use crate::report::DistanceStats;
use crate::scan_to_model::PointToModel;
use serde::Serialize;
use std::collections::BTreeMap;
use twinmorph_fe::FeModel;
use twinmorph_geom::quality::fail;
use twinmorph_geom::{check_quality, BvhIndex, ClosestPoint, Face, FeSurface, QualityLimits, QueryOptions, QueryOrder, Scan, V3};

/// Why a model cannot be compared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    #[error("the model has no shell elements (S3/S4/S4R…) to compare")]
    NoShells,
    #[error("element {id} ({type_name}) has {nodes} nodes")]
    BadShell { id: i64, type_name: String, nodes: usize },
    #[error("{0}")]
    Surface(String),
}

/// The node-to-scan distances of a comparison: [`DistanceStats`] over the covered shell nodes.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CoveredDistances {
    /// Nodes on shell elements.
    pub nodes: usize,
    /// The coverage distance (mm) of the coverage rule ([`covered_sample`]).
    #[serde(rename = "cover_mm")]
    pub coverage_distance: f64,
    #[serde(flatten)]
    pub stats: DistanceStats,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PerimeterInfo {
    pub closed: bool,
    pub nodes: usize,
    pub length: f64,
    pub centroid: V3,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct QualityInfo {
    pub checked: usize,
    pub failing: usize,
    /// Failing elements per criterion.
    pub per_criterion: BTreeMap<String, usize>,
    /// Failing elements: deck id and the names of the failed criteria.
    pub elements: Vec<FailingElement>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FailingElement {
    pub id: i64,
    pub failed: Vec<String>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ScanInfo {
    pub vertices: usize,
    pub triangles: usize,
    pub degenerate: usize,
    /// Input triangles dropped because corners coincided after welding.
    pub collapsed: usize,
    pub non_manifold_edges: usize,
    pub components: usize,
    pub scale: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CompareReport {
    pub model: String,
    pub scan: String,
    pub shell_elements: usize,
    pub scan_info: ScanInfo,
    pub distance: CoveredDistances,
    /// The other way round: every scan vertex over the model to the shell surface, by region.
    pub scan_to_model: crate::scan_to_model::ScanToModel,
    pub quality: QualityInfo,
    /// Orientation: components of the shell surface that cannot be oriented consistently.
    pub inconsistent_orientation_components: usize,
    pub model_perimeters: Vec<PerimeterInfo>,
    /// Scan boundary loops, longest first (holes and noise give many small ones).
    pub scan_perimeters: Vec<PerimeterInfo>,
}

/// Per-node and per-element fields for the VTU, and per scan vertex for the scan's VTU.
pub struct Fields {
    pub coords: Vec<V3>,
    pub cells: Vec<Vec<u32>>,
    pub distance: Vec<f64>,
    pub signed: Vec<f64>,
    pub normals: Vec<V3>,
    pub covered: Vec<u8>,
    pub quality: Vec<u8>,
    /// Distance of each scan vertex to the model (NaN beside its outline or on no triangle).
    pub scan_to_model: Vec<f64>,
    /// 0 interior, 1 near the outline, 2 near an outline corner, 3 beside the outline.
    pub scan_region: Vec<u8>,
}

/// Compare the shell surface of `model` with `scan`; `coverage_distance` as in the morph loop.
pub fn compare(model: &FeModel, scan: &Scan, coverage_distance: f64) -> Result<(CompareReport, Fields), CompareError> {
    let shells: Vec<usize> = (0..model.elements.len()).filter(|&i| model.elements[i].family.is_shell()).collect();
    if shells.is_empty() {
        return Err(CompareError::NoShells);
    }
    let faces = shells
        .iter()
        .flat_map(|&i| {
            let e = &model.elements[i];
            let bad = || CompareError::BadShell { id: e.id, type_name: e.type_name.clone(), nodes: e.nodes.len() };
            let sub = e.shell_faces();
            let whole = if sub.is_empty() { vec![Err(bad())] } else { vec![] };
            sub.into_iter().map(move |f| Face::from_nodes_collapsed(&f).ok_or_else(bad)).chain(whole)
        })
        .collect::<Result<Vec<Face>, CompareError>>()?;
    let mut surface = FeSurface::new(model.coords.clone(), faces).map_err(|e| CompareError::Surface(e.to_string()))?;
    let orientation = surface.orient();
    let mut f = Fields {
        coords: surface.coords.clone(),
        cells: surface.faces.iter().map(|x| x.nodes().to_vec()).collect(),
        distance: Vec::new(),
        signed: Vec::new(),
        normals: surface.vertex_normals(),
        covered: Vec::new(),
        quality: vec![0; surface.faces.len()],
        scan_to_model: Vec::new(),
        scan_region: Vec::new(),
    };
    let distance = node_distances(&mut f, scan, coverage_distance);
    let scan_to_model = scan_to_model_fields(&mut f, scan);
    let q = check_quality(&surface.coords, &surface.faces, &QualityLimits::default());
    for &(e, flags) in &q.failing {
        f.quality[e as usize] = flags;
    }
    let names = |flags: u8| (0..5).filter(|b| flags & (1 << b) != 0).map(|b| fail::NAMES[b].to_string()).collect::<Vec<_>>();
    let quality = QualityInfo {
        checked: q.checked,
        failing: q.failing.len(),
        per_criterion: fail::NAMES.iter().zip(q.per_criterion).map(|(n, c)| (n.to_string(), c)).collect(),
        elements: q
            .failing
            .iter()
            .map(|&(e, fl)| FailingElement { id: model.elements[shells[e as usize]].id, failed: names(fl) })
            .collect(),
    };
    let info =
        |p: &twinmorph_geom::Perimeter| PerimeterInfo { closed: p.closed, nodes: p.nodes.len(), length: p.length, centroid: p.centroid };
    let r = &scan.report;
    let report = CompareReport {
        model: String::new(),
        scan: String::new(),
        shell_elements: shells.len(),
        scan_info: ScanInfo {
            vertices: r.vertices,
            triangles: r.triangles,
            degenerate: r.degenerate.len(),
            collapsed: r.collapsed,
            non_manifold_edges: r.non_manifold_edges.len(),
            components: r.components,
            scale: 1.0,
        },
        distance,
        scan_to_model,
        quality,
        inconsistent_orientation_components: orientation.inconsistent.len(),
        model_perimeters: surface.perimeters().iter().map(info).collect(),
        scan_perimeters: r.boundaries.iter().map(info).collect(),
    };
    Ok((report, f))
}

/// Scan-to-model of every scan vertex that triangles use, and its per-vertex fields in `f`.
fn scan_to_model_fields(f: &mut Fields, scan: &Scan) -> crate::scan_to_model::ScanToModel {
    let regions = crate::scan_to_model::node_regions(&f.coords, &f.cells);
    let h = crate::mesh_info::median_edge(&f.coords, &f.cells);
    let used = scan.mesh.used_vertices();
    let per_vertex = crate::scan_to_model::per_point(&scan.mesh.vertices, &f.coords, &f.cells, &regions, h);
    let on_faces: Vec<PointToModel> = per_vertex.iter().zip(&used).filter(|(_, &u)| u).map(|(r, _)| *r).collect();
    f.scan_to_model = per_vertex
        .iter()
        .zip(&used)
        .map(|(r, &u)| match r {
            PointToModel::Over { distance, .. } if u => *distance,
            _ => f64::NAN,
        })
        .collect();
    f.scan_region = per_vertex
        .iter()
        .map(|r| match r {
            PointToModel::Over { region, .. } => *region as u8,
            PointToModel::Beside => 3,
        })
        .collect();
    crate::scan_to_model::summary(&on_faces)
}

/// Distances of the shell nodes in `f` to the scan, into `f`'s per-node fields; statistics over
/// the covered ones. No search limit: the VTU shows the distances of uncovered nodes too.
fn node_distances(f: &mut Fields, scan: &Scan, coverage_distance: f64) -> CoveredDistances {
    let n = f.coords.len();
    let mut on_shell = vec![false; n];
    f.cells.iter().flatten().for_each(|&v| on_shell[v as usize] = true);
    let index = BvhIndex::build(&scan.mesh);
    let hits = index.closest_batch(&f.coords, &QueryOrder::morton(&f.coords), &QueryOptions::default(), None, true);
    let outline = ScanOutline::of(scan.mesh.vertices.len(), &scan.mesh.faces);
    let (_, mean_edge) = crate::mesh_info::edge_lengths(&f.coords, &f.cells);
    f.distance = vec![f64::NAN; n];
    f.signed = vec![f64::NAN; n];
    f.covered = vec![0; n];
    let mut samples = Vec::new();
    for i in (0..n).filter(|&i| on_shell[i]) {
        let Some(h) = hits[i] else { continue };
        let m = outline.scan_match(&scan.mesh.faces, &h);
        let (x, normal) = (f.coords[i], f.normals[i]);
        f.distance[i] = h.distance;
        f.signed[i] = twinmorph_geom::vec::dot(twinmorph_geom::vec::sub(h.point, x), normal);
        if let Some(s) = covered_sample(&m, x, normal, mean_edge[i], coverage_distance) {
            f.covered[i] = 1;
            samples.push(s);
        }
    }
    CoveredDistances { nodes: on_shell.iter().filter(|&&b| b).count(), coverage_distance, stats: DistanceStats::from_samples(&samples) }
}
