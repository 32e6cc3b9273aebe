//! Perimeters (paper §3.3): boundary edges grouped into connected chains/loops, with arc length
//! ("characteristic length" l), centre of mass c and equidistant re-sampling by arc length.

use crate::vec::{add, dist, lerp, scale, V3};

/// One perimeter: a chain of mesh vertices joined by boundary edges.
#[derive(Debug, Clone, PartialEq)]
pub struct Perimeter {
    /// Vertex indices in walking order (for a closed loop the first vertex is not repeated).
    pub nodes: Vec<u32>,
    /// Whether the chain returns to its first vertex.
    pub closed: bool,
    /// Arc length Σ |p_{i+1} − p_i| (including the closing edge of a loop).
    pub length: f64,
    /// Centre of mass of the curve: Σ |e|·midpoint(e) / length (mean of the vertices if the
    /// length is zero).
    pub centroid: V3,
}

impl Perimeter {
    /// Builds a perimeter from a vertex chain, computing length and centroid.
    pub fn from_chain(coords: &[V3], nodes: Vec<u32>, closed: bool) -> Perimeter {
        let pts: Vec<V3> = nodes.iter().map(|&i| coords[i as usize]).collect();
        let (length, centroid) = length_and_centroid(&pts, closed);
        Perimeter { nodes, closed, length, centroid }
    }

    pub fn points(&self, coords: &[V3]) -> Vec<V3> {
        self.nodes.iter().map(|&i| coords[i as usize]).collect()
    }

    /// Equidistant re-sampling by arc length: the curve is parametrised by accumulated edge
    /// length scaled to [0, 1] and sampled at n = ⌈length / spacing⌉ equal steps (at least 1),
    /// new points by linear interpolation on the edges. An open chain yields n + 1 points (both
    /// ends); a closed loop yields n points (the start is not repeated).
    pub fn resample(&self, coords: &[V3], spacing: f64) -> Vec<V3> {
        resample_polyline(&self.points(coords), self.closed, spacing)
    }
}

fn length_and_centroid(pts: &[V3], closed: bool) -> (f64, V3) {
    let n = pts.len();
    if n == 0 {
        return (0.0, [0.0; 3]);
    }
    let segs = if closed && n > 1 { n } else { n - 1 };
    let mut len = 0.0;
    let mut acc = [0.0; 3];
    for i in 0..segs {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        let l = dist(a, b);
        len += l;
        acc = add(acc, scale(lerp(a, b, 0.5), l));
    }
    if len > 0.0 {
        (len, scale(acc, 1.0 / len))
    } else {
        let s = pts.iter().fold([0.0; 3], |s, p| add(s, *p));
        (0.0, scale(s, 1.0 / n as f64))
    }
}

/// See [`Perimeter::resample`]; works on any polyline.
pub fn resample_polyline(pts: &[V3], closed: bool, spacing: f64) -> Vec<V3> {
    let n = pts.len();
    if n < 2 || !(spacing > 0.0) {
        return pts.to_vec();
    }
    let mut verts = pts.to_vec();
    if closed {
        verts.push(pts[0]);
    }
    let mut cum = vec![0.0];
    for w in verts.windows(2) {
        cum.push(cum.last().copied().unwrap_or(0.0) + dist(w[0], w[1]));
    }
    let total = *cum.last().unwrap_or(&0.0);
    if total == 0.0 {
        return vec![pts[0]];
    }
    let steps = ((total / spacing).ceil() as usize).clamp(1, 10_000_000);
    let count = if closed { steps } else { steps + 1 };
    let mut out = Vec::with_capacity(count);
    let mut seg = 0;
    for k in 0..count {
        let s = total * k as f64 / steps as f64;
        while seg + 2 < cum.len() && cum[seg + 1] < s {
            seg += 1;
        }
        let l = cum[seg + 1] - cum[seg];
        let t = if l > 0.0 { ((s - cum[seg]) / l).clamp(0.0, 1.0) } else { 0.0 };
        out.push(lerp(verts[seg], verts[seg + 1], t));
    }
    out
}

