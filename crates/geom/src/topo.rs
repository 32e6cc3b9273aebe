//! Edge–face incidence for polygon meshes (triangles and quads): boundary and non-manifold
//! edges, and connected components of faces. Sort-based, no hashing; works for any face size.

/// Every undirected edge of a face list with the faces that use it (CSR layout).
#[derive(Debug, Clone, Default)]
pub struct EdgeTable {
    /// Unique undirected edges `[lo, hi]`, sorted.
    pub edges: Vec<[u32; 2]>,
    /// `faces_of[offsets[e]..offsets[e + 1]]` are the faces using edge `e`.
    pub offsets: Vec<u32>,
    pub faces_of: Vec<u32>,
}

impl EdgeTable {
    /// Builds the table; `faces[i]` lists vertex indices in order (edge k joins k and k+1).
    /// Repeated consecutive indices (collapsed edges) are skipped.
    pub fn new<F: AsRef<[u32]>>(faces: &[F]) -> EdgeTable {
        let mut all: Vec<(u32, u32, u32)> = Vec::with_capacity(faces.len() * 4);
        for (fi, f) in faces.iter().enumerate() {
            let f = f.as_ref();
            let n = f.len();
            for k in 0..n {
                let (a, b) = (f[k], f[(k + 1) % n]);
                if a != b {
                    all.push((a.min(b), a.max(b), fi as u32));
                }
            }
        }
        // the same order as a sequential sort: equal tuples are equal in every field
        rayon::slice::ParallelSliceMut::par_sort_unstable(&mut all[..]);
        let mut t = EdgeTable { offsets: vec![0], ..Default::default() };
        for (i, &(a, b, f)) in all.iter().enumerate() {
            if i == 0 || (all[i - 1].0, all[i - 1].1) != (a, b) {
                if i > 0 {
                    t.offsets.push(t.faces_of.len() as u32);
                }
                t.edges.push([a, b]);
            }
            t.faces_of.push(f);
        }
        if !all.is_empty() {
            t.offsets.push(t.faces_of.len() as u32);
        }
        t
    }

    pub fn faces(&self, e: usize) -> &[u32] {
        &self.faces_of[self.offsets[e] as usize..self.offsets[e + 1] as usize]
    }

    /// Edges used by exactly one face (the perimeters).
    pub fn boundary_edges(&self) -> Vec<[u32; 2]> {
        (0..self.edges.len()).filter(|&e| self.faces(e).len() == 1).map(|e| self.edges[e]).collect()
    }

    /// Edges used by more than two faces.
    pub fn non_manifold_edges(&self) -> Vec<[u32; 2]> {
        (0..self.edges.len()).filter(|&e| self.faces(e).len() > 2).map(|e| self.edges[e]).collect()
    }
}

/// Union–find with path halving.
pub(crate) struct Dsu(Vec<u32>);

impl Dsu {
    pub fn new(n: usize) -> Dsu {
        Dsu((0..n as u32).collect())
    }
    pub fn find(&mut self, mut i: u32) -> u32 {
        while self.0[i as usize] != i {
            self.0[i as usize] = self.0[self.0[i as usize] as usize];
            i = self.0[i as usize];
        }
        i
    }
    pub fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

/// Connected components of faces that share a vertex: a component id per face (0-based,
/// numbered by first face) and the number of components.
pub fn face_components<F: AsRef<[u32]>>(faces: &[F], vertex_count: usize) -> (Vec<u32>, usize) {
    let mut d = Dsu::new(vertex_count);
    for f in faces {
        let f = f.as_ref();
        for w in f.windows(2) {
            d.union(w[0], w[1]);
        }
    }
    let mut label = vec![u32::MAX; vertex_count];
    let mut count = 0u32;
    let ids = faces
        .iter()
        .map(|f| {
            let r = d.find(f.as_ref()[0]) as usize;
            if label[r] == u32::MAX {
                label[r] = count;
                count += 1;
            }
            label[r]
        })
        .collect();
    (ids, count as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_quads_and_a_fin() {
        // quads 0-1-4-3 and 1-2-5-4 share edge 1-4; triangle 1-4-6 makes 1-4 non-manifold
        let faces: Vec<Vec<u32>> = vec![vec![0, 1, 4, 3], vec![1, 2, 5, 4], vec![1, 4, 6], vec![7, 8, 9]];
        let t = EdgeTable::new(&faces);
        assert_eq!(t.non_manifold_edges(), vec![[1, 4]]);
        assert_eq!(t.faces(t.edges.iter().position(|e| *e == [1, 4]).unwrap()), &[0, 1, 2]);
        assert_eq!(t.boundary_edges().len(), 6 + 2 + 3);
        let (ids, n) = face_components(&faces, 10);
        assert_eq!((ids, n), (vec![0, 0, 0, 1], 2));
    }
}
