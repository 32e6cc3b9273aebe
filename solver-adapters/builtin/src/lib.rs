//! Built-in linear static shell solver for the morph load case (paper Eq. 2, K·u = f with
//! prescribed displacements): flat facet shells, B31 beams, exact constraint elimination, faer.
//!
//! Pipeline ([`engine::Engine::solve`]): `prepare` refuses what is not modelled →
//! `constraints` turns `*EQUATION`/`*MPC`/`*TIE` into eliminations → `layout` fixes the
//! sparsity pattern (independent of the prescribed set, so the symbolic factorisation is reused
//! across morph iterations) → `assemble` (rayon) → `factor` (faer supernodal LLᵀ; with two
//! threads as two domains of a geometric nested dissection, `split` and `ordering`).
//! Normal-only displacements are exact: the node's translations are rotated so that local axis
//! 1 is the normal, and that local DOF is eliminated like any Dirichlet DOF.

// `!(x > 0.0)` is deliberate: it also rejects NaN. Index loops mirror the CSC formulas.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop, clippy::type_complexity)]

pub mod adapter;
pub(crate) mod assemble;
pub mod case;
pub(crate) mod constraints;
pub(crate) mod couplings;
pub mod dat;
pub(crate) mod elements;
pub mod engine;
pub mod error;
pub(crate) mod factor;
mod kernels;
pub(crate) mod layout;
pub mod meshgen;
pub(crate) mod ordering;
pub(crate) mod prepare;
pub mod reactions;
pub(crate) mod split;
pub mod spot_welds;

pub use adapter::BuiltinSolver;
pub use case::{NodeBc, StaticCase};
pub use engine::{Engine, Solution, Stats};
pub use error::BuiltinError;
