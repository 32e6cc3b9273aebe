//! Closest point on a triangle mesh for many query points: the [`ClosestPoint`] trait, the
//! obvhs-based [`BvhIndex`], a [`BruteForce`] reference, Morton query ordering and batch queries.
//!
//! **Normal at a hit.** [`Hit::normal`] is the scan's corner-angle vertex normals interpolated
//! with the hit's barycentrics and normalised (falling back to the face normal when that sum
//! vanishes). On an edge or vertex hit that is shared by several tied triangles the value does
//! not depend on which triangle won the tie: on an edge only the two edge vertices have non-zero
//! weight, on a vertex only that vertex does. Use it (not the face normal of `tri`) for angle
//! filters.

mod bvh;
mod morton;
pub mod tri;

pub use bvh::BvhIndex;
pub use morton::QueryOrder;

use crate::mesh::TriMesh;
use crate::normals::triangle_normal;
use crate::vec::{normalize, V3};
use rayon::prelude::*;

/// The closest point on the mesh to one query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Closest point on the mesh.
    pub point: V3,
    /// Index of the triangle in the mesh's face list. Ties (edge/vertex hits) pick any of the
    /// tied triangles.
    pub tri: u32,
    /// Barycentric weights of `point` with respect to the triangle's three vertices.
    pub bary: [f64; 3],
    /// Euclidean distance |query − point| (mm, model units).
    pub distance: f64,
    /// Scan normal at the hit (interpolated vertex normals; see the module docs).
    pub normal: V3,
}

/// Options of one query.
#[derive(Debug, Clone, Copy)]
pub struct QueryOptions {
    /// Ignore mesh points farther than this (returns `None`); `f64::INFINITY` for no limit.
    pub max_dist: f64,
}

impl Default for QueryOptions {
    fn default() -> Self {
        QueryOptions { max_dist: f64::INFINITY }
    }
}

/// A ray (or line) hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Signed ray parameter: the hit is `origin + t·dir`.
    pub t: f64,
    pub point: V3,
    pub tri: u32,
    pub bary: [f64; 3],
    pub normal: V3,
}

/// Exact closest-point queries against one triangle mesh.
pub trait ClosestPoint: Sync {
    /// Closest point to `p`, or `None` when the mesh is empty or nothing is within
    /// `opts.max_dist`. `hint` (a triangle id, e.g. last iteration's) only speeds the search up;
    /// the answer is the same with or without it (up to ties).
    fn closest(&self, p: V3, opts: &QueryOptions, hint: Option<u32>) -> Option<Hit>;

    /// Closest points for all `points`, visiting them in `order` (compute it once with
    /// [`QueryOrder::morton`]; the FE topology does not change) and in parallel with rayon when
    /// `parallel` is set. `hints[i]` is a warm-start triangle for `points[i]`. Results are in
    /// the order of `points`. A point whose order entry is missing is not queried (`None`).
    fn closest_batch(
        &self,
        points: &[V3],
        order: &QueryOrder,
        opts: &QueryOptions,
        hints: Option<&[u32]>,
        parallel: bool,
    ) -> Vec<Option<Hit>> {
        let one = |&i: &u32| {
            let i = i as usize;
            (i, points.get(i).and_then(|&p| self.closest(p, opts, hints.and_then(|h| h.get(i).copied()))))
        };
        let found: Vec<(usize, Option<Hit>)> =
            if parallel { order.perm().par_iter().with_min_len(512).map(one).collect() } else { order.perm().iter().map(one).collect() };
        let mut out = vec![None; points.len()];
        for (i, h) in found {
            if i < out.len() {
                out[i] = h;
            }
        }
        out
    }
}

/// Scan normal at barycentrics `bary` of triangle `tri` (see the module docs).
pub fn hit_normal(mesh: &TriMesh, vnormals: &[V3], tri: u32, bary: [f64; 3]) -> V3 {
    let f = mesh.faces[tri as usize];
    let mut n = [0.0; 3];
    for k in 0..3 {
        let vn = vnormals[f[k] as usize];
        for (c, v) in n.iter_mut().zip(vn) {
            *c += bary[k] * v;
        }
    }
    normalize(n)
        .or_else(|| {
            let [a, b, c] = mesh.triangle(tri as usize);
            triangle_normal(a, b, c)
        })
        .unwrap_or([0.0; 3])
}

/// Checks every triangle: the reference implementation for tests and tiny meshes.
pub struct BruteForce {
    mesh: TriMesh,
    vnormals: Vec<V3>,
}

impl BruteForce {
    pub fn new(mesh: &TriMesh) -> BruteForce {
        BruteForce { vnormals: mesh.vertex_normals(), mesh: mesh.clone() }
    }
}

impl ClosestPoint for BruteForce {
    fn closest(&self, p: V3, opts: &QueryOptions, _hint: Option<u32>) -> Option<Hit> {
        let max2 = opts.max_dist * opts.max_dist;
        let mut best: Option<(u32, V3, [f64; 3], f64)> = None;
        for t in 0..self.mesh.faces.len() {
            let [a, b, c] = self.mesh.triangle(t);
            let (q, w, d2) = tri::closest_on_triangle(p, a, b, c);
            if d2 <= max2 && best.is_none_or(|b| d2 < b.3) {
                best = Some((t as u32, q, w, d2));
            }
        }
        best.map(|(tri, point, bary, d2)| Hit {
            point,
            tri,
            bary,
            distance: d2.sqrt(),
            normal: hit_normal(&self.mesh, &self.vnormals, tri, bary),
        })
    }
}
