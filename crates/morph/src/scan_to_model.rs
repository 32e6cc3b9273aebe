//! Scan-to-model: the distance of every scan vertex that lies over the model to the shell
//! surface, and where it peaks (interior, near the outline, near an outline corner).

use crate::problem::ScanOutline;
use crate::report::DistanceStats;
use serde::{Deserialize, Serialize};
use twinmorph_geom::vec::{dot, norm, sub};
use twinmorph_geom::{perimeters, BvhIndex, ClosestPoint, Hit, QueryOptions, QueryOrder, TriMesh};

/// An outline corner turns by more than this (degrees).
pub const CORNER_TURN: f64 = 30.0;
/// "Near" the outline or a corner: within this many element sizes (rows of elements).
pub const NEAR_ROWS: usize = 2;
/// How far (element sizes) a scan point may lie beside the model's outline and still count as
/// over the model: it counts with its whole distance, so only a rounding's worth.
pub const BESIDE_MODEL: f64 = 0.02;

/// Where on the model a scan point's closest point lies.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    #[default]
    Interior,
    Outline,
    Corner,
}

/// Scan-to-model after an iteration, by region.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ScanToModel {
    /// Over every scan vertex that lies over the model (not beside its outline).
    pub over_model: DistanceStats,
    /// Scan vertices beside the model's outline (the scan reaches farther than the model).
    pub beyond_outline: usize,
    pub interior_max: f64,
    pub outline_max: f64,
    pub corner_max: f64,
    /// The region of the largest distance.
    pub peak: Region,
    /// The scan point of the largest distance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_at: Option<[f64; 3]>,
}

/// The region of every model node: within [`NEAR_ROWS`] rows of an outline corner turning more
/// than [`CORNER_TURN`], else of the outline, else interior.
pub fn node_regions(coords: &[[f64; 3]], faces: &[Vec<u32>]) -> Vec<Region> {
    let n = coords.len();
    let edges = twinmorph_geom::outline_edges(coords, faces);
    let mut outline = vec![false; n];
    let mut corner = vec![false; n];
    for p in perimeters(coords, &edges) {
        let m = p.nodes.len();
        for k in 0..m {
            outline[p.nodes[k] as usize] = true;
            if !p.closed && (k == 0 || k + 1 == m) {
                continue;
            }
            let (a, b, c) = (coords[p.nodes[(k + m - 1) % m] as usize], coords[p.nodes[k] as usize], coords[p.nodes[(k + 1) % m] as usize]);
            let (u, v) = (sub(b, a), sub(c, b));
            let cos = dot(u, v) / (norm(u) * norm(v)).max(f64::MIN_POSITIVE);
            if cos < CORNER_TURN.to_radians().cos() {
                corner[p.nodes[k] as usize] = true;
            }
        }
    }
    let near_outline = crate::mesh_info::within_rows(&outline, NEAR_ROWS, faces);
    let near_corner = crate::mesh_info::within_rows(&corner, NEAR_ROWS, faces);
    (0..n)
        .map(|i| {
            if near_corner[i] {
                Region::Corner
            } else if near_outline[i] {
                Region::Outline
            } else {
                Region::Interior
            }
        })
        .collect()
}

/// The shell faces as triangles (quads split along their first diagonal).
pub(crate) fn triangles(faces: &[Vec<u32>]) -> Vec<[u32; 3]> {
    let mut tris = Vec::with_capacity(faces.len() * 2);
    for f in faces {
        tris.push([f[0], f[1], f[2]]);
        if f.len() == 4 {
            tris.push([f[0], f[2], f[3]]);
        }
    }
    tris
}

/// Where one scan point lies relative to the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointToModel {
    /// Over the model, at this distance from it, its closest point in this region.
    Over { distance: f64, region: Region },
    /// Beside the model's outline (the scan reaches farther than the model).
    Beside,
}

/// Every point of `points` against the model at `coords`; `regions` from [`node_regions`], `h`
/// the element size.
pub fn per_point(points: &[[f64; 3]], coords: &[[f64; 3]], faces: &[Vec<u32>], regions: &[Region], h: f64) -> Vec<PointToModel> {
    if faces.iter().flatten().any(|&v| v as usize >= coords.len()) {
        return vec![PointToModel::Beside; points.len()];
    }
    let index = ModelIndex::new(coords, faces, points.len());
    index.classify(&index.bvh, points, regions, h)
}

/// The model's triangles, outline and closest-point tree, built once per morph: each
/// iteration refits the tree to its coordinates, since the topology never changes.
pub struct ModelIndex {
    outline: ScanOutline,
    bvh: BvhIndex,
}

impl ModelIndex {
    /// For about `queries` points per measure; every face must name nodes of `coords`.
    pub fn new(coords: &[[f64; 3]], faces: &[Vec<u32>], queries: usize) -> ModelIndex {
        let fe = TriMesh { vertices: coords.to_vec(), faces: triangles(faces) };
        let outline = ScanOutline::of(coords.len(), &fe.faces);
        ModelIndex { bvh: BvhIndex::build_for(&fe, queries), outline }
    }

    /// [`per_point`] with the model at `coords` (as many as the index was built with).
    pub fn per_point(&self, points: &[[f64; 3]], coords: &[[f64; 3]], regions: &[Region], h: f64) -> Vec<PointToModel> {
        match self.bvh.refit(coords) {
            Some(bvh) => self.classify(&bvh, points, regions, h),
            None => vec![PointToModel::Beside; points.len()],
        }
    }

