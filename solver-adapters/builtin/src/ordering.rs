//! Geometric nested dissection of the node graph: each piece is cut by the plane (among a few
//! in its own mid-plane) that gives the smallest one-node-layer separator, the separator is
//! ordered after both halves, and small leaves are ordered by AMD.

use crate::error::BuiltinError;
use crate::layout::{amd_order, Layout};
use nalgebra::{Matrix3, Vector3};

/// Pieces up to this many nodes are ordered by AMD instead of being cut further.
const LEAF_NODES: usize = 32;
/// Cutting directions tried per piece, spread over half a turn in the piece's mid-plane.
const DIRECTIONS: usize = 16;

/// A fill-reducing node order with the structure of its top-level cut.
#[derive(Debug, Clone, PartialEq)]
pub struct Dissection {
    /// Nodes with reduced DOFs, in elimination order.
    pub order: Vec<u32>,
    /// Node counts of the top cut's first half, second half and separator (`order[..a]`,
    /// `order[a..a + b]`, the rest); `None` when the top level was not cut.
    pub top: Option<[usize; 3]>,
}

/// Orders the layout's nodes (those with reduced DOFs) by geometric nested dissection.
pub fn dissect(layout: &Layout, coords: &[[f64; 3]]) -> Result<Dissection, BuiltinError> {
    let n = layout.n_nodes();
    let mut adj_ptr = vec![0u32; n + 1];
    for j in 0..n as u32 {
        for &i in layout.upper_neighbours(j) {
            adj_ptr[j as usize + 1] += 1;
            adj_ptr[i as usize + 1] += 1;
        }
    }
    for j in 0..n {
        adj_ptr[j + 1] += adj_ptr[j];
    }
    let mut next = adj_ptr.clone();
    let mut adj = vec![0u32; adj_ptr[n] as usize];
    for j in 0..n as u32 {
        for &i in layout.upper_neighbours(j) {
            adj[next[j as usize] as usize] = i;
            next[j as usize] += 1;
            adj[next[i as usize] as usize] = j;
            next[i as usize] += 1;
        }
    }
    let mut d = Dissector { coords, adj_ptr, adj, mark: vec![NONE; n], local: vec![u32::MAX; n] };
    let nodes: Vec<u32> = (0..n as u32).filter(|&j| layout.node_ndof(j) > 0).collect();
    let mut order = Vec::with_capacity(nodes.len());
    let top = d.piece(nodes, &mut order)?;
    Ok(Dissection { order, top })
}

const NONE: u8 = u8::MAX;

struct Dissector<'a> {
    coords: &'a [[f64; 3]],
    adj_ptr: Vec<u32>,
    adj: Vec<u32>,
    /// Side of each node of the piece being cut (0, 1; 2 = separator), `NONE` elsewhere.
    mark: Vec<u8>,
    local: Vec<u32>,
}

