//! Geometry for twinmorph: scans, exact closest point, normals, perimeters, element rows,
//! element quality and VTU output — pure synchronous code over plain arrays (`[f64; 3]` points,
//! `u32` dense indices); only [`read_scan`] and the `*_file` writers touch the file system.
//!
//! # API overview
//!
//! **Scans** ([`scan`]): [`read_scan`]`(path) -> Result<`[`Scan`]`, `[`ScanError`]`>` reads binary
//! or ASCII STL (binary chosen by the 84 + 50·n size rule), PLY (ASCII, binary LE/BE) and OBJ,
//! welds vertices with a tolerance ([`ReadOptions`]; default 1e-7 × bbox diagonal) and reports
//! degenerate triangles, non-manifold edges, boundary loops and components ([`ScanReport`]).
//! Every bad input is a typed [`ScanError`] naming the file and the facet/line/element.
//!
//! **Closest point** ([`closest`]): build a [`BvhIndex`] once per scan
//! (`BvhIndex::build(&scan.mesh)`), compute a [`QueryOrder::morton`] once per FE mesh, then
//! [`ClosestPoint::closest_batch`]`(points, &order, &opts, hints, parallel) -> Vec<Option<Hit>>`.
//! A [`Hit`] has the closest `point`, triangle `tri`, barycentrics `bary`, `distance` and the scan
//! `normal` at the hit (vertex normals interpolated with the barycentrics, so ties on edges and
//! vertices give the same normal whichever triangle wins). Exact in f64 (agrees with brute force
//! and parry3d-f64 to 1e-9 mm, with trimesh to 1e-7 mm). [`QueryOptions::max_dist`] limits the
//! search; hints (last iteration's triangles) are optional warm starts. [`BvhIndex::ray`] finds
//! the crossing of a line (e.g. a node normal) with the smallest |t| on the same BVH.
//! [`BruteForce`] is the reference implementation of the trait.
//!
//! **FE surface** ([`surface`]): [`FeSurface::new`]`(coords, faces)` from 3-/4-node [`Face`]s;
//! `node_adjacency`, `element_adjacency`, `vertex_normals` (corner-angle weighted, trimesh's
//! convention; see [`normals`]), `orient` (consistent orientation per component, reports
//! non-orientable ones), `perimeters`, `triangulate`.
//!
//! **Perimeters** ([`perimeter`]): [`perimeters`]`(coords, boundary_edges) -> Vec<`[`Perimeter`]`>`
//! (node list, `closed`, arc `length`, `centroid`), [`Perimeter::resample`]`(coords, spacing)`.
//!
//! **Element rows** ([`rows`]): [`node_rows`] / [`nodes_within_rows`]`(elements, n, seeds, k)`.
//!
//! **Quality** ([`quality`]): [`check_quality`]`(coords, elements, &`[`QualityLimits`]`::default())`
//! applies Table 4 of the paper; [`inverted_elements`]`(reference, current, elements)` is the
//! morph loop's flip guard.
//!
//! **Output and checks**: [`vtu::write_vtu_file`] / [`vtu::write_pvd`] for ParaView;
//! [`check_units`] flags a scan ~25.4× or ~1000× the model (or the reverse).

// `!(x > 0.0)` is deliberate: it is true for NaN. Index loops over xyz read clearer than zips.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod closest;
pub mod mesh;
pub mod normals;
pub mod perimeter;
pub mod quality;
pub mod rows;
pub mod scan;
pub mod surface;
pub mod topo;
pub mod units;
pub mod vec;
pub mod vtu;

pub use closest::{BruteForce, BvhIndex, ClosestPoint, Hit, QueryOptions, QueryOrder, RayHit};
pub use mesh::{Debris, TriMesh};
pub use perimeter::{outline_edges, perimeters, Perimeter};
pub use quality::{check_quality, inverted_elements, QualityLimits, QualityReport};
pub use rows::{node_rows, nodes_within_rows};
pub use scan::{read_scan, read_scan_bytes, read_scan_with, ReadOptions, Scan, ScanError, ScanFormat, ScanReport};
pub use surface::{Face, FeSurface};
pub use units::{check_units, UnitMismatch};
pub use vec::V3;
