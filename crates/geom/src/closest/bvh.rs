//! [`BvhIndex`]: an obvhs `Bvh2` (PLOC build, f32) re-packed into 64-byte sibling pairs with
//! outward-rounded boxes over the mesh's f64 triangles, and an exact nearest-primitive and ray traversal.

use super::tri::{closest_on_triangle, ray_triangle};
use super::{hit_normal, ClosestPoint, Hit, QueryOptions, QueryOrder, RayHit};
use crate::mesh::TriMesh;
use crate::vec::{sub, V3};
use obvhs::{bvh2::builder::build_bvh2_from_tris, triangle::Triangle, BvhBuildParams};
use rayon::prelude::*;

/// Relative slack on pruning comparisons: box distances are computed in f64 from f32 boxes
/// that enclose the f64 triangles, so the only error is a few ulps of rounding.
const SLACK: f64 = 1.0 + 1e-12;

#[derive(Clone, Copy, Debug)]
struct Node {
    min: [f32; 3],
    /// 0 for an inner node, else the number of triangles of the leaf.
    count: u32,
    max: [f32; 3],
    /// Inner: index of the child pair. Leaf: first slot in `corners`.
    index: u32,
}

impl Node {
    const EMPTY: Node = Node { min: [f32::INFINITY; 3], count: 0, max: [f32::NEG_INFINITY; 3], index: 0 };

    #[inline]
    fn box_d2(&self, p: V3) -> f64 {
        let mut d2 = 0.0;
        for k in 0..3 {
            let lo = self.min[k] as f64;
            let hi = self.max[k] as f64;
            let d = (lo - p[k]).max(p[k] - hi).max(0.0);
            d2 += d * d;
        }
        d2
    }

