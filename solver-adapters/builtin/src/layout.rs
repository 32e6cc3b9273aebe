//! DOF numbering and the fixed lower-triangular CSC sparsity pattern of the reduced system:
//! 6 DOFs per node minus the constraint-eliminated ones, node blocks dense; an AMD ordering
//! on the node graph, expanded to DOFs, on request.

use crate::constraints::Dependencies;
use crate::error::BuiltinError;

/// The reduced system's structure. Depends only on connectivity and on which DOFs constraints
/// eliminate — not on coordinates, prescribed values, nodal frames or the prescribed set.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// First reduced DOF of each node (len n+1).
    pub node_start: Vec<u32>,
    /// Per node and global DOF 0..6: offset inside the node block, −1 when eliminated.
    pub local: Vec<[i8; 6]>,
    /// Node of each reduced DOF.
    pub dof_node: Vec<u32>,
    pub col_ptr: Vec<u32>,
    pub row_idx: Vec<u32>,
    /// Per node J: the coupled nodes I > J (sorted) and the DOF offset of each in J's columns.
    nb_ptr: Vec<u32>,
    nb: Vec<u32>,
    nb_off: Vec<u32>,
    /// Nodes that carry stiffness or constraints (others are pinned when unprescribed).
    pub attached: Vec<bool>,
}

