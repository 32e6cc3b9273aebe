//! The plain indexed triangle mesh shared by scans and the closest-point index.
//! Vertices in f64, faces as dense `[u32; 3]`.

use crate::vec::V3;

/// An indexed triangle mesh. Invariant (checked by [`TriMesh::new`]): every face index is
/// `< vertices.len()`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<V3>,
    pub faces: Vec<[u32; 3]>,
}

impl TriMesh {
    /// `None` if a face references a vertex out of range.
    pub fn new(vertices: Vec<V3>, faces: Vec<[u32; 3]>) -> Option<TriMesh> {
        let n = vertices.len() as u64;
        faces.iter().all(|f| f.iter().all(|&i| (i as u64) < n)).then_some(TriMesh { vertices, faces })
    }

    pub fn triangle(&self, t: usize) -> [V3; 3] {
        let f = self.faces[t];
        [self.vertices[f[0] as usize], self.vertices[f[1] as usize], self.vertices[f[2] as usize]]
    }

    /// Corner-angle-weighted vertex normals (see [`crate::normals::vertex_normals`]).
    pub fn vertex_normals(&self) -> Vec<V3> {
        crate::normals::vertex_normals(&self.vertices, &self.faces)
    }

    pub fn bbox(&self) -> Option<(V3, V3)> {
        crate::vec::bbox(&self.vertices)
    }

    /// Which vertices some triangle uses.
    pub fn used_vertices(&self) -> Vec<bool> {
        let mut used = vec![false; self.vertices.len()];
        self.faces.iter().flatten().for_each(|&v| used[v as usize] = true);
        used
    }

    pub fn area(&self, t: usize) -> f64 {
        let [a, b, c] = self.triangle(t);
        0.5 * crate::vec::norm(crate::vec::cross(crate::vec::sub(b, a), crate::vec::sub(c, a)))
    }

    /// The mesh without floating debris: components with less than `max_share` of the total
    /// area whose vertices lie (median) more than `min_offset` off the rest of the scan along
    /// its normal. A small piece lying in the surface (an island in a gap) is kept.
    pub fn without_debris(&self, max_share: f64, min_offset: f64) -> (TriMesh, Vec<Debris>) {
        let (ids, count) = crate::topo::face_components(&self.faces, self.vertices.len());
        let mut area = vec![0.0; count];
        for (t, &c) in ids.iter().enumerate() {
            area[c as usize] += self.area(t);
        }
        let total: f64 = area.iter().sum();
        let small: Vec<bool> = area.iter().map(|&a| a < max_share * total).collect();
        if !small.contains(&true) {
            return (self.clone(), Vec::new());
        }
        let rest: Vec<[u32; 3]> = self.faces.iter().zip(&ids).filter(|(_, &c)| !small[c as usize]).map(|(f, _)| *f).collect();
        let Some(rest_mesh) = TriMesh::new(self.vertices.clone(), rest).filter(|m| !m.faces.is_empty()) else {
            return (self.clone(), Vec::new());
        };
        let bvh = crate::BvhIndex::build(&rest_mesh);
        let mut dropped = vec![false; count];
        let mut debris = Vec::new();
        for c in (0..count).filter(|&c| small[c]) {
            let verts: std::collections::BTreeSet<u32> =
                self.faces.iter().zip(&ids).filter(|(_, &k)| k as usize == c).flat_map(|(f, _)| *f).collect();
            let mut offsets: Vec<f64> = verts
                .iter()
                .filter_map(|&v| {
                    let p = self.vertices[v as usize];
                    let h = crate::ClosestPoint::closest(&bvh, p, &crate::QueryOptions::default(), None)?;
                    Some(crate::vec::dot(crate::vec::sub(p, h.point), h.normal).abs())
                })
                .collect();
            offsets.sort_by(f64::total_cmp);
            let offset = offsets.get(offsets.len() / 2).copied().unwrap_or(0.0);
            if offset > min_offset {
                dropped[c] = true;
                let triangles = ids.iter().filter(|&&k| k as usize == c).count();
                debris.push(Debris { triangles, area: area[c], offset });
            }
        }
        let faces: Vec<[u32; 3]> = self.faces.iter().zip(&ids).filter(|(_, &c)| !dropped[c as usize]).map(|(f, _)| *f).collect();
        if debris.is_empty() {
            return (self.clone(), debris);
        }
        // keep only the vertices the kept faces use, so that nothing of the debris remains
        let mut new_index = vec![u32::MAX; self.vertices.len()];
        let mut vertices = Vec::new();
        let faces = faces
            .iter()
            .map(|f| {
                f.map(|v| {
                    if new_index[v as usize] == u32::MAX {
                        new_index[v as usize] = vertices.len() as u32;
                        vertices.push(self.vertices[v as usize]);
                    }
                    new_index[v as usize]
                })
            })
            .collect();
        (TriMesh { vertices, faces }, debris)
    }
}

