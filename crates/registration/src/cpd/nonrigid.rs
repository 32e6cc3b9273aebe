//! Non-rigid CPD (pycpd `DeformableRegistration`): M-step (d(P1)·G + λσ²·I)·W = PX − d(P1)·Y solved
//! densely (nalgebra LU for small M, faer LU for large M) or through a low-rank G = QΛQᵀ + Woodbury.

use super::estep::expectation;
use super::rigid::Frame;
use super::{CpdParams, Run};
use crate::error::RegError;
use faer::linalg::solvers::Solve;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// Solver of the non-rigid M-step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelSolve {
    /// Dense for M ≤ 1000 source points, otherwise low rank with K = 60.
    Auto,
    /// Exact dense G and LU (what pycpd does); O(M²) memory, O(M³) per iteration.
    Dense,
    /// G ≈ QΛQᵀ with the `rank` leading eigenpairs (randomised subspace iteration, G never
    /// stored); Woodbury identity per iteration, O(M·K²).
    LowRank { rank: usize },
}

/// Above this M the dense path uses faer's blocked LU instead of nalgebra's: measured 0.37 s against
/// 0.55 s CPU for 25 iterations at M = 500 (single thread), so faer pays off far below M ≈ 1000.
const FAER_ABOVE: usize = 64;

enum MStep {
    Small(DMatrix<f64>),
    Large(faer::Mat<f64>),
    LowRank { q: DMatrix<f64>, lam: DVector<f64> },
}

#[inline(always)]
fn g(a: [f64; 3], b: [f64; 3], inv: f64) -> f64 {
    let d = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2);
    super::estep::fast_exp(-d * inv)
}

impl MStep {
    fn new(y: &[[f64; 3]], beta: f64, solve: KernelSolve) -> Result<Self, RegError> {
        let m = y.len();
        let inv = 1.0 / (2.0 * beta * beta);
        let solve = match solve {
            KernelSolve::Auto if m <= 1000 => KernelSolve::Dense,
            KernelSolve::Auto => KernelSolve::LowRank { rank: 60 },
            s => s,
        };
        Ok(match solve {
            KernelSolve::LowRank { rank } if rank < m => {
                let (q, lam) = low_rank(y, beta, rank.max(1))?;
                MStep::LowRank { q, lam }
            }
            _ if m > FAER_ABOVE => MStep::Large(faer::Mat::from_fn(m, m, |i, j| g(y[i], y[j], inv))),
            _ => MStep::Small(DMatrix::from_fn(m, m, |i, j| g(y[i], y[j], inv))),
        })
    }

    /// W from (d(P1)·G + s·I)·W = B.
    fn solve(&self, p1: &[f64], b: &[[f64; 3]], s: f64) -> Result<Vec<[f64; 3]>, RegError> {
        let m = p1.len();
        let fail = || RegError::Numerical { stage: "non-rigid M-step", why: "singular system".into() };
        let w: Vec<[f64; 3]> = match self {
            MStep::Small(gm) => {
                let a = DMatrix::from_fn(m, m, |i, j| p1[i] * gm[(i, j)] + if i == j { s } else { 0.0 });
                let rhs = DMatrix::from_fn(m, 3, |i, k| b[i][k]);
                let sol = a.lu().solve(&rhs).ok_or_else(fail)?;
                (0..m).map(|i| [sol[(i, 0)], sol[(i, 1)], sol[(i, 2)]]).collect()
            }
            MStep::Large(gm) => {
                let a = faer::Mat::from_fn(m, m, |i, j| p1[i] * gm[(i, j)] + if i == j { s } else { 0.0 });
                let mut rhs = faer::Mat::from_fn(m, 3, |i, k| b[i][k]);
                a.partial_piv_lu().solve_in_place(rhs.as_mut());
                (0..m).map(|i| [rhs[(i, 0)], rhs[(i, 1)], rhs[(i, 2)]]).collect()
            }
            MStep::LowRank { q, lam } => {
                // W = (1/s)·[B − d(P1)·Q·(s·Λ⁻¹ + Qᵀ·d(P1)·Q)⁻¹·Qᵀ·B]
                let k = lam.len();
                let bm = DMatrix::from_fn(m, 3, |i, c| b[i][c]);
                let dq = DMatrix::from_fn(m, k, |i, c| p1[i] * q[(i, c)]);
                let mut c = q.transpose() * &dq;
                for i in 0..k {
                    c[(i, i)] += s / lam[i];
                }
                let z = c.lu().solve(&(q.transpose() * &bm)).ok_or_else(fail)?;
                let wm = (bm - dq * z) / s;
                (0..m).map(|i| [wm[(i, 0)], wm[(i, 1)], wm[(i, 2)]]).collect()
            }
        };
        if w.iter().flatten().any(|v| !v.is_finite()) {
            return Err(fail());
        }
        Ok(w)
    }

