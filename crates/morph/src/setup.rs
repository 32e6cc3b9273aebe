//! Builds the fixed parts of a morph [`Problem`] from plain arrays: the shell
//! surface, measured nodes, FE perimeter nodes and the scan's outline.

use crate::mesh_info;
use crate::params::PerimeterParams;
use crate::problem::{Problem, ScanOutline};
use twinmorph_fe::FeModel;
use twinmorph_geom::{BvhIndex, ClosestPoint, Face, FeSurface, QueryOptions, QueryOrder};

/// Everything fixed for a morph of `model` onto the scan behind `scan`: the surface, the
/// measured nodes, the scan outline, and the registered perimeter targets (Algorithm 1
/// lines 2–3 and 10–12). `measured_elements[e]`: element e faces the scan.
pub fn problem<'a>(model: &'a FeModel, measured_elements: &[bool], scan: &'a BvhIndex, perimeters: &PerimeterParams) -> Problem<'a> {
    let mesh = scan.mesh();
    let s = surface(model, measured_elements, mesh.vertices.len(), &mesh.faces);
    let measured_faces = s.measured_faces(measured_elements);
    let element_size = mesh_info::median_edge(&model.coords, &s.faces);
    let mut reg = crate::perimeters::register(&model.coords, &measured_faces, &mesh.vertices, &mesh.faces, element_size, perimeters);
    // a node a constraint moves follows the solution: it takes no BC of its own
    let followers = model.follower_nodes();
    let mut measured: Vec<bool> = s.measured.iter().zip(&followers).map(|(m, f)| *m && !f).collect();
    let mut warnings = s.warnings;
    let sheets = crate::sheets::Sheets::of(&s.faces, model.coords.len());
    if let Some(sheets) = &sheets {
        let hidden = hidden_at_start(&model.coords, &measured, sheets, scan);
        for &i in &hidden {
            measured[i as usize] = false;
        }
        if !hidden.is_empty() {
            warnings.push(format!(
                "{} measured nodes lie behind another sheet of the model as the scan sees it (their closest scan point is nearer to another sheet): not measured, they follow the FE solution; --measured names the sets that face the scan",
                hidden.len()
            ));
        }
    }
    // followers and hidden nodes take no perimeter target either
    reg.targets.retain(|&(i, _)| !followers[i as usize] && (measured[i as usize] || !s.measured[i as usize]));
    Problem {
        model,
        faces: s.faces,
        measured,
        fe_perimeter: s.fe_perimeter,
        scan,
        scan_outline: s.scan_outline,
        perimeter_targets: reg.targets,
        perimeter_summary: reg.summary,
        warnings,
        notes: s.notes,
        scan_parts: sheets.as_ref().and_then(|_| crate::sheets::ScanParts::of(scan.mesh())),
        sheets,
    }
}

/// The measured nodes of the nominal model hidden behind another sheet, and every measured
/// node of a sheet hidden for the most part: where the scan runs between two sheets (a flange
/// under its skin) the distances cannot tell them apart, and the sheet decides.
fn hidden_at_start(coords: &[[f64; 3]], measured: &[bool], sheets: &crate::sheets::Sheets, scan: &BvhIndex) -> Vec<u32> {
    let queried: Vec<u32> = (0..coords.len() as u32).filter(|&i| measured[i as usize]).collect();
    let at: Vec<[f64; 3]> = queried.iter().map(|&i| coords[i as usize]).collect();
    let hits = scan.closest_batch(&at, &QueryOrder::morton(&at), &QueryOptions::default(), None, true);
    let seen: Vec<(u32, [f64; 3], f64)> = queried.iter().zip(&hits).filter_map(|(&i, h)| h.map(|h| (i, h.point, h.distance))).collect();
    let hidden = sheets.hidden(coords, &seen);
    let mut tally: std::collections::HashMap<u32, (usize, usize)> = std::collections::HashMap::new();
    for (s, &h) in seen.iter().zip(&hidden) {
        let t = tally.entry(sheets.sheet_of(s.0)).or_default();
        t.0 += usize::from(h);
        t.1 += 1;
    }
    let mostly_hidden = |i: u32| tally.get(&sheets.sheet_of(i)).is_some_and(|&(h, n)| 2 * h > n);
    seen.iter().zip(hidden).filter(|(s, h)| *h || mostly_hidden(s.0)).map(|(s, _)| s.0).collect()
}

/// Scan components under this share of the scan's area are debris candidates …
pub const DEBRIS_MAX_SHARE: f64 = 0.01;
/// … and debris when they float more than this (mm, median) off the rest of the scan: a
/// scanned surface's own noise and gaps stay far below it.
pub const DEBRIS_MIN_OFFSET: f64 = 1.0;

/// A scan vertex standing off its neighbours by more than this (mm, and more than the scan's
/// noise allows) is a spike.
pub const SPIKE_MIN_OFFSET: f64 = 0.2;