/// Groups boundary edges into perimeters, longest first. Open chains run between vertices with
/// an odd number of boundary edges; everything else is split into closed loops. Where loops
/// touch at a vertex (a pinch, 4 boundary edges) the walk passes through it, so a perimeter
/// may list that vertex twice.
pub fn perimeters(coords: &[V3], boundary_edges: &[[u32; 2]]) -> Vec<Perimeter> {
    let nv = coords.len();
    let mut deg = vec![0u32; nv + 1];
    for e in boundary_edges {
        deg[e[0] as usize] += 1;
        deg[e[1] as usize] += 1;
    }
    // CSR vertex → incident boundary edges
    let mut off = vec![0usize; nv + 1];
    for v in 0..nv {
        off[v + 1] = off[v] + deg[v] as usize;
    }
    let mut fill = off.clone();
    let mut inc = vec![0u32; off[nv]];
    for (i, e) in boundary_edges.iter().enumerate() {
        for &v in e {
            inc[fill[v as usize]] = i as u32;
            fill[v as usize] += 1;
        }
    }
    let mut used = vec![false; boundary_edges.len()];
    let mut out = Vec::new();
    // Walks from `start` along unused edges, passing through junctions, until the loop closes
    // (back at `start` when `stop_at_start`) or no unused edge is left at the current vertex.
    let walk = |start: u32, first_edge: u32, stop_at_start: bool, used: &mut Vec<bool>| -> Perimeter {
        let mut nodes = vec![start];
        let mut cur = start;
        let mut e = first_edge;
        loop {
            used[e as usize] = true;
            let [a, b] = boundary_edges[e as usize];
            let next = if a == cur { b } else { a };
            if next == start && stop_at_start {
                return Perimeter::from_chain(coords, nodes, true);
            }
            nodes.push(next);
            cur = next;
            match inc[off[cur as usize]..off[cur as usize + 1]].iter().find(|&&x| !used[x as usize]) {
                Some(&x) => e = x,
                None => {
                    let closed = cur == start && nodes.len() > 2;
                    if closed {
                        nodes.pop();
                    }
                    return Perimeter::from_chain(coords, nodes, closed);
                }
            }
        }
    };
    // open chains start at odd-degree vertices (chain ends); what remains has even degree
    // everywhere and decomposes into closed loops
    for v in 0..nv {
        if deg[v] % 2 == 1 {
            while let Some(&e) = inc[off[v]..off[v + 1]].iter().find(|&&x| !used[x as usize]) {
                out.push(walk(v as u32, e, false, &mut used));
            }
        }
    }
    for e in 0..boundary_edges.len() {
        if !used[e] {
            out.push(walk(boundary_edges[e][0], e as u32, true, &mut used));
        }
    }
    out.sort_by(|a, b| b.length.total_cmp(&a.length));
    out
}

/// A boundary edge lying on the rest of the surface within this share of the median boundary
/// edge length is a seam, not an outline.
pub const SEAM_SHARE: f64 = 0.1;

/// The boundary edges of `faces` that are an outline a scan can show: less the seams, edges
/// whose ends and midpoint lie on faces that touch neither end (two meshes side by side whose
/// nodes are not merged, an edge tied onto a face). Where outlines of such meshes meet at
/// coincident nodes, the edges name one of them (the lowest index), so the outline is one chain.
pub fn outline_edges<F: AsRef<[u32]>>(coords: &[V3], faces: &[F]) -> Vec<[u32; 2]> {
    let edges = crate::topo::EdgeTable::new(faces).boundary_edges();
    let mut lengths: Vec<f64> = edges.iter().map(|e| dist(coords[e[0] as usize], coords[e[1] as usize])).collect();
    if lengths.is_empty() {
        return edges;
    }
    lengths.sort_by(f64::total_cmp);
    let tol = SEAM_SHARE * lengths[lengths.len() / 2];
    if tol <= 0.0 {
        return edges;
    }
    let grid = FaceGrid::new(coords, faces, 2.0 * lengths[lengths.len() / 2], tol);
    let on_surface = |p: V3, e: &[u32; 2]| {
        grid.near(p).iter().any(|&f| {
            let f = faces[f as usize].as_ref();
            !f.contains(&e[0]) && !f.contains(&e[1]) && distance_to_polygon(p, coords, f) <= tol
        })
    };
    let outline: Vec<[u32; 2]> = edges
        .into_iter()
        .filter(|e| {
            let (a, b) = (coords[e[0] as usize], coords[e[1] as usize]);
            ![a, b, lerp(a, b, 0.5)].iter().all(|&p| on_surface(p, e))
        })
        .collect();
    let twin = coincident_ends(coords, &outline, tol);
    outline.into_iter().map(|[a, b]| [twin(a), twin(b)]).filter(|[a, b]| a != b).collect()
}

