//! Scan input: STL (binary/ASCII), PLY and OBJ into a welded [`TriMesh`] with a report of
//! defects (degenerate triangles, non-manifold edges, boundary loops, components).

mod obj;
mod ply;
mod stl;
mod weld;

pub use weld::weld;

use crate::mesh::TriMesh;
use crate::perimeter::{perimeters, Perimeter};
use crate::topo::{face_components, EdgeTable};
use crate::vec::{cross, dist, norm, sub, V3};
use std::path::{Path, PathBuf};

/// Unindexed triangles as read from a file.
pub(crate) type Soup = Vec<[V3; 3]>;

/// Why a scan could not be read. Every variant names the file; positions are facets, lines or
/// elements of that file.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    #[error("{}: {source}", file.display())]
    Io { file: PathBuf, source: std::io::Error },
    #[error("{}: unknown scan format (expected .stl, .ply or .obj)", file.display())]
    UnknownFormat { file: PathBuf },
    #[error("{}: binary STL header declares {declared} triangles ({expected} bytes) but the file has {actual} bytes (truncated or corrupt)", file.display())]
    StlSize { file: PathBuf, declared: u64, expected: u64, actual: u64 },
    #[error("{}: {actual} bytes is too short for a binary STL (84-byte header and count) and it is not ASCII STL", file.display())]
    ShortStl { file: PathBuf, actual: u64 },
    #[error("{}:{line}: {msg}", file.display())]
    Parse { file: PathBuf, line: usize, msg: String },
    #[error("{}: PLY: {msg}", file.display())]
    Ply { file: PathBuf, msg: String },
    #[error("{}: non-finite coordinate {value} at {at}", file.display())]
    NonFinite { file: PathBuf, at: String, value: f64 },
    #[error("{}: coordinate {value:e} is out of range (|x| > 1e15)", file.display())]
    OutOfRange { file: PathBuf, value: f64 },
    #[error("{}: the scan contains no triangles", file.display())]
    Empty { file: PathBuf },
    #[error("{}: all {count} triangles are degenerate (zero area)", file.display())]
    AllDegenerate { file: PathBuf, count: usize },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScanFormat {
    Stl,
    Ply,
    Obj,
}

/// Reading options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// Vertices closer than this are merged. `None`: 1e-7 × the bounding-box diagonal (below
    /// the f32 resolution STL files are written with, far below any scan's triangle size).
    pub weld_tolerance: Option<f64>,
    /// Multiply all coordinates by this (e.g. 25.4 for a scan in inches and a model in mm).
    pub scale: f64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions { weld_tolerance: None, scale: 1.0 }
    }
}

/// What was found in a scan. Degenerate triangles are kept in the mesh (they are valid
/// closest-point targets); triangles that collapse to an edge or point when welding are dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanReport {
    pub format: Option<ScanFormat>,
    /// Triangles in the file (after polygon triangulation).
    pub input_triangles: usize,
    /// Unshared corner count before welding (3 × input triangles).
    pub input_corners: usize,
    pub vertices: usize,
    pub triangles: usize,
    pub weld_tolerance: f64,
    /// Triangles removed because welding merged two of their corners.
    pub collapsed: usize,
    /// Triangles (indices in the welded mesh) with zero area (area ≤ 1e-12 × longest edge²).
    pub degenerate: Vec<u32>,
    /// Edges shared by more than two triangles.
    pub non_manifold_edges: Vec<[u32; 2]>,
    /// Boundary loops/chains, longest first (a real scan has many tiny ones: holes, noise).
    pub boundaries: Vec<Perimeter>,
    /// Connected components (triangles sharing a vertex).
    pub components: usize,
    pub bbox: Option<(V3, V3)>,
}

/// A welded scan and its report.
#[derive(Debug, Clone)]
pub struct Scan {
    pub mesh: TriMesh,
    pub report: ScanReport,
}

/// Reads a scan, choosing the format by extension (`.stl`, `.ply`, `.obj`, case-insensitive).
pub fn read_scan(path: &Path) -> Result<Scan, ScanError> {
    read_scan_with(path, &ReadOptions::default())
}