/// The scan without floating debris and with its spikes pressed back, and report lines.
pub fn cleaned_scan(scan: &twinmorph_geom::TriMesh) -> (twinmorph_geom::TriMesh, Vec<String>) {
    let (kept, debris) = scan_without_debris(scan);
    let (kept, spikes) = kept.without_spikes(SPIKE_MIN_OFFSET);
    let mut lines: Vec<String> = debris.into_iter().collect();
    if spikes > 0 {
        lines.push(format!(
            "{spikes} scan vertices stood off their neighbours by more than {SPIKE_MIN_OFFSET} mm (spikes): pressed back onto them"
        ));
    }
    (kept, lines)
}

/// The scan without floating debris, and a report line for what was dropped.
pub fn scan_without_debris(scan: &twinmorph_geom::TriMesh) -> (twinmorph_geom::TriMesh, Option<String>) {
    let (kept, debris) = scan.without_debris(DEBRIS_MAX_SHARE, DEBRIS_MIN_OFFSET);
    if debris.is_empty() {
        return (kept, None);
    }
    let triangles: usize = debris.iter().map(|d| d.triangles).sum();
    let area: f64 = debris.iter().map(|d| d.area).sum();
    let (lo, hi) = debris.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), d| (lo.min(d.offset), hi.max(d.offset)));
    let line = format!(
        "{} small scan components ({triangles} triangles, {area:.1} mm²) float {lo:.1}–{hi:.1} mm off the rest of the scan: dropped as debris",
        debris.len()
    );
    (kept, Some(line))
}

/// The surface facts the loop needs, from the model and the scan triangles.
#[derive(Debug, Clone, Default)]
pub struct SurfaceSetup {
    /// Shell faces (dense node indices).
    pub faces: Vec<Vec<u32>>,
    /// Element index of each face.
    pub face_elements: Vec<u32>,
    pub measured: Vec<bool>,
    pub fe_perimeter: Vec<bool>,
    pub scan_outline: ScanOutline,
    /// Findings worth telling the user (inconsistent orientation, degenerate shells).
    pub warnings: Vec<String>,
    /// Findings worth a log line only.
    pub notes: Vec<String>,
}

impl SurfaceSetup {
    /// The faces of the measured elements.
    pub fn measured_faces(&self, measured_elements: &[bool]) -> Vec<Vec<u32>> {
        let measured = |e: u32| measured_elements.get(e as usize).copied().unwrap_or(false);
        self.faces.iter().zip(&self.face_elements).filter(|(_, &e)| measured(e)).map(|(f, _)| f.clone()).collect()
    }
}

/// `measured_elements[e]`: element e faces the scan (only shells count). Faces are the shell
/// elements with collapsed corners dropped (`a b c c` is a triangle) and their orientation
/// made consistent per connected component, so that node normals do not cancel where a
/// deck's elements are numbered the other way round; the deck itself is not changed.
pub fn surface(model: &FeModel, measured_elements: &[bool], scan_vertices: usize, scan_faces: &[[u32; 3]]) -> SurfaceSetup {
    let n = model.coords.len();
    let mut s = SurfaceSetup { measured: vec![false; n], ..Default::default() };
    let mut faces = Vec::new();
    let mut degenerate = Vec::new();
    for (e, el) in model.elements.iter().enumerate() {
        if !el.family.is_shell() {
            continue;
        }
        let sub: Option<Vec<Face>> = el
            .shell_faces()
            .iter()
            .map(|f| {
                Face::from_nodes_collapsed(f).filter(|f| {
                    let v = f.nodes();
                    (0..v.len()).all(|k| !v[..k].contains(&v[k]))
                })
            })
            .collect();
        let Some(sub) = sub.filter(|s| !s.is_empty()) else {
            degenerate.push(el.id);
            continue;
        };
        for face in sub {
            faces.push(face);
            s.face_elements.push(e as u32);
        }
        if measured_elements.get(e).copied().unwrap_or(false) {
            for &v in &el.nodes {
                s.measured[v as usize] = true;
            }
        }
    }
    if !degenerate.is_empty() {
        s.warnings.push(format!(
            "{} degenerate shell elements (repeated nodes) are not part of the morphed surface; first ids: {:?}",
            degenerate.len(),
            &degenerate[..degenerate.len().min(5)]
        ));
    }
    match FeSurface::new(model.coords.clone(), faces.clone()) {
        Ok(mut surface) => {
            let report = surface.orient();
            if !report.flipped.is_empty() {
                s.notes.push(format!(
                    "{} shell elements are numbered against their neighbours; normals use the consistent orientation",
                    report.flipped.len()
                ));
            }
            for (component, face) in &report.inconsistent {
                let id = model.elements[s.face_elements[*face as usize] as usize].id;
                s.warnings.push(format!(
                    "surface component {component} cannot be oriented consistently (non-orientable near element {id}); node normals there may be poor"
                ));
            }
            faces = surface.faces;
        }
        Err(e) => s.warnings.push(format!("surface check failed ({e}); element orientation used as given")),
    }
    s.faces = faces.iter().map(|f| f.nodes().to_vec()).collect();
    s.fe_perimeter = mesh_info::boundary_nodes(&model.coords, &s.faces);
    s.scan_outline = ScanOutline::of(scan_vertices, scan_faces);
    s
}
