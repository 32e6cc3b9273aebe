//! Two-domain substructured Cholesky, so that two cores share one factorisation: a plane
//! across the part's longest axis splits the nodes into halves and a one-node-layer separator.
//!
//! With the reduced DOFs ordered [interior 1, interior 2, separator], the Cholesky factor of K
//! is [L₁ 0 0; 0 L₂ 0; B₁ B₂ L_S]. Factoring Mᵢ = [Aᵢ Cᵢᵀ; Cᵢ C] (domain i with the separator
//! ordered last, C the whole separator block) gives Lᵢ and Bᵢ exactly and a trailing block Tᵢ
//! with TᵢTᵢᵀ = C − BᵢBᵢᵀ, so L_S L_Sᵀ = C − B₁B₁ᵀ − B₂B₂ᵀ = T₁T₁ᵀ + T₂T₂ᵀ − C (dense). The two
//! domain factorisations, forward and backward sweeps run on two threads; faer's own
//! parallelism works only inside supernodes and measured slower on two cores. The domains'
//! factors are single precision (half the memory and time; the engine refines the solution in
//! double); the separator is formed and factored in double, so that a mechanism's pivot, which
//! lands there last, stands out of the rounding.

use crate::error::BuiltinError;
use crate::kernels::{numeric_llt, numeric_llt_in_order_scratch, pinned_pivot, supernodal_symbolic};
use crate::layout::Layout;
use crate::ordering::Dissection;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch, LltRegularization};
use faer::linalg::matmul::matmul as dense_matmul;
use faer::linalg::matmul::triangular::{matmul, BlockStructure};
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::sparse::linalg::cholesky::supernodal::{SupernodalLltRef, SymbolicSupernodalCholesky};
use faer::sparse::linalg::cholesky::{SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::SymbolicSparseColMatRef;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Below this many reduced DOFs one sequential factorisation is about as fast.
pub const MIN_DOF: usize = 20_000;
/// Relative pivot (l²) below which a single-precision factor is refused and the double-precision
/// one decides; sound shell models measured ≥ 6·10⁻⁴. Rounding can lift a mechanism above it:
/// the engine tests small pivots by inverse iteration.
const MIN_PIVOT_F32: f64 = 1e-5;
/// Largest separator (DOFs) worth its dense Schur complement.
const MAX_SEPARATOR_DOF: usize = 6000;

pub struct SplitFactor {
    domains: [Domain; 2],
    /// Separator DOFs (reduced numbering), in the trailing order of both domains.
    sep: Vec<u32>,
    /// Lower entries of the separator block: (row, col) in separator numbering, position in K.
    c_entries: Vec<(u32, u32, u32)>,
    dense_mem: MemBuffer,
    /// Smallest pivot (l²) of the last factorisation anywhere and its DOF (reduced numbering).
    weakest: (f64, u32),
}

struct Domain {
    /// Reduced DOFs in this domain's elimination order: `interior` of them, then the separator.
    dofs: Vec<u32>,
    interior: usize,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    /// Local index of each reduced DOF of K, `u32::MAX` outside this domain.
    loc: Vec<u32>,
    symbolic: SymbolicCholesky<u32>,
    l_values: Vec<f32>,
    mem: MemBuffer,
    mem_bytes: usize,
    /// faer's parallelism inside this domain's supernodes (threads beyond the two domains).
    par: Par,
    /// TTᵀ of the trailing separator block, s × s column-major, lower triangle ([`dense_mut`]);
    /// after a successful numeric factorisation the first domain's holds L_S instead.
    gram: Vec<f64>,
    /// Columns of T in double precision, a panel at a time, on their way into `gram`.
    panel: Mat<f64>,
    /// Smallest interior pivot (l²) of the last factorisation and its DOF (reduced numbering).
    weakest: (f64, u32),
}

impl SplitFactor {
    /// Symbolic analysis of both domains of the dissection's top cut; `None` when there is
    /// none, it is lopsided or its separator is large, or faer's structure is not supernodal.
    /// With `threads` ≥ 4 each domain's supernode kernels get half of them.
    pub fn new(layout: &Layout, dissection: &Dissection, threads: usize) -> Result<Option<SplitFactor>, BuiltinError> {
        let par = if threads >= 4 { Par::rayon(threads / 2) } else { Par::Seq };
        let ndof = layout.ndof();
        let Some([a, b, _]) = dissection.top else {
            return Ok(None);
        };
        let order = &dissection.order;
        let dofs = |nodes: &[u32]| -> Vec<u32> { nodes.iter().flat_map(|&j| node_dofs(layout, j)).collect() };
        let (dofs0, dofs1, sep) = (dofs(&order[..a]), dofs(&order[a..a + b]), dofs(&order[a + b..]));
        let ns = sep.len();
        if ns == 0 || ns > MAX_SEPARATOR_DOF || 20 * ns > ndof || 4 * dofs0.len().min(dofs1.len()) < ndof {
            return Ok(None);
        }
        let mut sep_index = vec![u32::MAX; ndof];
        for (i, &g) in sep.iter().enumerate() {
            sep_index[g as usize] = i as u32;
        }
        let mut c_entries = Vec::new();
        for &g in &sep {
            let c = g as usize;
            for p in layout.col_ptr[c] as usize..layout.col_ptr[c + 1] as usize {
                let r = sep_index[layout.row_idx[p] as usize];
                if r != u32::MAX {
                    let (a, b) = (r, sep_index[c]);
                    c_entries.push((a.max(b), a.min(b), p as u32));
                }
            }
        }
        tracing::debug!(interior = ?[dofs0.len(), dofs1.len()], separator = ns, "two-domain factorisation");
        let (d0, d1) = std::thread::scope(|sc| {
            let h = sc.spawn(|| Domain::new(layout, dofs1, &sep, par));
            (Domain::new(layout, dofs0, &sep, par), h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
        });
        let (Some(d0), Some(d1)) = (d0?, d1?) else {
            return Ok(None);
        };
        let dense_mem =
            MemBuffer::try_new(cholesky_in_place_scratch::<f64>(ns, Par::Seq, Default::default())).map_err(|_| oom("the separator"))?;
        Ok(Some(SplitFactor { domains: [d0, d1], sep, c_entries, dense_mem, weakest: (f64::INFINITY, 0) }))
    }

    pub fn l_len(&self) -> usize {
        self.domains.iter().map(|d| d.l_values.len()).sum::<usize>() + self.sep.len().pow(2) / 2
    }

    pub fn bytes(&self) -> usize {
        let (s, s2) = (self.sep.len(), self.sep.len().pow(2));
        self.domains
            .iter()
            .map(|d| 4 * (d.l_values.len() + d.loc.len() + 2 * d.row_idx.len()) + 8 * (s2 + s * PANEL) + d.mem_bytes)
            .sum::<usize>()
            + 12 * self.c_entries.len()
    }

    /// Numeric factorisation of K's scaled `values`; `false` when a pivot is tiny or not
    /// positive anywhere (the caller then lets the single factorisation locate it).
    pub fn numeric(&mut self, layout: &Layout, values: &[f64]) -> bool {
        let [d0, d1] = &mut self.domains;
        // on the global pool's workers, whose matrix-product buffers (twice the L3 cache each)
        // the registration has already allocated: fresh threads would each add their own
        let (r0, r1) = rayon::join(|| d0.numeric(layout, values), || d1.numeric(layout, values));
        if !(r0 && r1) {
            return false;
        }
        let s = self.sep.len();
        let other = dense(&d1.gram, s);
        let mut schur = dense_mut(&mut d0.gram, s);
        for j in 0..s {
            for i in j..s {
                schur[(i, j)] += other[(i, j)];
            }
        }
        for &(i, j, p) in &self.c_entries {
            schur[(i as usize, j as usize)] -= values[p as usize];
        }
        let stack = MemStack::new(&mut self.dense_mem);
        if cholesky_in_place(schur.as_mut(), LltRegularization::default(), Par::Seq, stack, Default::default()).is_err() {
            return false;
        }
        let sep_weakest = (0..s).map(|j| (schur[(j, j)].powi(2), self.sep[j])).min_by(|a, b| a.0.total_cmp(&b.0));
        self.weakest = [d0.weakest, d1.weakest, sep_weakest.unwrap_or((f64::INFINITY, 0))]
            .into_iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((f64::INFINITY, 0));
        self.weakest.0 >= MIN_PIVOT_F32 && (0..s).all(|j| schur[(j, j)].is_finite())
    }

    /// The smallest pivot (l²) of the last factorisation and its DOF (reduced numbering).
    pub fn weakest(&self) -> (f64, u32) {
        self.weakest
    }

    /// Solves in place with the last numeric factorisation (to single precision).
    pub fn solve(&mut self, rhs: &mut [f64]) {
        let s = self.sep.len();
        let [d0, d1] = &self.domains;
        let gather = |d: &Domain| -> Vec<f32> {
            let mut x: Vec<f32> = d.dofs[..d.interior].iter().map(|&g| rhs[g as usize] as f32).collect();
            x.resize(d.dofs.len(), 0.0);
            d.forward_interior(&mut x);
            x
        };
        let (mut x0, mut x1) = rayon::join(|| gather(d0), || gather(d1));
        // separator: the interior sweeps left −BᵢLᵢ⁻¹bᵢ in the trailing entries
        let mut t: Vec<f64> =
            (0..s).map(|j| rhs[self.sep[j] as usize] + f64::from(x0[d0.interior + j]) + f64::from(x1[d1.interior + j])).collect();
        let l = dense(&d0.gram, s);
        solve_lower_triangular_in_place(l, MatMut::from_column_major_slice_mut(&mut t, s, 1), Par::Seq);
        solve_upper_triangular_in_place(l.transpose(), MatMut::from_column_major_slice_mut(&mut t, s, 1), Par::Seq);
        for (j, &v) in t.iter().enumerate() {
            (x0[d0.interior + j], x1[d1.interior + j]) = (v as f32, v as f32);
        }
        rayon::join(|| d0.backward_interior(&mut x0), || d1.backward_interior(&mut x1));
        for (d, x) in [(d0, &x0), (d1, &x1)] {
            for (&g, &v) in d.dofs[..d.interior].iter().zip(x.iter()) {
                rhs[g as usize] = v as f64;
            }
        }
        for (&g, &v) in self.sep.iter().zip(&t) {
            rhs[g as usize] = v;
        }
    }
}

/// Columns of T that pass through [`Domain::panel`] at a time.
const PANEL: usize = 256;

/// gram[first.., first..] += PPᵀ (lower triangle) for the panel's first `w` columns, which
/// hold T's columns from `first` on (rows from `first`); the panel is left zeroed.
fn add_panel(gram: MatMut<'_, f64>, panel: &mut Mat<f64>, first: usize, w: usize) {
    let rows = gram.nrows() - first;
    let p = panel.as_ref().submatrix(0, 0, rows, w);
    matmul(
        gram.submatrix_mut(first, first, rows, rows),
        BlockStructure::TriangularLower,
        Accum::Add,
        p,
        BlockStructure::Rectangular,
        p.transpose(),
        BlockStructure::Rectangular,
        1.0,
        Par::Seq,
    );
    panel.fill(0.0);
}

/// An s × s column-major block of which only the lower triangle is written: the upper one's
/// pages, allocated zeroed and never touched, stay out of memory (an eighth of a gigabyte per
/// domain at a 3930-DOF separator).
fn dense_mut(values: &mut [f64], s: usize) -> MatMut<'_, f64> {
    MatMut::from_column_major_slice_mut(values, s, s)
}

fn dense(values: &[f64], s: usize) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(values, s, s)
}