impl Dissector<'_> {
    fn neighbours(&self, j: u32) -> &[u32] {
        &self.adj[self.adj_ptr[j as usize] as usize..self.adj_ptr[j as usize + 1] as usize]
    }

    /// Appends the piece's nodes to `order`; returns its cut's sizes when it was cut.
    fn piece(&mut self, nodes: Vec<u32>, order: &mut Vec<u32>) -> Result<Option<[usize; 3]>, BuiltinError> {
        if nodes.len() > LEAF_NODES {
            if let Some([a, b, s]) = self.cut(&nodes) {
                let sizes = [a.len(), b.len(), s.len()];
                self.piece(a, order)?;
                self.piece(b, order)?;
                order.extend_from_slice(&s);
                return Ok(Some(sizes));
            }
        }
        self.leaf(&nodes, order)?;
        Ok(None)
    }

    /// The best of [`DIRECTIONS`] median cuts: (half without separator, other half, separator).
    fn cut(&mut self, nodes: &[u32]) -> Option<[Vec<u32>; 3]> {
        let x = |j: u32| Vector3::from(self.coords[j as usize]);
        let centre = nodes.iter().fold(Vector3::zeros(), |c, &j| c + x(j)) / nodes.len() as f64;
        let cov = nodes.iter().fold(Matrix3::zeros(), |m, &j| {
            let d = x(j) - centre;
            m + d * d.transpose()
        });
        if !cov.iter().all(|v| v.is_finite()) {
            return None;
        }
        let eig = cov.symmetric_eigen();
        let mut axes: Vec<usize> = (0..3).collect();
        axes.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let (e1, e2) = (eig.eigenvectors.column(axes[0]).into_owned(), eig.eigenvectors.column(axes[1]).into_owned());
        let mut best: Option<(usize, Vector3<f64>, u8)> = None;
        let mut proj: Vec<(f64, u32)> = Vec::with_capacity(nodes.len());
        for k in 0..DIRECTIONS {
            let t = std::f64::consts::PI * k as f64 / DIRECTIONS as f64;
            let dir = t.cos() * e1 + t.sin() * e2;
            let (s, from) = self.split_along(nodes, &dir, nodes.len() / 2, None, &mut proj);
            if best.is_none_or(|(bs, ..)| s < bs) {
                best = Some((s, dir, from));
            }
        }
        let (s, dir, from) = best?;
        // a separator this large means the piece is not sheet-like here: stop cutting
        if 3 * s > nodes.len() {
            self.clear(nodes);
            return None;
        }
        // the separator comes out of one side: move the cut so that both halves keep as many
        let mid = if from == 0 { (nodes.len() + s) / 2 } else { (nodes.len() - s) / 2 };
        self.split_along(nodes, &dir, mid, Some(from), &mut proj);
        let mut parts: [Vec<u32>; 3] = Default::default();
        for &j in nodes {
            parts[self.mark[j as usize] as usize].push(j);
        }
        self.clear(nodes);
        if parts[0].is_empty() || parts[1].is_empty() {
            return None;
        }
        Some(parts)
    }

    /// Marks the nodes by a plane normal to `dir` with `mid` nodes below it: side 0, side 1
    /// and separator 2, the nodes of side `from` (by default the side giving fewer) that are
    /// coupled to the other side. Returns the separator's size and side.
    fn split_along(&mut self, nodes: &[u32], dir: &Vector3<f64>, mid: usize, from: Option<u8>, proj: &mut Vec<(f64, u32)>) -> (usize, u8) {
        proj.clear();
        proj.extend(nodes.iter().map(|&j| (Vector3::from(self.coords[j as usize]).dot(dir), j)));
        let mid = mid.min(proj.len() - 1);
        proj.select_nth_unstable_by(mid, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (i, &(_, j)) in proj.iter().enumerate() {
            self.mark[j as usize] = u8::from(i >= mid);
        }
        let on_boundary = |d: &Self, j: u32| {
            let m = d.mark[j as usize];
            d.neighbours(j).iter().any(|&i| d.mark[i as usize] == 1 - m)
        };
        let from = from.unwrap_or_else(|| {
            let mut count = [0usize; 2];
            for &j in nodes {
                if on_boundary(self, j) {
                    count[self.mark[j as usize] as usize] += 1;
                }
            }
            u8::from(count[1] < count[0])
        });
        let sep: Vec<u32> = nodes.iter().copied().filter(|&j| self.mark[j as usize] == from && on_boundary(self, j)).collect();
        for &j in &sep {
            self.mark[j as usize] = 2;
        }
        (sep.len(), from)
    }

    fn clear(&mut self, nodes: &[u32]) {
        for &j in nodes {
            self.mark[j as usize] = NONE;
        }
    }

    /// AMD on the piece's own graph.
    fn leaf(&mut self, nodes: &[u32], order: &mut Vec<u32>) -> Result<(), BuiltinError> {
        for (i, &j) in nodes.iter().enumerate() {
            self.local[j as usize] = i as u32;
        }
        let mut cp = vec![0u32];
        let mut ri = Vec::new();
        for (i, &j) in nodes.iter().enumerate() {
            let start = ri.len();
            ri.push(i as u32);
            ri.extend(self.neighbours(j).iter().map(|&m| self.local[m as usize]).filter(|&l| l != u32::MAX));
            ri[start..].sort_unstable();
            cp.push(ri.len() as u32);
        }
        let fwd = amd_order(nodes.len(), &cp, &ri)?;
        order.extend(fwd.iter().map(|&i| nodes[i as usize]));
        for &j in nodes {
            self.local[j as usize] = u32::MAX;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::Dependencies;
    use crate::meshgen::{grid, regular, GridSpec};

    #[test]
    fn the_top_cut_separates_and_the_order_is_a_permutation() {
        // a 90×40 sheet, tilted so that no cut is along a coordinate axis
        let spec = GridSpec { nx: 90, ny: 40, triangles: false, young: 1.0, poisson: 0.3, thickness: 1.0 };
        let m = grid(&spec, |u, v| [90.0 * u * 0.8 - 40.0 * v * 0.6, 90.0 * u * 0.6 + 40.0 * v * 0.8, 3.0 * u * v], regular);
        let els: Vec<&[u32]> = m.elements.iter().map(|e| e.nodes.as_slice()).collect();
        let layout = Layout::build(m.coords.len(), &els, &Dependencies::default()).unwrap();
        let d = dissect(&layout, &m.coords).unwrap();
        let mut sorted = d.order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..m.coords.len() as u32).collect::<Vec<_>>());
        let [a, b, s] = d.top.expect("a sheet this size is cut");
        assert_eq!(a + b + s, m.coords.len());
        // across the long axis: one grid line of 41 nodes
        assert!(s <= 41, "separator of {s} nodes");
        assert!(a.abs_diff(b) <= s, "halves {a} and {b}");
        let mut part = vec![0u8; m.coords.len()];
        for &j in &d.order[a..a + b] {
            part[j as usize] = 1;
        }
        for &j in &d.order[a + b..] {
            part[j as usize] = 2;
        }
        for j in 0..m.coords.len() as u32 {
            for &i in layout.upper_neighbours(j) {
                let pair = [part[j as usize], part[i as usize]];
                assert!(pair != [0, 1] && pair != [1, 0], "nodes {j} and {i} couple the halves");
            }
        }
    }
}