/// [`read_scan`] with options.
pub fn read_scan_with(path: &Path, opts: &ReadOptions) -> Result<Scan, ScanError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    let format = match ext.as_deref() {
        Some("stl") => ScanFormat::Stl,
        Some("ply") => ScanFormat::Ply,
        Some("obj") => ScanFormat::Obj,
        _ => return Err(ScanError::UnknownFormat { file: path.to_path_buf() }),
    };
    let bytes = std::fs::read(path).map_err(|source| ScanError::Io { file: path.to_path_buf(), source })?;
    read_scan_bytes(path, &bytes, format, opts)
}

/// Parses a scan held in memory (`path` only labels errors): the pure core of [`read_scan`].
pub fn read_scan_bytes(path: &Path, bytes: &[u8], format: ScanFormat, opts: &ReadOptions) -> Result<Scan, ScanError> {
    let soup = match format {
        ScanFormat::Stl => stl::read(path, bytes)?,
        ScanFormat::Ply => ply::read(path, bytes)?,
        ScanFormat::Obj => obj::read(path, bytes)?,
    };
    let mut scan = scan_from_soup(path, soup, opts)?;
    scan.report.format = Some(format);
    Ok(scan)
}

/// Welds and checks an unindexed triangle list (the pure core of [`read_scan`]); `path` only
/// labels errors.
pub fn scan_from_soup(path: &Path, mut soup: Vec<[V3; 3]>, opts: &ReadOptions) -> Result<Scan, ScanError> {
    let file = path.to_path_buf();
    if soup.is_empty() {
        return Err(ScanError::Empty { file });
    }
    // the BVH boxes are f32 and the weld grid i64: keep far inside both ranges
    if let Some(&value) = soup.iter().flatten().flatten().find(|c| !(c.abs() * opts.scale.abs() <= 1e15)) {
        return Err(ScanError::OutOfRange { file, value: value * opts.scale });
    }
    if opts.scale != 1.0 {
        for t in soup.iter_mut() {
            for p in t.iter_mut() {
                for c in p.iter_mut() {
                    *c *= opts.scale;
                }
            }
        }
    }
    let corners: Vec<V3> = soup.iter().flatten().copied().collect();
    let bbox = crate::vec::bbox(&corners);
    let diag = bbox.map_or(0.0, |(lo, hi)| dist(lo, hi));
    let tol = opts.weld_tolerance.unwrap_or(1e-7 * diag);
    let (vertices, remap) = weld(&corners, tol);
    let mut faces = Vec::with_capacity(soup.len());
    let mut collapsed = 0;
    for t in 0..soup.len() {
        let f = [remap[3 * t], remap[3 * t + 1], remap[3 * t + 2]];
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            collapsed += 1;
        } else {
            faces.push(f);
        }
    }
    let mesh = TriMesh { vertices, faces };
    let degenerate: Vec<u32> = (0..mesh.faces.len())
        .filter(|&t| {
            let [a, b, c] = mesh.triangle(t);
            let l = dist(a, b).max(dist(b, c)).max(dist(c, a));
            0.5 * norm(cross(sub(b, a), sub(c, a))) <= 1e-12 * l * l
        })
        .map(|t| t as u32)
        .collect();
    if degenerate.len() == mesh.faces.len() {
        return Err(ScanError::AllDegenerate { file, count: soup.len() });
    }
    let edges = EdgeTable::new(&mesh.faces);
    let report = ScanReport {
        format: None,
        input_triangles: soup.len(),
        input_corners: corners.len(),
        vertices: mesh.vertices.len(),
        triangles: mesh.faces.len(),
        weld_tolerance: tol,
        collapsed,
        degenerate,
        non_manifold_edges: edges.non_manifold_edges(),
        boundaries: perimeters(&mesh.vertices, &edges.boundary_edges()),
        components: face_components(&mesh.faces, mesh.vertices.len()).1,
        bbox,
    };
    Ok(Scan { mesh, report })
}