fn node_dofs(layout: &Layout, j: u32) -> std::ops::Range<u32> {
    layout.node_start[j as usize]..layout.node_start[j as usize + 1]
}

fn oom(what: &str) -> BuiltinError {
    BuiltinError::Numeric(format!("out of memory for {what}"))
}

impl Domain {
    /// The principal submatrix of K on `dofs` (in elimination order) and then `sep`.
    fn new(layout: &Layout, mut dofs: Vec<u32>, sep: &[u32], par: Par) -> Result<Option<Domain>, BuiltinError> {
        let interior = dofs.len();
        dofs.extend_from_slice(sep);
        let n = dofs.len();
        let mut loc = vec![u32::MAX; layout.ndof()];
        for (i, &g) in dofs.iter().enumerate() {
            loc[g as usize] = i as u32;
        }
        // the principal submatrix of K on these DOFs, lower CSC in the local order
        let mut counts = vec![0u32; n + 1];
        let each_entry = |f: &mut dyn FnMut(u32, u32)| {
            for &g in &dofs {
                let c = g as usize;
                for p in layout.col_ptr[c] as usize..layout.col_ptr[c + 1] as usize {
                    let r = loc[layout.row_idx[p] as usize];
                    if r != u32::MAX {
                        let lc = loc[c];
                        f(r.max(lc), r.min(lc));
                    }
                }
            }
        };
        each_entry(&mut |_, c| counts[c as usize + 1] += 1);
        for c in 0..n {
            counts[c + 1] += counts[c];
        }
        let col_ptr = counts.clone();
        let nnz = col_ptr[n] as usize;
        let mut row_idx = vec![0u32; nnz];
        let mut next = counts;
        each_entry(&mut |r, c| {
            row_idx[next[c as usize] as usize] = r;
            next[c as usize] += 1;
        });
        for c in 0..n {
            row_idx[col_ptr[c] as usize..col_ptr[c + 1] as usize].sort_unstable();
        }
        let a = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let ident: Vec<u32> = (0..n as u32).collect();
        let symbolic = supernodal_symbolic(a, &ident, &ident)?;
        let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() else {
            return Ok(None);
        };
        let req = numeric_llt_in_order_scratch::<f32>(sn, par);
        let mem_bytes = req.unaligned_bytes_required();
        let mem = MemBuffer::try_new(req).map_err(|_| oom("the factorisation workspace"))?;
        let mut l_values = Vec::new();
        l_values.try_reserve_exact(symbolic.len_val()).map_err(|_| oom("L"))?;
        l_values.resize(symbolic.len_val(), 0.0);
        let s = sep.len();
        let (b, e) = (sn.supernode_begin(), sn.supernode_end());
        let mut flops = 0.0;
        for i in 0..sn.n_supernodes() {
            let nc = (e[i] - b[i]) as f64;
            let p = (sn.col_ptr_for_row_idx()[i + 1] - sn.col_ptr_for_row_idx()[i]) as f64;
            flops += nc * nc * nc / 3.0 + nc * nc * p + nc * p * p;
        }
        tracing::debug!(gflop = flops / 1e9, "domain factorisation");
        Ok(Some(Domain {
            dofs,
            interior,
            col_ptr,
            row_idx,
            loc,
            symbolic,
            l_values,
            mem,
            mem_bytes,
            par,
            gram: vec![0.0; s * s],
            panel: Mat::zeros(s, PANEL.min(s)),
            weakest: (f64::INFINITY, 0),
        }))
    }