    /// G·W.
    fn apply(&self, w: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let m = w.len();
        match self {
            MStep::Small(gm) => {
                let r = gm * DMatrix::from_fn(m, 3, |i, k| w[i][k]);
                (0..m).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect()
            }
            MStep::Large(gm) => {
                let r = gm * faer::Mat::from_fn(m, 3, |i, k| w[i][k]);
                (0..m).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect()
            }
            MStep::LowRank { q, lam } => {
                let mut t = q.transpose() * DMatrix::from_fn(m, 3, |i, k| w[i][k]);
                for i in 0..lam.len() {
                    for c in 0..3 {
                        t[(i, c)] *= lam[i];
                    }
                }
                let r = q * t;
                (0..m).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect()
            }
        }
    }
}

pub(crate) fn run(x: &[[f64; 3]], y: &[[f64; 3]], mut sigma2: f64, p: &CpdParams) -> Result<Run, RegError> {
    let mstep = MStep::new(y, p.beta, p.kernel)?;
    let m = y.len();
    let mut ty = y.to_vec();
    let mut w = vec![[0.0; 3]; m];
    let (mut diff, mut iterations) = (f64::INFINITY, 0);
    while iterations < p.max_iterations && diff > p.tolerance {
        let post = expectation(x, &ty, sigma2, p.w);
        if !(post.np > 0.0) || !post.np.is_finite() {
            return Err(RegError::Numerical { stage: "cpd E-step", why: format!("sum of posteriors {}", post.np) });
        }
        let b: Vec<[f64; 3]> = (0..m).map(|i| std::array::from_fn(|k| post.px[i][k] - post.p1[i] * y[i][k])).collect();
        w = mstep.solve(&post.p1, &b, p.lambda * sigma2)?;
        let gw = mstep.apply(&w);
        ty = (0..m).map(|i| std::array::from_fn(|k| y[i][k] + gw[i][k])).collect();
        let prev = sigma2;
        let xpx: f64 = x.iter().zip(&post.pt1).map(|(xn, wt)| wt * twinmorph_geom::vec::dot(*xn, *xn)).sum();
        let ypy: f64 = ty.iter().zip(&post.p1).map(|(t, wt)| wt * twinmorph_geom::vec::dot(*t, *t)).sum();
        let trpxy: f64 = ty.iter().zip(&post.px).map(|(t, px)| twinmorph_geom::vec::dot(*t, *px)).sum();
        sigma2 = (xpx - 2.0 * trpxy + ypy) / (post.np * 3.0);
        if sigma2 <= 0.0 {
            sigma2 = p.tolerance / 10.0;
        }
        diff = (sigma2 - prev).abs();
        iterations += 1;
    }
    Ok(Run { ty, iterations, sigma2, frame: Frame::Kernel { w } })
}

