//! faer supernodal Cholesky (LLᵀ) of the reduced, diagonally scaled system: symbolic analysis
//! once per layout, numeric refactorisation into reused buffers, and pivot-based detection of
//! mechanisms (pivots below a relative threshold are pinned, located and reported). With two
//! or more threads a large system is factored as two domains in single precision
//! ([`crate::split`]); any pivot trouble there falls back to the single double-precision
//! factorisation, which locates the mechanism.

use crate::error::BuiltinError;
use crate::kernels::{numeric_llt, pinned_pivot, supernodal_symbolic};
use crate::layout::Layout;
use crate::split::{self, SplitFactor};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{LltRef, SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::SymbolicSparseColMatRef;
use faer::{Conj, MatMut, Par};

/// The factorisation of one layout: two domains on two threads when that applies, otherwise
/// (and after a pivot problem in the split one) a single faer factorisation.
pub struct Factor {
    split: Option<SplitFactor>,
    single: Option<Single>,
    /// Whether the last successful numeric factorisation was the split one.
    use_split: bool,
    threads: usize,
}

impl std::fmt::Debug for Factor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Factor").field("split", &self.split.is_some()).field("single", &self.single).finish()
    }
}

impl Factor {
    /// Symbolic analysis: two domains when `threads` ≥ 2 and the system is large and splits
    /// well (`coords` give the cutting direction), else one with the layout's ordering.
    pub fn symbolic(layout: &Layout, coords: &[[f64; 3]], threads: usize) -> Result<Factor, BuiltinError> {
        let split = if threads >= 2 && layout.ndof() >= split::MIN_DOF {
            SplitFactor::new(layout, &crate::ordering::dissect(layout, coords)?, threads)?
        } else {
            None
        };
        let single = match split {
            Some(_) => None,
            None => Some(Single::symbolic(layout, single_par(threads))?),
        };
        Ok(Factor { use_split: split.is_some(), split, single, threads })
    }

    pub fn l_len(&self) -> usize {
        self.split.as_ref().map_or(0, |s| s.l_len()) + self.single.as_ref().map_or(0, |s| s.l_len())
    }

    pub fn bytes(&self) -> usize {
        self.split.as_ref().map_or(0, |s| s.bytes()) + self.single.as_ref().map_or(0, |s| s.bytes())
    }

    pub fn is_split(&self) -> bool {
        self.use_split
    }

    /// Whether the last factorisation is double precision; the two-domain one is single.
    pub fn is_exact(&self) -> bool {
        !self.use_split
    }

    /// The smallest pivot (l²) of a single-precision factorisation and its DOF; `None` for a
    /// double-precision one, whose pivots locate mechanisms themselves.
    pub fn weakest(&self) -> Option<(f64, u32)> {
        self.split.as_ref().filter(|_| self.use_split).map(|s| s.weakest())
    }

    /// Numeric LLᵀ in double precision, leaving the two-domain factorisation for good.
    pub fn numeric_exact(&mut self, layout: &Layout, values: &[f64]) -> Result<Numeric, BuiltinError> {
        self.split = None;
        self.numeric(layout, values)
    }

    /// Numeric LLᵀ of the scaled matrix (unit diagonal expected).
    pub fn numeric(&mut self, layout: &Layout, values: &[f64]) -> Result<Numeric, BuiltinError> {
        if let Some(split) = &mut self.split {
            // the dense separator work, too, on the global pool's workers (see SplitFactor::numeric)
            if rayon::scope(|_| split.numeric(layout, values)) {
                self.use_split = true;
                return Ok(Numeric::Ok);
            }
            tracing::debug!("two-domain factorisation met a small pivot: single factorisation");
            self.split = None;
        }
        self.use_split = false;
        let single = match &mut self.single {
            Some(s) => s,
            None => self.single.insert(Single::symbolic(layout, single_par(self.threads))?),
        };
        single.numeric(layout, values)
    }

    /// Solves in place with the last numeric factorisation.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        match (&mut self.split, &mut self.single) {
            (Some(split), _) if self.use_split => rayon::scope(|_| split.solve(rhs)),
            (_, Some(single)) => single.solve(rhs),
            _ => debug_assert!(false, "solve before a numeric factorisation"),
        }
    }
}