    fn supernodal(&self) -> &SymbolicSupernodalCholesky<u32> {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => s,
            SymbolicCholeskyRaw::Simplicial(_) => unreachable!("checked in Domain::new"),
        }
    }

    /// Supernodes as (first column, columns, rows below the diagonal block, values col-major).
    fn supernodes(&self) -> impl DoubleEndedIterator<Item = (usize, usize, &[u32], &[f32])> {
        let sym = self.supernodal();
        let llt = SupernodalLltRef::<u32, f32>::new(sym, &self.l_values);
        let vptr = sym.col_ptr_for_val();
        (0..sym.n_supernodes()).map(move |s| {
            let node = llt.supernode(s);
            let vals = &self.l_values[vptr[s] as usize..vptr[s + 1] as usize];
            (node.start(), node.val().ncols(), node.pattern(), vals)
        })
    }

    /// Factorises this domain's matrix and forms TTᵀ; `false` on a tiny or pinned pivot.
    fn numeric(&mut self, layout: &Layout, k_values: &[f64]) -> bool {
        // the single-precision values live through the factorisation only: the solves after it
        // (their vectors a tenth of a gigabyte at the hood scale) do not stand on top of them
        let values = self.gather(layout, k_values);
        let pattern = (self.col_ptr.as_slice(), self.row_idx.as_slice(), values.as_slice());
        let factored = numeric_llt(&self.symbolic, true, &mut self.l_values, pattern, self.par, &mut self.mem).is_ok();
        drop(values);
        if !factored {
            return false;
        }
        let k = self.interior;
        let mut pivots_ok = true;
        let mut weakest = (f64::INFINITY, 0);
        let mut gram_values = std::mem::take(&mut self.gram);
        let mut panel = std::mem::replace(&mut self.panel, Mat::new());
        let s = self.dofs.len() - k;
        let mut gram = dense_mut(&mut gram_values, s);
        for j in 0..s {
            gram.as_mut().col_mut(j).subrows_mut(j, s - j).fill(0.0);
        }
        // T's columns go through the panel a few hundred at a time: TTᵀ = Σ PPᵀ, with no
        // dense copy of T beside the factor
        let mut first = 0;
        for (start, nc, pattern, vals) in self.supernodes() {
            let nr = nc + pattern.len();
            for c in 0..nc {
                let l = vals[c * nr + c] as f64;
                if start + c < k && l * l < weakest.0 {
                    weakest = (l * l, self.dofs[start + c]);
                }
                pivots_ok &= !pinned_pivot(l) && l.is_finite() && l * l >= MIN_PIVOT_F32;
            }
            for c in k.max(start)..start + nc {
                let col = &vals[(c - start) * nr..(c - start + 1) * nr];
                let j = c - k - first;
                for r in c - start..nc {
                    panel[(start + r - k - first, j)] = f64::from(col[r]);
                }
                for (q, &row) in pattern.iter().enumerate() {
                    panel[(row as usize - k - first, j)] = f64::from(col[nc + q]);
                }
                if j + 1 == panel.ncols() || c + 1 == self.dofs.len() {
                    add_panel(gram.as_mut(), &mut panel, first, j + 1);
                    first += j + 1;
                }
            }
        }
        tracing::debug!(min_pivot = weakest.0, "domain numeric LLT (single precision)");
        self.weakest = weakest;
        (self.gram, self.panel) = (gram_values, panel);
        pivots_ok
    }

    /// This domain's entries of K in single precision. A map from K's positions would cost 4
    /// bytes per entry (a quarter of a gigabyte for both domains at the hood scale), so each
    /// run of one node's rows in a column of K is found by one bisection: node blocks are
    /// dense, in K and in each domain, and a node's DOFs stay consecutive.
    fn gather(&self, layout: &Layout, k_values: &[f64]) -> Vec<f32> {
        let Domain { dofs, loc, col_ptr, row_idx, .. } = self;
        let mut values = vec![0.0f32; row_idx.len()];
        let find = |col: usize, row: u32| -> usize {
            let (a, b) = (col_ptr[col] as usize, col_ptr[col + 1] as usize);
            a + row_idx[a..b].partition_point(|&x| x < row)
        };
        for (lc, &g) in dofs.iter().enumerate() {
            let (g, lc32) = (g as usize, lc as u32);
            let (mut p, end) = (layout.col_ptr[g] as usize, layout.col_ptr[g + 1] as usize);
            while p < end {
                let (kr, r) = (layout.row_idx[p], loc[layout.row_idx[p] as usize]);
                if r == u32::MAX {
                    p += 1;
                    continue;
                }
                let node = layout.dof_node[kr as usize];
                let mut k = 1;
                while p + k < end && layout.row_idx[p + k] == kr + k as u32 && layout.dof_node[(kr as usize) + k] == node {
                    k += 1;
                }
                let run = &k_values[p..p + k];
                if r >= lc32 {
                    // rows r.. of column lc
                    let q = find(lc, r);
                    for (v, &x) in values[q..q + k].iter_mut().zip(run) {
                        *v = x as f32;
                    }
                } else if r + k as u32 <= lc32 {
                    // row lc of columns r..: one node's columns share their rows past the node
                    let q0 = find(r as usize, lc32) - col_ptr[r as usize] as usize;
                    for (i, &x) in run.iter().enumerate() {
                        values[col_ptr[r as usize + i] as usize + q0 - i] = x as f32;
                    }
                } else {
                    for (i, &x) in run.iter().enumerate() {
                        let ri = r + i as u32;
                        values[find(ri.min(lc32) as usize, ri.max(lc32))] = x as f32;
                    }
                }
                p += k;
            }
        }
        values
    }

    /// Forward sweep over the interior columns only; leaves −B·L⁻¹b in the separator entries.
    fn forward_interior(&self, x: &mut [f32]) {
        let k = self.interior;
        let mut below = Vec::new();
        for (start, nc, pattern, vals) in self.supernodes() {
            if start >= k {
                break;
            }
            let nr = nc + pattern.len();
            let kc = (start + nc).min(k) - start;
            let l = MatRef::from_column_major_slice(vals, nr, nc);
            let (head, tail) = x.split_at_mut(start + kc);
            let xb = MatMut::from_column_major_slice_mut(&mut head[start..], kc, 1);
            solve_lower_triangular_in_place(l.submatrix(0, 0, kc, kc), xb, Par::Seq);
            below.resize(nr - kc, 0.0);
            let xb = MatRef::from_column_major_slice(&head[start..], kc, 1);
            dense_matmul(
                MatMut::from_column_major_slice_mut(&mut below, nr - kc, 1),
                Accum::Replace,
                l.submatrix(kc, 0, nr - kc, kc),
                xb,
                1.0,
                Par::Seq,
            );
            // rows kc..nc are the block's own (separator) columns, then the pattern
            for (i, v) in below[..nc - kc].iter().enumerate() {
                tail[i] -= v;
            }
            for (&row, v) in pattern.iter().zip(&below[nc - kc..]) {
                x[row as usize] -= v;
            }
        }
    }

    /// Backward sweep over the interior columns, the separator entries already solved.
    fn backward_interior(&self, x: &mut [f32]) {
        let k = self.interior;
        let mut below = Vec::new();
        for (start, nc, pattern, vals) in self.supernodes().rev() {
            if start >= k {
                continue;
            }
            let nr = nc + pattern.len();
            let kc = (start + nc).min(k) - start;
            let l = MatRef::from_column_major_slice(vals, nr, nc);
            below.clear();
            below.extend_from_slice(&x[start + kc..start + nc]);
            below.extend(pattern.iter().map(|&row| x[row as usize]));
            let mut xb = MatMut::from_column_major_slice_mut(&mut x[start..start + kc], kc, 1);
            dense_matmul(
                xb.as_mut(),
                Accum::Add,
                l.submatrix(kc, 0, nr - kc, kc).transpose(),
                MatRef::from_column_major_slice(&below, nr - kc, 1),
                -1.0,
                Par::Seq,
            );
            solve_upper_triangular_in_place(l.submatrix(0, 0, kc, kc).transpose(), xb, Par::Seq);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::Dependencies;

    /// Every entry of a domain is gathered from its own position of K, with nodes of 6, 5 and
    /// 4 DOFs, a node order that is not K's, and a separator in the middle of the numbering.
    #[test]
    fn a_domain_gathers_each_entry_from_its_position_in_k() {
        let (nx, ny) = (7u32, 5u32);
        let quads: Vec<Vec<u32>> = (0..ny - 1)
            .flat_map(|j| (0..nx - 1).map(move |i| vec![j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i]))
            .collect();
        let refs: Vec<&[u32]> = quads.iter().map(|q| q.as_slice()).collect();
        let mut deps = Dependencies::default();
        deps.rows.insert((9, 5), vec![((9, 4), 0.5)]);
        deps.rows.insert((16, 3), vec![((16, 4), 1.0)]);
        deps.rows.insert((16, 5), vec![((16, 4), 2.0)]);
        let layout = Layout::build((nx * ny) as usize, &refs, &deps).unwrap();
        let dofs_of = |nodes: &[u32]| -> Vec<u32> { nodes.iter().flat_map(|&j| node_dofs(&layout, j)).collect() };
        // the domain: columns 0..=3 of the grid in a scrambled node order; separator column 3
        let mut interior: Vec<u32> = (0..ny).flat_map(|j| (0..3).map(move |i| j * nx + i)).collect();
        interior.reverse();
        interior.swap(2, 9);
        let sep: Vec<u32> = (0..ny).map(|j| j * nx + 3).rev().collect();
        let d = Domain::new(&layout, dofs_of(&interior), &dofs_of(&sep), Par::Seq).unwrap().unwrap();
        let positions: Vec<f64> = (0..layout.nnz()).map(|p| p as f64).collect();
        let values = d.gather(&layout, &positions);
        let mut seen = 0;
        for c in 0..d.dofs.len() {
            for q in d.col_ptr[c] as usize..d.col_ptr[c + 1] as usize {
                let (gr, gc) = (d.dofs[d.row_idx[q] as usize], d.dofs[c]);
                assert_eq!(values[q] as usize, layout.pos(gr.max(gc), gr.min(gc)), "entry {q} of column {c}");
                seen += 1;
            }
        }
        assert_eq!(seen, values.len());
        assert!(layout.node_ndof(16) == 4 && layout.node_ndof(9) == 5);
    }
}
