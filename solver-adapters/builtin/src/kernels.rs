//! The sparse Cholesky kernels both factorisations use (the single one in [`crate::factor`],
//! the two-domain one in [`crate::split`]): symbolic analysis, numeric LLᵀ, pivot tests.

use crate::error::BuiltinError;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::supernodal::{self, SymbolicSupernodalCholesky};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::traits::math_utils::from_f64;
use faer::traits::RealField;
use faer::{Par, Side};

/// Relative pivot (of the unit-diagonal scaled matrix) below which a DOF counts as free.
pub const PIVOT_TOL: f64 = 1e-12;
/// Value faer gives a pivot below [`PIVOT_TOL`] (when its regularisation applies), so that
/// pinned DOFs can be found in L afterwards; tiny unpinned pivots are found directly.
pub(crate) const PIN: f64 = 1e8;

/// faer's symbolic analysis of the lower pattern `a`, supernodal, in the given elimination
/// order (forward: new → old).
pub(crate) fn supernodal_symbolic(
    a: SymbolicSparseColMatRef<'_, u32>,
    perm_fwd: &[u32],
    perm_inv: &[u32],
) -> Result<SymbolicCholesky<u32>, BuiltinError> {
    let perm = faer::perm::PermRef::new_checked(perm_fwd, perm_inv, a.nrows());
    let params = CholeskySymbolicParams { supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL, ..Default::default() };
    factorize_symbolic_cholesky(a, Side::Lower, SymmetricOrdering::Custom(perm), params)
        .map_err(|e| BuiltinError::Numeric(format!("symbolic factorisation failed: {e:?}")))
}

/// Numeric LLᵀ of the lower CSC matrix (col_ptr, row_idx, values) into `l_values`, in double
/// or single precision, with tiny pivots pinned to [`PIN`] so that mechanisms can be located.
/// A matrix already in the elimination order (`in_order`, a supernodal `symbolic`) goes to
/// faer's supernodal kernel as it is: faer's general entry point copies A into its workspace
/// first (about 8 bytes per entry, a quarter of a gigabyte per domain at the hood scale).
pub(crate) fn numeric_llt<T: RealField>(
    symbolic: &SymbolicCholesky<u32>,
    in_order: bool,
    l_values: &mut [T],
    (col_ptr, row_idx, values): (&[u32], &[u32], &[T]),
    par: Par,
    mem: &mut MemBuffer,
) -> Result<(), faer::linalg::cholesky::llt::factor::LltError> {
    let n = col_ptr.len() - 1;
    let a = SparseColMatRef::new(SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx), values);
    let stack = MemStack::new(mem);
    match symbolic.raw() {
        SymbolicCholeskyRaw::Supernodal(sn) if in_order => {
            supernodal::factorize_supernodal_numeric_llt(l_values, a, regularization(), sn, par, stack, Default::default()).map(|_| ())
        }
        _ => symbolic.factorize_numeric_llt(l_values, a, Side::Lower, regularization(), par, stack, Default::default()).map(|_| ()),
    }
}

/// The workspace of [`numeric_llt`] for a matrix in the elimination order.
pub(crate) fn numeric_llt_in_order_scratch<T: RealField>(symbolic: &SymbolicSupernodalCholesky<u32>, par: Par) -> StackReq {
    supernodal::factorize_supernodal_numeric_llt_scratch::<u32, T>(symbolic, par, Default::default())
}

fn regularization<T: RealField>() -> LltRegularization<T> {
    LltRegularization { dynamic_regularization_delta: from_f64::<T>(PIN), dynamic_regularization_epsilon: from_f64::<T>(PIVOT_TOL) }
}

/// Whether a diagonal entry of L is a pinned or tiny pivot (the DOF is free).
pub(crate) fn pinned_pivot(l: f64) -> bool {
    l * l > 0.5 * PIN || l * l < PIVOT_TOL
}