impl Layout {
    pub fn ndof(&self) -> usize {
        self.dof_node.len()
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    pub fn n_nodes(&self) -> usize {
        self.local.len()
    }

    /// The nodes I > J coupled to node J in the pattern.
    pub fn upper_neighbours(&self, j: u32) -> &[u32] {
        &self.nb[self.nb_ptr[j as usize] as usize..self.nb_ptr[j as usize + 1] as usize]
    }

    pub fn node_ndof(&self, n: u32) -> u32 {
        self.node_start[n as usize + 1] - self.node_start[n as usize]
    }

    /// Position in `row_idx`/values of the entry (r, c), r ≥ c, which must be in the pattern.
    #[inline]
    pub fn pos(&self, r: u32, c: u32) -> usize {
        debug_assert!(r >= c);
        let j = self.dof_node[c as usize];
        let i = self.dof_node[r as usize];
        let lj = c - self.node_start[j as usize];
        let base = self.col_ptr[c as usize] as usize;
        if i == j {
            return base + (r - c) as usize;
        }
        self.block_pos(i, j, lj) + (r - self.node_start[i as usize]) as usize
    }

    /// Position of the entry (first DOF of node I, DOF `lj` of node J) for coupled nodes I > J;
    /// the rows of node I's DOFs follow it contiguously.
    #[inline]
    pub fn block_pos(&self, i: u32, j: u32, lj: u32) -> usize {
        let c = (self.node_start[j as usize] + lj) as usize;
        let (a, b) = (self.nb_ptr[j as usize] as usize, self.nb_ptr[j as usize + 1] as usize);
        let k = a + self.nb[a..b].binary_search(&i).expect("entry outside the sparsity pattern");
        self.col_ptr[c] as usize + (self.node_ndof(j) - lj) as usize + self.nb_off[k] as usize
    }

    /// Builds the layout from element connectivity (node lists) and the dependencies.
    pub fn build(n_nodes: usize, elements: &[&[u32]], deps: &Dependencies) -> Result<Layout, BuiltinError> {
        let mut local = vec![[0i8; 6]; n_nodes];
        let mut node_start = vec![0u32; n_nodes + 1];
        for n in 0..n_nodes {
            let mut k = 0i8;
            for d in 0..6u8 {
                if deps.is_dependent((n as u32, d)) {
                    local[n][d as usize] = -1;
                } else {
                    local[n][d as usize] = k;
                    k += 1;
                }
            }
            node_start[n + 1] = node_start[n] + k as u32;
        }
        let ndof = node_start[n_nodes] as usize;
        if ndof > u32::MAX as usize / 2 {
            return Err(BuiltinError::Numeric(format!("{ndof} DOFs exceed the index range")));
        }
        // carriers: the nodes whose reduced DOFs a node's global DOFs expand into
        let mut carriers: Vec<Vec<u32>> =
            (0..n_nodes as u32).map(|n| if node_start[n as usize + 1] > node_start[n as usize] { vec![n] } else { vec![] }).collect();
        let mut attached = vec![false; n_nodes];
        for (&(n, _), row) in &deps.rows {
            attached[n as usize] = true;
            for &((m, _), _) in row {
                carriers[n as usize].push(m);
                attached[m as usize] = true;
            }
        }
        for c in carriers.iter_mut() {
            c.sort_unstable();
            c.dedup();
        }
        let mut upper: Vec<Vec<u32>> = vec![Vec::new(); n_nodes];
        let add_group = |group: &[u32], upper: &mut Vec<Vec<u32>>| {
            for &a in group {
                for &b in group {
                    if b > a {
                        upper[a as usize].push(b);
                    }
                }
            }
        };
        let mut group = Vec::new();
        for el in elements {
            group.clear();
            for &a in el.iter() {
                attached[a as usize] = true;
                group.extend_from_slice(&carriers[a as usize]);
            }
            group.sort_unstable();
            group.dedup();
            add_group(&group, &mut upper);
        }
        // a dependent node without elements still couples its carriers (e.g. MPC chains)
        for c in carriers.iter().filter(|c| c.len() > 1) {
            add_group(c, &mut upper);
        }
        let mut nb_ptr = vec![0u32; n_nodes + 1];
        let mut nb = Vec::new();
        let mut nb_off = Vec::new();
        for j in 0..n_nodes {
            let u = &mut upper[j];
            u.sort_unstable();
            u.dedup();
            let mut off = 0u32;
            for &i in u.iter() {
                nb.push(i);
                nb_off.push(off);
                off += node_start[i as usize + 1] - node_start[i as usize];
            }
            nb_ptr[j + 1] = nb.len() as u32;
        }
        let mut col_ptr = Vec::with_capacity(ndof + 1);
        col_ptr.push(0u32);
        let nnz: usize = (0..n_nodes)
            .map(|j| {
                let d = (node_start[j + 1] - node_start[j]) as usize;
                let below: usize = nb[nb_ptr[j] as usize..nb_ptr[j + 1] as usize]
                    .iter()
                    .map(|&i| (node_start[i as usize + 1] - node_start[i as usize]) as usize)
                    .sum();
                d * (d + 1) / 2 + d * below
            })
            .sum();
        if nnz > u32::MAX as usize {
            return Err(BuiltinError::Numeric("matrix too large for 32-bit indices".into()));
        }
        let mut row_idx: Vec<u32> = Vec::new();
        row_idx.try_reserve_exact(nnz).map_err(|_| BuiltinError::Numeric(format!("out of memory for the pattern ({nnz} entries)")))?;
        let mut dof_node = vec![0u32; ndof];
        for j in 0..n_nodes {
            let (s, e) = (node_start[j], node_start[j + 1]);
            for c in s..e {
                dof_node[c as usize] = j as u32;
                row_idx.extend(c..e);
                for &i in &nb[nb_ptr[j] as usize..nb_ptr[j + 1] as usize] {
                    row_idx.extend(node_start[i as usize]..node_start[i as usize + 1]);
                }
                col_ptr.push(row_idx.len() as u32);
            }
        }
        debug_assert_eq!(row_idx.len(), nnz);
        Ok(Layout { node_start, local, dof_node, col_ptr, row_idx, nb_ptr, nb, nb_off, attached })
    }

    /// Fill-reducing permutation of the reduced DOFs (forward: new → old, inverse: old → new):
    /// AMD on the node graph, expanded to each node's DOFs.
    pub fn amd_dof_order(&self) -> Result<(Vec<u32>, Vec<u32>), BuiltinError> {
        node_ordering(self.n_nodes(), &self.nb_ptr, &self.nb, &self.node_start)
    }

    /// Approximate bytes held by the pattern.
    pub fn bytes(&self) -> usize {
        4 * (self.col_ptr.len()
            + self.row_idx.len()
            + self.nb.len() * 2
            + self.nb_ptr.len()
            + self.dof_node.len() * 3
            + self.node_start.len())
            + 6 * self.local.len()
    }
}

/// AMD on the node graph (faer), expanded to the DOFs of each node in order.
fn node_ordering(n: usize, nb_ptr: &[u32], nb: &[u32], node_start: &[u32]) -> Result<(Vec<u32>, Vec<u32>), BuiltinError> {
    let ndof = node_start[n] as usize;
    // full symmetric node graph (AMD uses the pattern of A + Aᵀ)
    let mut cols: Vec<Vec<u32>> = vec![Vec::new(); n];
    for j in 0..n {
        cols[j].push(j as u32);
        for &i in &nb[nb_ptr[j] as usize..nb_ptr[j + 1] as usize] {
            cols[j].push(i);
            cols[i as usize].push(j as u32);
        }
    }
    let mut cp = vec![0u32; n + 1];
    let mut ri = Vec::new();
    for j in 0..n {
        cols[j].sort_unstable();
        ri.extend_from_slice(&cols[j]);
        cp[j + 1] = ri.len() as u32;
    }
    drop(cols);
    let fwd = amd_order(n, &cp, &ri)?;
    let mut dfwd = Vec::with_capacity(ndof);
    for &node in &fwd {
        dfwd.extend(node_start[node as usize]..node_start[node as usize + 1]);
    }
    let mut dinv = vec![0u32; ndof];
    for (new, &old) in dfwd.iter().enumerate() {
        dinv[old as usize] = new as u32;
    }
    Ok((dfwd, dinv))
}

/// faer's AMD on a full symmetric pattern (diagonal included): the forward permutation.
pub(crate) fn amd_order(n: usize, cp: &[u32], ri: &[u32]) -> Result<Vec<u32>, BuiltinError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::sparse::SymbolicSparseColMatRef;
    let mut fwd = vec![0u32; n];
    let mut inv = vec![0u32; n];
    if n > 0 {
        let a = SymbolicSparseColMatRef::new_checked(n, n, cp, None, ri);
        let mut mem = MemBuffer::try_new(faer::sparse::linalg::amd::order_scratch::<u32>(n, ri.len()))
            .map_err(|_| BuiltinError::Numeric("out of memory for the ordering".into()))?;
        faer::sparse::linalg::amd::order(&mut fwd, &mut inv, a, Default::default(), MemStack::new(&mut mem))
            .map_err(|e| BuiltinError::Numeric(format!("AMD ordering failed: {e:?}")))?;
    }
    Ok(fwd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_lookup_covers_every_coupled_pair() {
        let els: Vec<Vec<u32>> = vec![vec![0, 1, 3], vec![1, 2, 3], vec![3, 4]];
        let refs: Vec<&[u32]> = els.iter().map(|e| e.as_slice()).collect();
        let mut deps = Dependencies::default();
        deps.rows.insert((4, 0), vec![((0, 0), 1.0)]); // couples 0 with 3 and 4
        let l = Layout::build(5, &refs, &deps).unwrap();
        assert_eq!(l.ndof(), 29);
        let mut seen = std::collections::HashSet::new();
        for c in 0..l.ndof() as u32 {
            for r in c..l.ndof() as u32 {
                let (i, j) = (l.dof_node[r as usize], l.dof_node[c as usize]);
                let coupled = i == j || els.iter().any(|e| e.contains(&i) && e.contains(&j)) || [i, j] == [4, 0] || [i, j] == [0, 4];
                if coupled {
                    let p = l.pos(r, c);
                    assert_eq!(l.row_idx[p], r);
                    assert!(p >= l.col_ptr[c as usize] as usize && p < l.col_ptr[c as usize + 1] as usize);
                    assert!(seen.insert(p));
                }
            }
        }
        assert_eq!(seen.len(), l.nnz());
        let mut sorted = l.amd_dof_order().unwrap().0;
        sorted.sort();
        assert_eq!(sorted, (0..29).collect::<Vec<u32>>());
    }
}