impl TriMesh {
    /// The mesh with its spikes pressed back: a vertex whose offset from the centroid of its
    /// neighbours (along its normal) differs from theirs by more than `min_offset` and by more
    /// than 6 robust standard deviations of all such differences (the scan's noise), that
    /// stands alone (at most one neighbour is offset the same way by half as much: a spike, or
    /// one of a pair) and that is the peak of its neighbourhood. Curvature offsets a
    /// whole region alike and a crease a whole line of vertices; both are kept. Returns the
    /// mesh and the number of vertices moved.
    pub fn without_spikes(&self, min_offset: f64) -> (TriMesh, usize) {
        // a pair of spikes side by side: the higher one goes first, its partner in the next pass
        let topology = Neighbourhoods::new(&self.faces, self.vertices.len());
        let (mut mesh, mut moved) = self.spike_pass(&topology, min_offset);
        let mut last = moved;
        for _ in 0..2 {
            if last == 0 {
                break;
            }
            (mesh, last) = mesh.spike_pass(&topology, min_offset);
            moved += last;
        }
        (mesh, moved)
    }

    fn spike_pass(&self, topology: &Neighbourhoods, min_offset: f64) -> (TriMesh, usize) {
        use crate::vec::{add, dot, scale, sub};
        use rayon::prelude::*;
        let n = self.vertices.len();
        let Neighbourhoods { ring, on_outline, outline_next } = topology;
        let normals = self.vertex_normals();
        let raw: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|v| {
                if ring[v].len() < 3 {
                    return 0.0;
                }
                let c = ring[v].iter().fold([0.0; 3], |a, &j| add(a, self.vertices[j as usize]));
                dot(sub(self.vertices[v], scale(c, 1.0 / ring[v].len() as f64)), normals[v])
            })
            .collect();
        let offset: Vec<f64> = (0..n).map(|v| if on_outline[v] { 0.0 } else { raw[v] }).collect();
        let edge = self.outline_offsets(ring, outline_next, &normals);
        let median = |mut x: Vec<f64>| -> f64 {
            if x.is_empty() {
                return 0.0;
            }
            let k = x.len() / 2;
            *x.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let excess: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|v| {
                if ring[v].len() < 3 || on_outline[v] {
                    0.0
                } else {
                    offset[v] - median(ring[v].iter().map(|&j| offset[j as usize]).collect())
                }
            })
            .collect();
        let sigma = 1.4826 * median(excess.iter().map(|e| e.abs()).collect());
        let limit = min_offset.max(6.0 * sigma);
        let mut out = self.clone();
        let mut moved = 0;
        // an outline vertex against the line of its two outline neighbours, in the plane beyond it
        for v in (0..n).filter(|&v| on_outline[v]) {
            let e = edge.offset[v];
            let peak = ring[v]
                .iter()
                .all(|&j| if on_outline[j as usize] { edge.offset[j as usize].abs() } else { excess[j as usize].abs() } < e.abs());
            if e.abs() > limit + edge.slack[v] && peak {
                out.vertices[v] = sub(self.vertices[v], scale(edge.normal[v], e));
                moved += 1;
            }
        }
        for v in 0..n {
            // alone (at most one partner: a crease has a line of them, which may run on to the
            // outline), and the peak of its ring
            let partners = ring[v].iter().filter(|&&j| raw[j as usize] * offset[v].signum() >= 0.5 * offset[v].abs()).count();
            let alone = partners <= 1;
            // by its excess, or by its raw offset: the vertices between two spikes side by side
            // carry both in their centroid, and their excess outgrows the spikes' own
            let peak = ring[v].iter().all(|&j| excess[j as usize].abs() < excess[v].abs())
                || ring[v].iter().all(|&j| raw[j as usize].abs() < raw[v].abs());
            if excess[v].abs() > limit && alone && peak {
                // The spike lowers each of its k neighbours' own offsets by 1/k of it.
                let k = ring[v].len() as f64;
                out.vertices[v] = sub(self.vertices[v], scale(normals[v], excess[v] * k / (k + 1.0)));
                moved += 1;
            }
        }
        (out, moved)
    }
}