    /// Parameter interval `[t0, t1]` of the line `o + t·d` inside the box, clipped to `[lo, hi]`.
    #[inline]
    fn ray_span(&self, o: V3, d: V3, lo: f64, hi: f64) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (lo, hi);
        for k in 0..3 {
            let (bmin, bmax) = (self.min[k] as f64, self.max[k] as f64);
            if d[k] == 0.0 {
                if o[k] < bmin || o[k] > bmax {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d[k];
            let (a, b) = ((bmin - o[k]) * inv, (bmax - o[k]) * inv);
            let (a, b) = if a <= b { (a, b) } else { (b, a) };
            // widen by the rounding of the products (conservative)
            let pad = (a.abs().max(b.abs())) * 1e-12;
            t0 = t0.max(a - pad);
            t1 = t1.min(b + pad);
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
struct Pair([Node; 2]);

/// Closest-point and ray index over a triangle mesh (built once, refitted when it moves).
pub struct BvhIndex {
    root: Node,
    pairs: Vec<Pair>,
    /// Each leaf slot's triangle as its vertex indices into `mesh.vertices`, in leaf order
    /// (12 bytes a triangle; its f64 corners took 72, 211 MB at 2.9M triangles).
    corners: Vec<[u32; 3]>,
    /// Per leaf slot a bounding ball (centroid, radius) of the triangle: a cheap lower bound
    /// |p − c| − r on the distance that skips most exact tests in a visited leaf. Single
    /// precision, the radius grown by the centre's rounding: half the memory of f64 (47 MB at
    /// 2.9M triangles), and the bound stays a lower one.
    balls: Vec<[f32; 4]>,
    /// Leaf slot → mesh triangle id.
    ids: Vec<u32>,
    /// Mesh triangle id → leaf slot.
    slot_of: Vec<u32>,
    mesh: TriMesh,
    vnormals: Vec<V3>,
}

#[derive(Clone, Copy)]
struct Best {
    d2: f64,
    /// √d2, for the ball test.
    d: f64,
    slot: u32,
    q: V3,
    w: [f64; 3],
    found: bool,
}

impl BvhIndex {
    /// Builds with obvhs' `medium_build` preset (≤ 8 triangles per leaf), the best measured
    /// trade-off in docs/GEOMETRY.md §1.3.
    pub fn build(mesh: &TriMesh) -> BvhIndex {
        BvhIndex::build_with_params(mesh, BvhBuildParams::medium_build())
    }

    /// Builds for `queries` closest-point queries: with fewer queries than a tenth of the
    /// triangles (a subsample), obvhs' fastest preset, whose build time is what such a pass
    /// costs; otherwise as [`BvhIndex::build`]. The answers are the same either way.
    pub fn build_for(mesh: &TriMesh, queries: usize) -> BvhIndex {
        if queries.saturating_mul(10) < mesh.faces.len() {
            BvhIndex::build_with_params(mesh, BvhBuildParams::fastest_build())
        } else {
            BvhIndex::build(mesh)
        }
    }

    /// Builds with explicit obvhs parameters (`pre_split` is forced off: one slot per triangle).
    pub fn build_with_params(mesh: &TriMesh, mut params: BvhBuildParams) -> BvhIndex {
        params.pre_split = false;
        let nt = mesh.faces.len();
        let mut index = BvhIndex {
            root: Node::EMPTY,
            pairs: Vec::new(),
            corners: Vec::with_capacity(nt),
            balls: Vec::with_capacity(nt),
            ids: Vec::with_capacity(nt),
            slot_of: vec![0; nt],
            vnormals: mesh.vertex_normals(),
            mesh: mesh.clone(),
        };
        if nt == 0 {
            return index;
        }
        let f32tris: Vec<Triangle> = (0..nt)
            .map(|t| {
                let [a, b, c] = mesh.triangle(t);
                let v = |p: V3| [p[0] as f32, p[1] as f32, p[2] as f32].into();
                Triangle { v0: v(a), v1: v(b), v2: v(c) }
            })
            .collect();
        let mut build_time = std::time::Duration::ZERO;
        let bvh = build_bvh2_from_tris(&f32tris, params, &mut build_time);
        drop(f32tris);

        enum Dest {
            Root,
            Pair(usize, usize),
        }
        let mut stack = vec![(0usize, Dest::Root)];
        while let Some((ni, dest)) = stack.pop() {
            let on = &bvh.nodes[ni];
            let node = if on.prim_count > 0 {
                let first = index.corners.len() as u32;
                for k in 0..on.prim_count as usize {
                    let id = bvh.primitive_indices[on.first_index as usize + k];
                    index.slot_of[id as usize] = index.corners.len() as u32;
                    index.corners.push(mesh.faces[id as usize]);
                    index.balls.push(ball(mesh.triangle(id as usize)));
                    index.ids.push(id);
                }
                leaf(&mesh.vertices, &index.corners, first, on.prim_count)
            } else {
                let pi = index.pairs.len();
                index.pairs.push(Pair([Node::EMPTY; 2]));
                let c = on.first_index as usize;
                stack.push((c + 1, Dest::Pair(pi, 1)));
                stack.push((c, Dest::Pair(pi, 0)));
                Node { index: pi as u32, ..Node::EMPTY }
            };
            match dest {
                Dest::Root => index.root = node,
                Dest::Pair(pi, side) => index.pairs[pi].0[side] = node,
            }
        }
        index.fill_inner_boxes();
        index
    }

    /// The same tree over `vertices` moved from the mesh's (same count, same faces): its boxes
    /// refitted bottom-up. Answers stay exact; queries slow as the motion spoils the tree, so
    /// this is for motions small against the mesh (a morph step), at a tenth of a build's cost.
    pub fn refit(&self, vertices: &[V3]) -> Option<BvhIndex> {
        if vertices.len() != self.mesh.vertices.len() {
            return None;
        }
        let mesh = TriMesh { vertices: vertices.to_vec(), faces: self.mesh.faces.clone() };
        let corners = self.corners.clone();
        let balls = corners.par_iter().map(|&f| ball(corners_at(&mesh.vertices, f))).collect();
        let relocate = |n: Node| if n.count > 0 { leaf(&mesh.vertices, &corners, n.index, n.count) } else { n };
        let pairs = self.pairs.par_iter().map(|p| Pair(p.0.map(relocate))).collect();
        let root = relocate(self.root);
        let vnormals = mesh.vertex_normals();
        let mut index = BvhIndex { root, pairs, corners, balls, ids: self.ids.clone(), slot_of: self.slot_of.clone(), mesh, vnormals };
        index.fill_inner_boxes();
        Some(index)
    }

    /// Inner boxes from their children's: children pairs were allocated after their parent.
    fn fill_inner_boxes(&mut self) {
        for pi in (0..self.pairs.len()).rev() {
            for side in 0..2 {
                let n = self.pairs[pi].0[side];
                if n.count == 0 {
                    let u = union(&self.pairs[n.index as usize]);
                    self.pairs[pi].0[side] = Node { count: 0, index: n.index, ..u };
                }
            }
        }
        if self.root.count == 0 && !self.pairs.is_empty() {
            let u = union(&self.pairs[self.root.index as usize]);
            self.root = Node { count: 0, index: self.root.index, ..u };
        }
    }

    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Corner-angle vertex normals of the scan (used for [`Hit::normal`]).
    pub fn vertex_normals(&self) -> &[V3] {
        &self.vnormals
    }

    /// The triangle of leaf slot `s`.
    #[inline]
    fn tri(&self, s: u32) -> [V3; 3] {
        corners_at(&self.mesh.vertices, self.corners[s as usize])
    }

    #[inline]
    fn test_leaf(&self, n: &Node, p: V3, best: &mut Best) {
        for s in n.index..n.index + n.count {
            let [cx, cy, cz, r] = self.balls[s as usize].map(f64::from);
            let dc2 = (p[0] - cx) * (p[0] - cx) + (p[1] - cy) * (p[1] - cy) + (p[2] - cz) * (p[2] - cz);
            let lim = best.d + r;
            if dc2 > lim * lim * SLACK {
                continue;
            }
            let [a, b, c] = self.tri(s);
            let (q, w, d2) = closest_on_triangle(p, a, b, c);
            if d2 < best.d2 || (!best.found && d2 <= best.d2) {
                *best = Best { d2, d: d2.sqrt(), slot: s, q, w, found: true };
            }
        }
    }

    fn search(&self, p: V3, best: &mut Best, stack: &mut Vec<(u32, f64)>) {
        if self.corners.is_empty() {
            return;
        }
        if self.root.count > 0 {
            self.test_leaf(&self.root, p, best);
            return;
        }
        stack.clear();
        stack.push((self.root.index, self.root.box_d2(p)));
        while let Some((mut pi, d)) = stack.pop() {
            if d > best.d2 * SLACK {
                continue;
            }
            loop {
                let pair = &self.pairs[pi as usize].0;
                let dl = pair[0].box_d2(p);
                let dr = pair[1].box_d2(p);
                let ((near, dn), (far, df)) = if dl <= dr { ((&pair[0], dl), (&pair[1], dr)) } else { ((&pair[1], dr), (&pair[0], dl)) };
                let mut next = None;
                if dn <= best.d2 * SLACK {
                    if near.count > 0 {
                        self.test_leaf(near, p, best);
                    } else {
                        next = Some(near.index);
                    }
                }
                if df <= best.d2 * SLACK {
                    if far.count > 0 {
                        self.test_leaf(far, p, best);
                    } else if next.is_none() {
                        next = Some(far.index);
                    } else {
                        stack.push((far.index, df));
                    }
                }
                match next {
                    Some(n) => pi = n,
                    None => break,
                }
            }
        }
    }

    fn closest_with_stack(&self, p: V3, opts: &QueryOptions, hint: Option<u32>, stack: &mut Vec<(u32, f64)>) -> Option<Hit> {
        if !p.iter().all(|c| c.is_finite()) {
            return None;
        }
        let max2 = if opts.max_dist.is_finite() { opts.max_dist * opts.max_dist } else { f64::INFINITY };
        let mut best = Best { d2: max2, d: max2.sqrt(), slot: 0, q: [0.0; 3], w: [0.0; 3], found: false };
        if let Some(&s) = hint.and_then(|h| self.slot_of.get(h as usize)) {
            let [a, b, c] = self.tri(s);
            let (q, w, d2) = closest_on_triangle(p, a, b, c);
            if d2 <= best.d2 {
                best = Best { d2, d: d2.sqrt(), slot: s, q, w, found: true };
            }
        }
        self.search(p, &mut best, stack);
        best.found.then(|| {
            let tri = self.ids[best.slot as usize];
            Hit { point: best.q, tri, bary: best.w, distance: best.d2.sqrt(), normal: hit_normal(&self.mesh, &self.vnormals, tri, best.w) }
        })
    }

    /// The mesh crossing of the line `origin + t·dir` with the smallest |t| among `t ∈ [t_min,
    /// t_max]` (two-sided triangles; `dir` need not be unit, `t` is in units of `dir`). Use
    /// `[0, L]` for a ray, `[−L, L]` for "nearest crossing along the node normal either way".
    pub fn ray(&self, origin: V3, dir: V3, t_min: f64, t_max: f64) -> Option<RayHit> {
        if self.corners.is_empty() || !(t_min <= t_max) {
            return None;
        }
        let mut best: Option<(f64, u32, [f64; 3])> = None;
        let abs_min = |t0: f64, t1: f64| if t0 <= 0.0 && t1 >= 0.0 { 0.0 } else { t0.abs().min(t1.abs()) };
        let mut stack: Vec<Node> = vec![self.root];
        while let Some(n) = stack.pop() {
            let Some((t0, t1)) = n.ray_span(origin, dir, t_min, t_max) else { continue };
            if best.is_some_and(|b| abs_min(t0, t1) > b.0.abs()) {
                continue;
            }
            if n.count > 0 {
                for s in n.index..n.index + n.count {
                    let [a, b, c] = self.tri(s);
                    if let Some((t, w)) = ray_triangle(origin, dir, a, b, c, t_min, t_max) {
                        if best.is_none_or(|b| t.abs() < b.0.abs()) {
                            best = Some((t, s, w));
                        }
                    }
                }
            } else {
                let pair = &self.pairs[n.index as usize].0;
                stack.push(pair[1]);
                stack.push(pair[0]);
            }
        }
        best.map(|(t, s, w)| {
            let tri = self.ids[s as usize];
            let point = [origin[0] + t * dir[0], origin[1] + t * dir[1], origin[2] + t * dir[2]];
            RayHit { t, point, tri, bary: w, normal: hit_normal(&self.mesh, &self.vnormals, tri, w) }
        })
    }

    /// [`BvhIndex::ray`] for many origins/directions (`dirs[i]` belongs to `origins[i]`).
    pub fn ray_batch(
        &self,
        origins: &[V3],
        dirs: &[V3],
        t_min: f64,
        t_max: f64,
        order: &QueryOrder,
        parallel: bool,
    ) -> Vec<Option<RayHit>> {
        let one = |&i: &u32| {
            let i = i as usize;
            (i, origins.get(i).zip(dirs.get(i)).and_then(|(&o, &d)| self.ray(o, d, t_min, t_max)))
        };
        let found: Vec<(usize, Option<RayHit>)> =
            if parallel { order.perm().par_iter().map(one).collect() } else { order.perm().iter().map(one).collect() };
        let mut out = vec![None; origins.len()];
        for (i, h) in found {
            if i < out.len() {
                out[i] = h;
            }
        }
        out
    }

    /// Number of triangles indexed.
    pub fn len(&self) -> usize {
        self.corners.len()
    }

    pub fn is_empty(&self) -> bool {
        self.corners.is_empty()
    }

    /// Distance from `p` to the triangle `tri` (for tests and diagnostics).
    pub fn distance_to_triangle(&self, p: V3, tri: u32) -> Option<f64> {
        let s = *self.slot_of.get(tri as usize)?;
        let [a, b, c] = self.tri(s);
        Some(crate::vec::norm(sub(p, closest_on_triangle(p, a, b, c).0)))
    }
}

impl ClosestPoint for BvhIndex {
    fn closest(&self, p: V3, opts: &QueryOptions, hint: Option<u32>) -> Option<Hit> {
        let mut stack = Vec::with_capacity(64);
        self.closest_with_stack(p, opts, hint, &mut stack)
    }

    fn closest_batch(
        &self,
        points: &[V3],
        order: &QueryOrder,
        opts: &QueryOptions,
        hints: Option<&[u32]>,
        parallel: bool,
    ) -> Vec<Option<Hit>> {
        // Without explicit hints, the previous query's triangle is the warm start: in Morton
        // order consecutive points are neighbours, so it gives a tight first bound.
        let one = |(stack, last): &mut (Vec<(u32, f64)>, Option<u32>), &i: &u32| {
            let i = i as usize;
            let hint = match hints {
                Some(h) => h.get(i).copied(),
                None => *last,
            };
            let h = points.get(i).and_then(|&p| self.closest_with_stack(p, opts, hint, stack));
            if let Some(h) = &h {
                *last = Some(h.tri);
            }
            (i, h)
        };
        let init = || (Vec::with_capacity(64), None);
        let found: Vec<(usize, Option<Hit>)> = if parallel {
            order.perm().par_iter().with_min_len(512).map_init(init, one).collect()
        } else {
            let mut state = init();
            order.perm().iter().map(|i| one(&mut state, i)).collect()
        };
        let mut out = vec![None; points.len()];
        for (i, h) in found {
            if i < out.len() {
                out[i] = h;
            }
        }
        out
    }
}

/// Centroid and a radius (rounded up) enclosing the triangle's three vertices.
fn ball(t: [V3; 3]) -> [f32; 4] {
    let c = [0, 1, 2].map(|k| ((t[0][k] + t[1][k] + t[2][k]) / 3.0) as f32);
    let c64 = c.map(f64::from);
    let r = t.iter().map(|&v| crate::vec::dist(v, c64)).fold(0.0, f64::max);
    [c[0], c[1], c[2], up(r * (1.0 + 1e-12) + f64::from(f32::MIN_POSITIVE))]
}

#[inline]
fn corners_at(vertices: &[V3], f: [u32; 3]) -> [V3; 3] {
    f.map(|v| vertices[v as usize])
}

/// A leaf over the `count` slots from `first`, its box rounded outward to f32.
fn leaf(vertices: &[V3], corners: &[[u32; 3]], first: u32, count: u32) -> Node {
    let mut n = Node { count, index: first, ..Node::EMPTY };
    for p in corners[first as usize..(first + count) as usize].iter().flat_map(|&f| corners_at(vertices, f)) {
        for j in 0..3 {
            n.min[j] = n.min[j].min(down(p[j]));
            n.max[j] = n.max[j].max(up(p[j]));
        }
    }
    n
}

fn union(p: &Pair) -> Node {
    let [a, b] = p.0;
    let mut n = Node::EMPTY;
    for k in 0..3 {
        n.min[k] = a.min[k].min(b.min[k]);
        n.max[k] = a.max[k].max(b.max[k]);
    }
    n
}

/// Largest f32 ≤ x.
fn down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x {
        next_toward_neg(f)
    } else {
        f
    }
}

/// Smallest f32 ≥ x.
fn up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x {
        -next_toward_neg(-f)
    } else {
        f
    }
}

fn next_toward_neg(f: f32) -> f32 {
    if f.is_nan() || f == f32::NEG_INFINITY {
        f
    } else if f == 0.0 {
        -f32::from_bits(1)
    } else if f > 0.0 {
        f32::from_bits(f.to_bits() - 1)
    } else {
        f32::from_bits(f.to_bits() + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outward_rounding_encloses() {
        for x in [0.1f64, -0.1, 1e-40, -1e-40, 0.0, 123456.789, -98765.4321, 1.0] {
            assert!((down(x) as f64) <= x && (up(x) as f64) >= x, "{x}");
        }
    }
}