    /// The model's triangles (quads split as [`triangles`] does).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.bvh.mesh().faces
    }

    /// The closest points on the model at `coords` of `points`, `None` where that lies on the
    /// model's outline.
    pub fn inner_hits(&self, points: &[[f64; 3]], coords: &[[f64; 3]]) -> Option<Vec<Option<Hit>>> {
        let bvh = self.bvh.refit(coords)?;
        let faces = self.triangles();
        Some(closest(&bvh, points).into_iter().map(|hit| hit.filter(|h| !self.outline.holds(faces[h.tri as usize], h.bary))).collect())
    }

    fn classify(&self, bvh: &BvhIndex, points: &[[f64; 3]], regions: &[Region], h: f64) -> Vec<PointToModel> {
        let faces = &bvh.mesh().faces;
        let hits = closest(bvh, points);
        points
            .iter()
            .zip(&hits)
            .map(|(p, hit)| {
                let Some(hit) = hit else { return PointToModel::Beside };
                if crate::boundary::outline_offset(&self.outline.scan_match(faces, hit), *p) > BESIDE_MODEL * h {
                    return PointToModel::Beside;
                }
                let f = faces[hit.tri as usize];
                let region = f.iter().map(|&v| regions[v as usize]).max_by_key(|r| *r as u8).unwrap_or_default();
                PointToModel::Over { distance: hit.distance, region }
            })
            .collect()
    }
}

/// The closest point on the model of every point, in parallel.
fn closest(bvh: &BvhIndex, points: &[[f64; 3]]) -> Vec<Option<Hit>> {
    bvh.closest_batch(points, &QueryOrder::morton(points), &QueryOptions::default(), None, true)
}

/// Scan-to-model of every `stride`-th point of `points` against the model at `coords`.
pub fn scan_to_model(
    points: &[[f64; 3]],
    stride: usize,
    coords: &[[f64; 3]],
    index: &ModelIndex,
    regions: &[Region],
    h: f64,
) -> ScanToModel {
    let sample: Vec<[f64; 3]> = points.iter().step_by(stride.max(1)).copied().collect();
    let results = index.per_point(&sample, coords, regions, h);
    let over =
        sample
            .iter()
            .zip(&results)
            .filter_map(|(p, r)| if let PointToModel::Over { distance, .. } = r { Some((*distance, *p)) } else { None });
    ScanToModel { peak_at: over.max_by(|a, b| a.0.total_cmp(&b.0)).map(|(_, p)| p), ..summary(&results) }
}

/// The figures of per-point results.
pub fn summary(results: &[PointToModel]) -> ScanToModel {
    let mut out = ScanToModel::default();
    let mut samples = Vec::new();
    let mut peak = 0.0f64;
    for r in results {
        let PointToModel::Over { distance, region } = *r else {
            out.beyond_outline += 1;
            continue;
        };
        samples.push((distance, 0.0));
        let slot = match region {
            Region::Interior => &mut out.interior_max,
            Region::Outline => &mut out.outline_max,
            Region::Corner => &mut out.corner_max,
        };
        *slot = slot.max(distance);
        if distance > peak {
            peak = distance;
            out.peak = region;
        }
    }
    out.over_model = DistanceStats::from_samples(&samples);
    out
}

/// The stride that leaves at most `max` of `n` points.
pub fn stride_for(n: usize, max: usize) -> usize {
    n.div_ceil(max.max(1)).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_plate_has_four_corner_regions_and_counts_what_lies_beside_it() {
        let n = 11;
        let coords: Vec<[f64; 3]> = (0..n * n).map(|k| [(k % n) as f64, (k / n) as f64, 0.0]).collect();
        let faces: Vec<Vec<u32>> = (0..n - 1)
            .flat_map(|j| (0..n - 1).map(move |i| (j * n + i) as u32))
            .map(|a| vec![a, a + 1, a + n as u32 + 1, a + n as u32])
            .collect();
        let regions = node_regions(&coords, &faces);
        assert_eq!(regions[0], Region::Corner);
        assert_eq!(regions[5], Region::Outline);
        assert_eq!(regions[5 * n + 5], Region::Interior);
        let points = [[5.0, 5.0, 0.3], [0.5, 0.5, 0.1], [5.0, 0.5, 0.2], [15.0, 5.0, 0.0]];
        let index = ModelIndex::new(&coords, &faces, points.len());
        let s = scan_to_model(&points, 1, &coords, &index, &regions, 1.0);
        assert_eq!((s.over_model.covered, s.beyond_outline), (3, 1));
        assert_eq!(s.peak, Region::Interior);
        assert!((s.interior_max - 0.3).abs() < 1e-12 && (s.corner_max - 0.1).abs() < 1e-12 && (s.outline_max - 0.2).abs() < 1e-12);
        // the same index, refitted to the plate lifted by 0.1
        let lifted: Vec<[f64; 3]> = coords.iter().map(|p| [p[0], p[1], p[2] + 0.1]).collect();
        let s = scan_to_model(&points, 1, &lifted, &index, &regions, 1.0);
        assert_eq!((s.over_model.covered, s.beyond_outline), (3, 1));
        assert!((s.interior_max - 0.2).abs() < 1e-12 && s.corner_max.abs() < 1e-12 && (s.outline_max - 0.1).abs() < 1e-12);
        assert_eq!(per_point(&points, &lifted, &faces, &regions, 1.0), index.per_point(&points, &lifted, &regions, 1.0));
    }
}