/// Parallel supernode kernels only pay off with several free cores (reference notes §3).
fn single_par(threads: usize) -> usize {
    if threads >= 4 {
        threads
    } else {
        1
    }
}

struct Single {
    /// Elimination order of the reduced DOFs (new → old).
    perm_fwd: Vec<u32>,
    symbolic: SymbolicCholesky<u32>,
    l_values: Vec<f64>,
    mem: MemBuffer,
    scratch_bytes: usize,
    par: Par,
}

impl std::fmt::Debug for Single {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Single").field("n", &self.symbolic.nrows()).field("len_val", &self.l_values.len()).finish()
    }
}

/// Outcome of a numeric factorisation.
pub enum Numeric {
    Ok,
    /// Reduced DOFs (original numbering) whose pivots were below [`PIVOT_TOL`].
    Singular(Vec<u32>),
    /// The factorisation stopped at a non-positive pivot (reduced DOF, original numbering).
    Failed(u32),
}

impl Single {
    /// Symbolic analysis with the layout's node-based fill-reducing ordering.
    fn symbolic(layout: &Layout, threads: usize) -> Result<Single, BuiltinError> {
        let n = layout.ndof();
        let a = SymbolicSparseColMatRef::new_checked(n, n, &layout.col_ptr, None, &layout.row_idx);
        let (perm_fwd, perm_inv) = layout.amd_dof_order()?;
        let symbolic = supernodal_symbolic(a, &perm_fwd, &perm_inv)?;
        let par = if threads > 1 { Par::rayon(threads) } else { Par::Seq };
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()).or(symbolic.solve_in_place_scratch::<f64>(1, par));
        let scratch_bytes = req.unaligned_bytes_required();
        let mem = MemBuffer::try_new(req).map_err(|_| BuiltinError::Numeric("out of memory for the factorisation workspace".into()))?;
        let len = symbolic.len_val();
        let mut l_values = Vec::new();
        l_values.try_reserve_exact(len).map_err(|_| BuiltinError::Numeric(format!("out of memory for L ({len} values)")))?;
        l_values.resize(len, 0.0);
        Ok(Single { perm_fwd, symbolic, l_values, mem, scratch_bytes, par })
    }

    /// Non-zeros stored for L (faer counts the dense supernode blocks).
    fn l_len(&self) -> usize {
        self.l_values.len()
    }

    fn bytes(&self) -> usize {
        8 * self.l_values.len() + self.scratch_bytes
    }

    /// Numeric LLᵀ of the scaled matrix (unit diagonal expected) into the reused buffer.
    fn numeric(&mut self, layout: &Layout, values: &[f64]) -> Result<Numeric, BuiltinError> {
        let res =
            numeric_llt(&self.symbolic, false, &mut self.l_values, (&layout.col_ptr, &layout.row_idx, values), self.par, &mut self.mem);
        match res {
            Ok(_) => {}
            Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                return Ok(Numeric::Failed(self.perm_fwd.get(index).copied().unwrap_or(0)));
            }
        }
        // a pinned pivot shows as L_ii² = PIN; ordinary pivots of a unit-diagonal matrix are ≤ 1
        let SymbolicCholeskyRaw::Supernodal(s) = self.symbolic.raw() else {
            return Err(BuiltinError::Numeric("expected a supernodal factorisation".into()));
        };
        let llt = faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef::<u32, f64>::new(s, &self.l_values);
        let fwd = &self.perm_fwd;
        let mut pinned = Vec::new();
        let mut min_piv = f64::INFINITY;
        for sn in 0..s.n_supernodes() {
            let node = llt.supernode(sn);
            let start = node.start();
            let val = node.val();
            for j in 0..val.ncols() {
                let l = val[(j, j)];
                min_piv = min_piv.min(l * l);
                if pinned_pivot(l) {
                    pinned.push(fwd[start + j]);
                }
            }
        }
        tracing::debug!(min_pivot = min_piv, "numeric LLT");
        Ok(if pinned.is_empty() { Numeric::Ok } else { Numeric::Singular(pinned) })
    }

    fn solve(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        let llt = LltRef::<u32, f64>::new(&self.symbolic, &self.l_values);
        let stack = MemStack::new(&mut self.mem);
        llt.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(rhs, n, 1), self.par, stack);
    }
}