/// Each vertex's ring of neighbours and the scan's outline, which moving vertices keeps.
struct Neighbourhoods {
    ring: Vec<Vec<u32>>,
    on_outline: Vec<bool>,
    /// An outline vertex's neighbours along the outline.
    outline_next: Vec<Vec<u32>>,
}

impl Neighbourhoods {
    fn new(faces: &[[u32; 3]], n: usize) -> Neighbourhoods {
        use rayon::prelude::*;
        let mut ring: Vec<Vec<u32>> = vec![Vec::new(); n];
        for f in faces {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                ring[a as usize].push(b);
                ring[b as usize].push(a);
            }
        }
        ring.par_iter_mut().for_each(|r| {
            r.sort_unstable();
            r.dedup();
        });
        // an outline vertex has half a ring: its offset measures the border, not a spike
        let mut on_outline = vec![false; n];
        let mut outline_next: Vec<Vec<u32>> = vec![Vec::new(); n];
        for [a, b] in crate::topo::EdgeTable::new(faces).boundary_edges() {
            on_outline[a as usize] = true;
            on_outline[b as usize] = true;
            outline_next[a as usize].push(b);
            outline_next[b as usize].push(a);
        }
        Neighbourhoods { ring, on_outline, outline_next }
    }
}

/// Beyond this angle between the faces around an outline vertex, the surface there is a fold
/// or a corner, not a plane a spike stands off.
const OUTLINE_PLANE_DEG: f64 = 20.0;

impl TriMesh {
    /// For each vertex where two outline edges meet: its offset from their far ends' midpoint,
    /// along the normal of the faces around its ring that do not touch it (a spike tilts its
    /// own faces, not those); zero where those faces are not one plane, and elsewhere.
    fn outline_offsets(&self, ring: &[Vec<u32>], outline_next: &[Vec<u32>], normals: &[V3]) -> OutlineOffsets {
        use crate::vec::{add, cross, dot, norm, scale, sub, unit_or_zero};
        let n = self.vertices.len();
        let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (t, f) in self.faces.iter().enumerate() {
            for &v in f {
                if ring[v as usize].iter().any(|&j| !outline_next[j as usize].is_empty()) {
                    faces_of[v as usize].push(t as u32);
                }
            }
        }
        let plane_cos = OUTLINE_PLANE_DEG.to_radians().cos();
        let mut offset = vec![0.0; n];
        let mut normal = vec![[0.0; 3]; n];
        let mut slack = vec![0.0; n];
        for v in 0..n {
            // two outline edges meet here (more: the outline touches itself)
            let [p, q] = outline_next[v][..] else { continue };
            let mut beyond: Vec<u32> = ring[v]
                .iter()
                .flat_map(|&j| faces_of[j as usize].iter().copied())
                .filter(|&t| !self.faces[t as usize].contains(&(v as u32)))
                .collect();
            beyond.sort_unstable();
            beyond.dedup();
            let unit: Vec<V3> = beyond
                .iter()
                .map(|&t| {
                    let [a, b, c] = self.triangle(t as usize);
                    unit_or_zero(cross(sub(b, a), sub(c, a)))
                })
                .collect();
            let nv = unit_or_zero(unit.iter().fold([0.0; 3], |s, &u| add(s, u)));
            let least_cos = unit.iter().map(|&u| dot(u, nv)).fold(1.0, f64::min);
            if unit.is_empty() || least_cos < plane_cos {
                continue;
            }
            // the sign of the vertex normal, so that ring offsets compare alike
            let nv = if dot(nv, normals[v]) < 0.0 { scale(nv, -1.0) } else { nv };
            let (x, xp, xq) = (self.vertices[v], self.vertices[p as usize], self.vertices[q as usize]);
            let off = sub(x, scale(add(xp, xq), 0.5));
            let along = dot(off, nv);
            // a corner or a step in the outline puts the midpoint beside the vertex; the faces'
            // spread over that distance bounds what the surface's own curvature can add
            let beside = norm(sub(off, scale(nv, along)));
            offset[v] = along;
            normal[v] = nv;
            slack[v] = beside * (1.0 - least_cos * least_cos).sqrt();
        }
        OutlineOffsets { offset, normal, slack }
    }
}

/// Outline vertices measured against their outline neighbours (see `outline_offsets`).
struct OutlineOffsets {
    offset: Vec<f64>,
    normal: Vec<V3>,
    /// What the surface's curvature could put into the offset.
    slack: Vec<f64>,
}

/// A component of a scan taken for debris by [`TriMesh::without_debris`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Debris {
    pub triangles: usize,
    pub area: f64,
    /// Median distance of its vertices off the rest of the scan, along the normal.
    pub offset: f64,
}