/// For the ends of `edges`: the lowest-index end within `tol` of each.
fn coincident_ends(coords: &[V3], edges: &[[u32; 2]], tol: f64) -> impl Fn(u32) -> u32 {
    let mut ends: Vec<u32> = edges.iter().flatten().copied().collect();
    ends.sort_unstable();
    ends.dedup();
    let key = |p: V3| [0, 1, 2].map(|d| (p[d] / tol).floor() as i64);
    let mut bins: std::collections::HashMap<[i64; 3], Vec<u32>> = std::collections::HashMap::new();
    for &v in &ends {
        bins.entry(key(coords[v as usize])).or_default().push(v);
    }
    let mut first: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
    for &v in &ends {
        let p = coords[v as usize];
        let k = key(p);
        let mut low = v;
        for d in 0..27i64 {
            let cell = [k[0] + d % 3 - 1, k[1] + (d / 3) % 3 - 1, k[2] + d / 9 - 1];
            for &w in bins.get(&cell).map_or(&[][..], Vec::as_slice) {
                if w < low && dist(coords[w as usize], p) <= tol {
                    low = w;
                }
            }
        }
        first.insert(v, low);
    }
    move |v| first.get(&v).copied().unwrap_or(v)
}

/// Faces binned in a uniform grid by their bounding boxes grown by a margin.
struct FaceGrid {
    cell: f64,
    bins: std::collections::HashMap<[i64; 3], Vec<u32>>,
}

impl FaceGrid {
    fn new<F: AsRef<[u32]>>(coords: &[V3], faces: &[F], cell: f64, margin: f64) -> FaceGrid {
        let mut bins: std::collections::HashMap<[i64; 3], Vec<u32>> = std::collections::HashMap::new();
        let key = |x: f64| (x / cell).floor() as i64;
        for (k, f) in faces.iter().enumerate() {
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for &v in f.as_ref() {
                for d in 0..3 {
                    lo[d] = lo[d].min(coords[v as usize][d] - margin);
                    hi[d] = hi[d].max(coords[v as usize][d] + margin);
                }
            }
            for i in key(lo[0])..=key(hi[0]) {
                for j in key(lo[1])..=key(hi[1]) {
                    for l in key(lo[2])..=key(hi[2]) {
                        bins.entry([i, j, l]).or_default().push(k as u32);
                    }
                }
            }
        }
        FaceGrid { cell, bins }
    }

    fn near(&self, p: V3) -> &[u32] {
        let key = [0, 1, 2].map(|d| (p[d] / self.cell).floor() as i64);
        self.bins.get(&key).map_or(&[], Vec::as_slice)
    }
}

/// Distance from `p` to a polygon, as a fan of triangles.
fn distance_to_polygon(p: V3, coords: &[V3], face: &[u32]) -> f64 {
    let c = |k: usize| coords[face[k] as usize];
    let squared = (1..face.len().saturating_sub(1)).map(|k| crate::closest::tri::closest_on_triangle(p, c(0), c(k), c(k + 1)).2);
    squared.fold(f64::INFINITY, f64::min).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Vec<V3> {
        vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0]]
    }

    #[test]
    fn square_loop_length_centroid_resample() {
        let c = square();
        let p = perimeters(&c, &[[1, 2], [0, 1], [3, 0], [2, 3]]);
        assert_eq!(p.len(), 1);
        assert!(p[0].closed);
        assert_eq!(p[0].nodes.len(), 4);
        assert_eq!(p[0].length, 8.0);
        assert_eq!(p[0].centroid, [1.0, 1.0, 0.0]);
        let r = p[0].resample(&c, 0.5);
        assert_eq!(r.len(), 16);
        for w in r.windows(2) {
            assert!((dist(w[0], w[1]) - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn open_chain_and_bowtie() {
        // L-shaped open chain 0-1-2 (length 4) and two triangles' loops touching at vertex 4
        let c = vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 2.0, 0.0],
            [10.0, 0.0, 0.0],
            [11.0, 0.0, 0.0],
            [12.0, 0.0, 0.0],
            [11.0, 1.0, 0.0],
            [11.0, -1.0, 0.0],
        ];
        let edges = [[0, 1], [1, 2], [3, 4], [4, 6], [6, 3], [4, 5], [5, 7], [7, 4]];
        let p = perimeters(&c, &edges);
        assert_eq!(p.len(), 3);
        let open: Vec<_> = p.iter().filter(|x| !x.closed).collect();
        assert_eq!(open.len(), 1);
        assert_eq!(open[0].length, 4.0);
        assert_eq!(open[0].centroid, [1.5, 0.5, 0.0]);
        let r = open[0].resample(&c, 1.0);
        assert_eq!(r.len(), 5);
        assert_eq!(r[2], [2.0, 0.0, 0.0]);
        assert!(p.iter().filter(|x| x.closed).all(|x| x.nodes.len() == 3 && x.nodes.contains(&4)));
    }
}