/// z + Σⱼ G(z, yⱼ)·wⱼ for arbitrary points z (normalised frame).
pub(crate) fn kernel_apply(z: &[[f64; 3]], y: &[[f64; 3]], w: &[[f64; 3]], beta: f64) -> Vec<[f64; 3]> {
    let inv = 1.0 / (2.0 * beta * beta);
    z.par_iter()
        .map(|zi| {
            let mut o = *zi;
            for (yj, wj) in y.iter().zip(w) {
                let gv = g(*zi, *yj, inv);
                for k in 0..3 {
                    o[k] += gv * wj[k];
                }
            }
            o
        })
        .collect()
}

/// Rows of G computed at a time by [`kernel_matmul`] (a 256 × M block, then one product).
const KERNEL_ROWS: usize = 256;

/// Rows of G, transposed (column r holds row `rows.start + r`, written contiguously), compiled
/// for the widest vector unit found at run time.
struct KernelRows<'a> {
    y: &'a [[f64; 3]],
    rows: std::ops::Range<usize>,
    inv: f64,
}

impl pulp::WithSimd for KernelRows<'_> {
    type Output = faer::Mat<f64>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> faer::Mat<f64> {
        let (y, m) = (self.y, self.y.len());
        let mut gt = faer::Mat::<f64>::zeros(m, self.rows.len());
        for (r, i) in self.rows.enumerate() {
            for (j, e) in gt.col_mut(r).iter_mut().enumerate() {
                *e = g(y[i], y[j], self.inv);
            }
        }
        gt
    }
}

/// G·V for an m×p block V: blocks of G's rows computed on the fly (parallel over blocks),
/// each multiplied by V as one matrix product.
fn kernel_matmul(y: &[[f64; 3]], inv: f64, v: &DMatrix<f64>) -> DMatrix<f64> {
    let (m, p) = v.shape();
    let vf = faer::Mat::<f64>::from_fn(m, p, |j, c| v[(j, c)]);
    let blocks: Vec<faer::Mat<f64>> = (0..m.div_ceil(KERNEL_ROWS))
        .into_par_iter()
        .map(|b| {
            let rows = b * KERNEL_ROWS..((b + 1) * KERNEL_ROWS).min(m);
            let gt = pulp::Arch::new().dispatch(KernelRows { y, rows, inv });
            gt.transpose() * &vf
        })
        .collect();
    DMatrix::from_fn(m, p, |i, c| blocks[i / KERNEL_ROWS][(i % KERNEL_ROWS, c)])
}

/// Leading eigenpairs of G by randomised subspace iteration (Halko et al. 2011) with
/// Rayleigh–Ritz; eigenvalues below 1e-12·λ_max are dropped (they would blow up Λ⁻¹).
fn low_rank(y: &[[f64; 3]], beta: f64, rank: usize) -> Result<(DMatrix<f64>, DVector<f64>), RegError> {
    let m = y.len();
    let inv = 1.0 / (2.0 * beta * beta);
    let p = (rank + 10).min(m);
    // deterministic xorshift start block: runs are reproducible
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let omega = DMatrix::from_fn(m, p, |_, _| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    });
    let mut q = kernel_matmul(y, inv, &omega).qr().q();
    for _ in 0..2 {
        q = kernel_matmul(y, inv, &q).qr().q();
    }
    let gq = kernel_matmul(y, inv, &q);
    let bm = q.transpose() * &gq;
    let bm = (&bm + bm.transpose()) * 0.5;
    let eig = bm.symmetric_eigen();
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let lmax = eig.eigenvalues[order[0]];
    if !(lmax > 0.0) {
        return Err(RegError::Numerical { stage: "low-rank kernel", why: format!("largest eigenvalue {lmax}") });
    }
    let keep: Vec<usize> = order.into_iter().take(rank).filter(|&i| eig.eigenvalues[i] > 1e-12 * lmax).collect();
    let u = DMatrix::from_fn(eig.eigenvectors.nrows(), keep.len(), |r, c| eig.eigenvectors[(r, keep[c])]);
    let lam = DVector::from_iterator(keep.len(), keep.iter().map(|&i| eig.eigenvalues[i]));
    Ok((q * u, lam))
}
